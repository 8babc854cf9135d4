#version 450 core
// Visibility buffer, per-triangle path: one invocation per triangle of an instanced draw sets it
// up and, if its pixel box spans at most VB_SMALL_SPAN pixels a side, walks the box itself
// (Kenzel et al., "A high-performance software graphics pipeline architecture for the GPU",
// SIGGRAPH 2018; Nanite rasterises small triangles the same way). A larger triangle appends its
// box's chunks to the group's list for raster_large.comp, which gives each chunk a workgroup.
// If the list is full, the triangle is rasterised here instead and the group marked: its id pass
// then rasterises every large triangle here too (slow, but each triangle is drawn exactly once
// per pass, whatever order the appends came in).
// Defines (render/visibility_buffer.py: SHADER_DEFINES and the pass's own; the renderer passes
// them, the defaults let the file compile alone):
#ifndef VB_RASTER_GROUP
#define VB_RASTER_GROUP 64
#endif
#ifndef VB_SMALL_SPAN
#define VB_SMALL_SPAN 16
#endif
#include "raster.glsl"
layout(local_size_x = VB_RASTER_GROUP) in;

void main() {
    uint local = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x *
                 uint(VB_RASTER_GROUP);
    Group g = vb_groups[u_group];  // its counters are read below by atomics, not from here
    if (local >= g.triangles * g.instances) return;
    uint instance = local / g.triangles, tri = local % g.triangles;
    Triangle t;
    ivec2 lo, hi;
    if (!setup_triangle(instance, tri, t) || !pixel_box(t, lo, hi)) return;
    if (any(greaterThan(hi - lo, ivec2(VB_SMALL_SPAN - 1)))) {
#if VB_PASS == VB_PASS_DEPTH
        ivec2 chunks = box_chunks(lo, hi);
        uint n = uint(chunks.x * chunks.y);
        uint first = atomicAdd(vb_groups[u_group].chunks, n);
        if (first + n <= g.capacity) {
            for (uint k = 0u; k < n; ++k) vb_large[g.large_offset + first + k] = uvec2(local, k);
            return;
        }
        for (uint k = first; k < g.capacity; ++k)
            vb_large[g.large_offset + k] = uvec2(VB_NO_TRIANGLE, 0u);
        atomicOr(vb_groups[u_group].overflowed, 1u);
#else
        if (vb_groups[u_group].overflowed == 0u) return;  // listed: raster_large.comp draws it
#endif
    }
    uint id = g.id_base + local + 1u;
    for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
            float z = triangle_depth(t, vec2(x, y) + 0.5);
            if (z >= 0.0) raster_pixel(ivec2(x, y), z, id);
        }
    }
}
