// What both rasterisation paths share: the visibility images, the per-pixel step of each pass
// and the group's list of large triangles. VB_PASS is VB_PASS_DEPTH (the nearest depth per pixel
// by atomicMin on its bits: non-negative floats order as their bits do) or VB_PASS_ID (the
// triangles at exactly that depth write their id, the largest winning a tie, so the image does
// not depend on the order threads run in). With VB_ATOMIC64 one pass (VB_PASS_DEPTH) does both
// (visibility.glsl).
// Defines (render/visibility_buffer.py: SHADER_DEFINES and the pass's own; the renderer passes
// them, the defaults let the file compile alone):
#ifndef VB_LARGE
#define VB_LARGE 3
#endif
#ifndef VB_CHUNK_ROWS
#define VB_CHUNK_ROWS 16
#endif
#ifndef VB_CHUNK_COLS
#define VB_CHUNK_COLS 256
#endif
#ifndef VB_PASS_DEPTH
#define VB_PASS_DEPTH 0
#endif
#ifndef VB_PASS_ID
#define VB_PASS_ID 1
#endif
#ifndef VB_PASS
#define VB_PASS VB_PASS_DEPTH
#endif
#include "visibility.glsl"
#include "../common/frame.glsl"
#include "triangle.glsl"

// The group's large triangles, cut into chunks of VB_CHUNK_ROWS x VB_CHUNK_COLS pixels of their
// boxes: entries (instance * triangles + triangle, chunk), from the group's large_offset on
// (groups.glsl). The small path appends them and counts them in the group's chunks; args.comp
// turns the count into the large path's indirect dispatch.
layout(std430, binding = VB_LARGE) buffer Large { uvec2 vb_large[]; };
const uint VB_NO_TRIANGLE = 0xFFFFFFFFu;  // a slot an overflowing triangle did not fill

// Chunks of a pixel box: (columns, rows).
ivec2 box_chunks(ivec2 lo, ivec2 hi) {
    return (hi - lo) / ivec2(VB_CHUNK_COLS, VB_CHUNK_ROWS) + 1;
}

void raster_pixel(ivec2 ij, float z, uint id) {
    uint bits = floatBitsToUint(z);
#ifdef VB_ATOMIC64
    // A load first, as below: the stored depth only decreases, so a pixel whose depth is above
    // it cannot win (and one equal to it may, on the id).
    uint k = vis_index(ij);
    if (bits <= vb_vis_halves[k].y) atomicMin(vb_vis[k], vis_word(z, id));
#elif VB_PASS == VB_PASS_DEPTH
    // A load first: most covered pixels of a deep scene already hold something nearer, and a
    // load is cheaper than an atomic.
    if (bits < imageLoad(u_vis_depth, ij).x) imageAtomicMin(u_vis_depth, ij, bits);
#else
    if (bits == imageLoad(u_vis_depth, ij).x) imageAtomicMax(u_vis_id, ij, id);
#endif
}
