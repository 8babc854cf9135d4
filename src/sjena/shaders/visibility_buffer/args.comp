#version 450 core
// Visibility buffer: indirect dispatches, (x, y, 1) with x * y >= count and both within the GL
// limit. VB_ARGS_OF == VB_ARGS_LARGE: per group, its count of listed chunks (capped at its
// list's capacity), for the large path, at vb_args[group]. VB_ARGS_TILES: per group, its count
// of tiles, for its shading, at vb_args[u_groups + group]; one invocation also lays the groups'
// tile lists end to end (a running sum over the groups: a few thousand at most, once a frame).
// Defines (render/visibility_buffer.py: SHADER_DEFINES and the pass's own; the renderer passes
// them, the defaults let the file compile alone):
#ifndef VB_ARGS
#define VB_ARGS 5
#endif
#ifndef VB_ARGS_LARGE
#define VB_ARGS_LARGE 0
#endif
#ifndef VB_ARGS_TILES
#define VB_ARGS_TILES 1
#endif
#ifndef VB_ARGS_OF
#define VB_ARGS_OF VB_ARGS_LARGE
#endif
#ifndef VB_MAX_DISPATCH
#define VB_MAX_DISPATCH 65535
#endif
#include "groups.glsl"
#if VB_ARGS_OF == VB_ARGS_LARGE
layout(local_size_x = 64) in;
#else
layout(local_size_x = 1) in;
#endif
layout(std430, binding = VB_ARGS) writeonly buffer Args { uvec4 vb_args[]; };
uniform uint u_groups;

uvec4 dispatch(uint n) {
    uint x = min(n, uint(VB_MAX_DISPATCH));
    return uvec4(x, x == 0u ? 0u : (n + x - 1u) / x, 1u, 0u);
}

void main() {
#if VB_ARGS_OF == VB_ARGS_LARGE
    uint g = gl_GlobalInvocationID.x;
    if (g >= u_groups) return;
    vb_args[g] = dispatch(min(vb_groups[g].chunks, vb_groups[g].capacity));
#else
    uint first = 0u;
    for (uint g = 0u; g < u_groups; ++g) {
        uint n = vb_groups[g].tiles;
        vb_groups[g].first_tile = first;
        first += n;
        vb_args[u_groups + g] = dispatch(n);
    }
#endif
}
