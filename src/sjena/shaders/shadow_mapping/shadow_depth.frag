#version 330 core
// Shadow pass. Depth is written by the rasteriser (with glPolygonOffset's slope-scaled bias).
// With SHADOW_MOMENTS, also the EVSM moments of the fragment's depth, linearised to [0, 1] over
// the view's depth range so that precision is spread evenly.
#ifndef SHADOW_MOMENTS
#define SHADOW_MOMENTS 0
#endif
#if SHADOW_MOMENTS
uniform vec2 u_depth_range;    // near, far (m)
uniform bool u_ortho;
uniform vec2 u_exponents;      // EVSM c+, c-
out vec4 f_moments;
#endif

void main() {
#if SHADOW_MOMENTS
    float z = gl_FragCoord.z;
    float n = u_depth_range.x, f = u_depth_range.y;
    float d = u_ortho ? z : (n * f / (f - z * (f - n)) - n) / (f - n);
    d = 2.0 * d - 1.0;
    float pos = exp(u_exponents.x * d);
    float neg = -exp(-u_exponents.y * d);
    f_moments = vec4(pos, pos * pos, neg, neg * neg);
#endif
}
