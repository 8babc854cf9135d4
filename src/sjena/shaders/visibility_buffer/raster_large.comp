#version 430 core
// Visibility buffer, large-triangle path: workgroup (k, s) rasterises rows s, s + S, s + 2S ...
// of the pixel box of the group's k-th large triangle (S = VB_LARGE_SLICES, the dispatch's y),
// its invocations side by side along each row.
layout(local_size_x = VB_LARGE_GROUP) in;
#include "raster.glsl"

void main() {
    uint local = vb_large[u_large_offset + gl_WorkGroupID.x];
    uint instance = local / u_triangles, tri = local % u_triangles;
    Triangle t;
    ivec2 lo, hi;
    if (!setup_triangle(instance, tri, t) || !pixel_box(t, lo, hi)) return;  // as when listed
    uint id = u_id_base + local + 1u;
    for (int y = lo.y + int(gl_WorkGroupID.y); y <= hi.y; y += int(gl_NumWorkGroups.y)) {
        for (int x = lo.x + int(gl_LocalInvocationID.x); x <= hi.x; x += VB_LARGE_GROUP) {
            float z = triangle_depth(t, vec2(x, y) + 0.5);
            if (z >= 0.0) raster_pixel(ivec2(x, y), z, id);
        }
    }
}
