#version 430 core
// Visibility buffer, large-triangle path: workgroup (k, r) rasterises row r of the pixel box of
// the group's k-th large triangle, its invocations side by side along the row. The dispatch has
// as many rows as the tallest listed triangle; a shorter one's extra workgroups return at once.
// (One row per workgroup: a triangle that covers the screen keeps the whole GPU busy, where a
// fixed number of workgroups per triangle would leave each invocation a long serial loop.)
layout(local_size_x = VB_LARGE_GROUP) in;
#include "raster.glsl"

void main() {
    uvec2 entry = vb_large[u_large_offset + gl_WorkGroupID.x];
    if (gl_WorkGroupID.y >= entry.y) return;
    uint local = entry.x;
    uint instance = local / u_triangles, tri = local % u_triangles;
    Triangle t;
    ivec2 lo, hi;
    if (!setup_triangle(instance, tri, t) || !pixel_box(t, lo, hi)) return;  // as when listed
    uint id = u_id_base + local + 1u;
    int y = lo.y + int(gl_WorkGroupID.y);
    for (int x = lo.x + int(gl_LocalInvocationID.x); x <= hi.x; x += VB_LARGE_GROUP) {
        float z = triangle_depth(t, vec2(x, y) + 0.5);
        if (z >= 0.0) raster_pixel(ivec2(x, y), z, id);
    }
}
