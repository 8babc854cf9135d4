#version 430 core
// Visibility buffer, per-triangle path: one invocation per triangle of an instanced draw sets it
// up and, if its pixel box spans at most VB_SMALL_SPAN pixels a side, walks the box itself
// (Kenzel et al., "A high-performance software graphics pipeline architecture for the GPU",
// SIGGRAPH 2018; Nanite rasterises small triangles the same way). Larger triangles go to the
// group's list for raster_large.comp, which spreads each over a workgroup.
layout(local_size_x = VB_RASTER_GROUP) in;
#include "raster.glsl"

void main() {
    uint local = gl_GlobalInvocationID.x + gl_GlobalInvocationID.y * gl_NumWorkGroups.x *
                 uint(VB_RASTER_GROUP);
    if (local >= u_triangles * u_instances) return;
    uint instance = local / u_triangles, tri = local % u_triangles;
    Triangle t;
    ivec2 lo, hi;
    if (!setup_triangle(instance, tri, t) || !pixel_box(t, lo, hi)) return;
    if (any(greaterThan(hi - lo, ivec2(VB_SMALL_SPAN - 1)))) {
#if VB_PASS == VB_PASS_DEPTH
        // The list has room for every triangle of the group: it cannot overflow. The id pass
        // finds the same triangles in it.
        uint rows = uint(hi.y - lo.y + 1);
        vb_large[u_large_offset + atomicAdd(vb_dispatch[u_group].x, 1u)] = uvec2(local, rows);
        atomicMax(vb_dispatch[u_group].y, rows);
#endif
        return;
    }
    uint id = u_id_base + local + 1u;
    for (int y = lo.y; y <= hi.y; ++y) {
        for (int x = lo.x; x <= hi.x; ++x) {
            float z = triangle_depth(t, vec2(x, y) + 0.5);
            if (z >= 0.0) raster_pixel(ivec2(x, y), z, id);
        }
    }
}
