// What both rasterisation paths share: the visibility images, the per-pixel step of each pass
// and the group's list of large triangles. VB_PASS is VB_PASS_DEPTH (the nearest depth per pixel
// by atomicMin on its bits: non-negative floats order as their bits do) or VB_PASS_ID (the
// triangles at exactly that depth write their id, the largest winning a tie, so the image does
// not depend on the order threads run in). 64-bit atomics would do both in one pass
// (depth << 32 | id); they are an NVIDIA extension that llvmpipe lacks, and two passes run the
// same everywhere.
#include "../common/frame.glsl"
#include "triangle.glsl"

layout(r32ui, binding = VB_IMAGE_DEPTH) uniform coherent uimage2D u_vis_depth;
layout(r32ui, binding = VB_IMAGE_ID) uniform coherent uimage2D u_vis_id;

// Large triangles of this group, from u_large_offset on: (instance * u_triangles + triangle,
// rows of its pixel box). vb_dispatch[u_group] is the large path's indirect dispatch:
// (count, the most rows of any, 1), one workgroup per listed triangle and row.
layout(std430, binding = VB_LARGE) buffer Large { uvec2 vb_large[]; };
layout(std430, binding = VB_DISPATCH) buffer Dispatch { uvec4 vb_dispatch[]; };
uniform uint u_large_offset;
uniform uint u_group;

void raster_pixel(ivec2 ij, float z, uint id) {
    uint bits = floatBitsToUint(z);
#if VB_PASS == VB_PASS_DEPTH
    // A load first: most covered pixels of a deep scene already hold something nearer, and a
    // load is cheaper than an atomic.
    if (bits < imageLoad(u_vis_depth, ij).x) imageAtomicMin(u_vis_depth, ij, bits);
#else
    if (bits == imageLoad(u_vis_depth, ij).x) imageAtomicMax(u_vis_id, ij, id);
#endif
}
