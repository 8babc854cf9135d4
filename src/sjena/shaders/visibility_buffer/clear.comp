#version 450 core
// Visibility buffer: every pixel empty (depth 1, id 0) and the output at the background value.
#include "visibility.glsl"
layout(local_size_x = VB_TILE, local_size_y = VB_TILE) in;
layout(VB_OUT_FORMAT, binding = VB_IMAGE_OUT) writeonly uniform image2D u_out;
uniform vec4 u_background;

void main() {
    ivec2 ij = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(ij, u_size))) return;
    vis_clear(ij);
    imageStore(u_out, ij, u_background);
}
