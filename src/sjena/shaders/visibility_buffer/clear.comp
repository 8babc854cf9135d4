#version 430 core
// Visibility buffer: every pixel empty (depth 1, id 0) and the output at the background value.
layout(local_size_x = VB_TILE, local_size_y = VB_TILE) in;
layout(r32ui, binding = VB_IMAGE_DEPTH) writeonly uniform uimage2D u_vis_depth;
layout(r32ui, binding = VB_IMAGE_ID) writeonly uniform uimage2D u_vis_id;
layout(VB_OUT_FORMAT, binding = VB_IMAGE_OUT) writeonly uniform image2D u_out;
uniform ivec2 u_size;
uniform vec4 u_background;

void main() {
    ivec2 ij = ivec2(gl_GlobalInvocationID.xy);
    if (any(greaterThanEqual(ij, u_size))) return;
    imageStore(u_vis_depth, ij, uvec4(floatBitsToUint(1.0)));
    imageStore(u_vis_id, ij, uvec4(0u));
    imageStore(u_out, ij, u_background);
}
