#version 450 core
// Visibility buffer, tile classification (after the id pass): which groups each VB_TILE-square
// tile of the screen shows, so that each group is shaded on its own tiles only: one full-screen
// dispatch per group had made shading cost groups x pixels. Nanite's material passes cull screen
// tiles per material for the same reason (Karis et al., "Nanite: a deep dive", SIGGRAPH 2021
// Advances in Real-Time Rendering). Run twice: VB_CLASSIFY_COUNT counts each group's
// tiles, args.comp turns the counts into list offsets and indirect dispatches, VB_CLASSIFY_FILL
// writes each tile into the lists of its groups. The order inside a list is the scheduler's, but
// a tile shades the same in any order, so frames stay bit-identical.
// Defines (render/visibility_buffer.py: SHADER_DEFINES and the pass's own; the renderer passes
// them, the defaults let the file compile alone):
#ifndef VB_TILE
#define VB_TILE 8
#endif
#ifndef VB_CLASSIFY_COUNT
#define VB_CLASSIFY_COUNT 0
#endif
#ifndef VB_CLASSIFY_FILL
#define VB_CLASSIFY_FILL 1
#endif
#ifndef VB_CLASSIFY
#define VB_CLASSIFY VB_CLASSIFY_COUNT
#endif
#include "visibility.glsl"
#include "tiles.glsl"
layout(local_size_x = VB_TILE, local_size_y = VB_TILE) in;
uniform uint u_groups;

const uint VB_NO_GROUP = 0xFFFFFFFFu;
shared uint s_group[VB_TILE * VB_TILE];

// The group whose ids hold `id`: the last one whose id base is below it (ids count from 1 after
// their group's base, in draw order; a group without triangles shares its base with the next).
uint group_of(uint id) {
    uint lo = 0u, hi = u_groups;  // id_base of lo < id <= id_base of hi (or hi = u_groups)
    while (hi - lo > 1u) {
        uint mid = (lo + hi) / 2u;
        if (vb_groups[mid].id_base < id) lo = mid; else hi = mid;
    }
    return lo;
}

void main() {
    ivec2 ij = ivec2(gl_GlobalInvocationID.xy);
    uint me = gl_LocalInvocationIndex;
    uint g = VB_NO_GROUP;
    if (all(lessThan(ij, u_size))) {
        uint id = vis_id(ij);
        if (id != 0u) g = group_of(id);
    }
    s_group[me] = g;
    barrier();
    if (g == VB_NO_GROUP) return;
    for (uint k = 0u; k < me; ++k) {
        if (s_group[k] == g) return;  // an earlier pixel of the tile stands for its group
    }
#if VB_CLASSIFY == VB_CLASSIFY_COUNT
    atomicAdd(vb_groups[g].tiles, 1u);
#else
    uint slot = atomicAdd(vb_groups[g].tiles_written, 1u);
    vb_tile_list[vb_groups[g].first_tile + slot] = gl_WorkGroupID.x | (gl_WorkGroupID.y << 16);
#endif
}
