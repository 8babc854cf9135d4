#version 430 core
// Visibility buffer: each group's count of listed chunks (capped at its list's capacity) as the
// large path's indirect dispatch, (x, y, 1) with x * y >= count and both within the GL limit.
layout(local_size_x = 64) in;
layout(std430, binding = VB_LISTS) readonly buffer Lists { uvec4 vb_lists[]; };
layout(std430, binding = VB_ARGS) writeonly buffer Args { uvec4 vb_args[]; };
uniform uint u_groups;

void main() {
    uint g = gl_GlobalInvocationID.x;
    if (g >= u_groups) return;
    uint n = min(vb_lists[g].x, vb_lists[g].z);
    uint x = min(n, uint(VB_MAX_DISPATCH));
    vb_args[g] = uvec4(x, x == 0u ? 0u : (n + x - 1u) / x, 1u, 0u);
}
