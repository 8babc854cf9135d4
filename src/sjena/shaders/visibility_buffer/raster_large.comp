#version 450 core
// Visibility buffer, large-triangle path: one workgroup per listed chunk (VB_CHUNK_ROWS rows,
// VB_CHUNK_COLS columns of a large triangle's pixel box): its VB_CHUNK_ROWS-square invocations,
// one row of the chunk per row of them, step across the chunk's columns. Chunks keep a
// screen-filling triangle spread over the whole GPU and a medium one on a workgroup or two.
// Defines: raster.glsl's.
#include "raster.glsl"
layout(local_size_x = VB_CHUNK_ROWS, local_size_y = VB_CHUNK_ROWS) in;

void main() {
    uint item = gl_WorkGroupID.x + gl_WorkGroupID.y * gl_NumWorkGroups.x;
    Group g = vb_groups[u_group];  // the small path's appends are done (a barrier between)
    if (item >= min(g.chunks, g.capacity)) return;
#if VB_PASS == VB_PASS_ID
    if (g.overflowed != 0u) return;  // the list overflowed: the small path drew every large one
#endif
    uvec2 entry = vb_large[g.large_offset + item];
    if (entry.x == VB_NO_TRIANGLE) return;
    uint instance = entry.x / g.triangles, tri = entry.x % g.triangles;
    Triangle t;
    ivec2 lo, hi;
    if (!setup_triangle(instance, tri, t) || !pixel_box(t, lo, hi)) return;  // as when listed
    uint id = g.id_base + entry.x + 1u;
    int columns = box_chunks(lo, hi).x;
    ivec2 origin = lo + ivec2(int(entry.y) % columns, int(entry.y) / columns) *
                        ivec2(VB_CHUNK_COLS, VB_CHUNK_ROWS);
    int y = origin.y + int(gl_LocalInvocationID.y);
    if (y > hi.y) return;
    int x_end = min(hi.x, origin.x + VB_CHUNK_COLS - 1);
    for (int x = origin.x + int(gl_LocalInvocationID.x); x <= x_end; x += VB_CHUNK_ROWS) {
        float z = triangle_depth(t, vec2(x, y) + 0.5);
        if (z >= 0.0) raster_pixel(ivec2(x, y), z, id);
    }
}
