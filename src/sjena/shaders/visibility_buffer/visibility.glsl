// The visibility buffer: per pixel the nearest depth and the id of the triangle there (0: empty).
// Two R32UI images, filled in two passes (raster.glsl); or, where the driver has 64-bit atomics
// on storage buffers (VB_ATOMIC64: GL_NV_shader_atomic_int64, NVIDIA's), one 64-bit word per
// pixel, depth bits << 32 | ~id, that a single atomicMin fills in one pass: the nearest depth
// wins and, at equal depths, the largest id, as in the two passes. Include it before anything
// else: the extensions must be enabled before the first declaration.
// Defines (render/visibility_buffer.py's SHADER_DEFINES; the renderer passes them, the
// defaults let the file compile alone). VB_ATOMIC64 is optional: defined, the one pass.
#ifndef VB_VIS
#define VB_VIS 7
#endif
#ifndef VB_IMAGE_DEPTH
#define VB_IMAGE_DEPTH 0
#endif
#ifndef VB_IMAGE_ID
#define VB_IMAGE_ID 1
#endif
#ifdef VB_ATOMIC64
#extension GL_ARB_gpu_shader_int64 : require
#extension GL_NV_shader_atomic_int64 : require
layout(std430, binding = VB_VIS) coherent buffer Vis { uint64_t vb_vis[]; };
// The same words as (low, high) halves: a 32-bit load of the depth half cannot tear, as a plain
// 64-bit load might between two atomics, and is enough to skip the atomic (raster.glsl).
layout(std430, binding = VB_VIS) coherent buffer VisHalves { uvec2 vb_vis_halves[]; };
#else
layout(r32ui, binding = VB_IMAGE_DEPTH) coherent uniform uimage2D u_vis_depth;
layout(r32ui, binding = VB_IMAGE_ID) coherent uniform uimage2D u_vis_id;
#endif
uniform ivec2 u_size;  // target, pixels

#ifdef VB_ATOMIC64
uint vis_index(ivec2 ij) { return uint(ij.y) * uint(u_size.x) + uint(ij.x); }
uint64_t vis_word(float z, uint id) {
    return uint64_t(floatBitsToUint(z)) << 32 | uint64_t(~id);
}
#endif

void vis_clear(ivec2 ij) {
#ifdef VB_ATOMIC64
    vb_vis[vis_index(ij)] = vis_word(1.0, 0u);
#else
    imageStore(u_vis_depth, ij, uvec4(floatBitsToUint(1.0)));
    imageStore(u_vis_id, ij, uvec4(0u));
#endif
}

uint vis_id(ivec2 ij) {
#ifdef VB_ATOMIC64
    return ~uint(vb_vis[vis_index(ij)] & 0xFFFFFFFFul);
#else
    return imageLoad(u_vis_id, ij).x;
#endif
}
