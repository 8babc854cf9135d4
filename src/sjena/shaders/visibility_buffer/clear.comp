#version 450 core
// Visibility buffer: every pixel empty (depth 1, id 0) and the output at the background value.
// Defines (render/visibility_buffer.py: SHADER_DEFINES and the pass's own; the renderer passes
// them, the defaults let the file compile alone):
#ifndef VB_TILE
#define VB_TILE 8
#endif
#ifndef VB_IMAGE_OUT
#define VB_IMAGE_OUT 2
#endif
#ifndef VB_OUT_FORMAT
#define VB_OUT_FORMAT rgba8
#endif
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
