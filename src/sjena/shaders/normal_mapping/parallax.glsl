// Parallax occlusion mapping with self-shadowing (Brawley and Tatarchuk, "Parallax occlusion
// mapping", ShaderX3, 2004; Tatarchuk, "Dynamic parallax occlusion mapping with approximate soft
// shadows", I3D 2006), marched in the mesh's uv space with the triangle's own Jacobian so that the
// relief depth is in texture widths whatever the mesh's uv scale. Needs surface_maps.glsl.
#include "surface_maps.glsl"

// MATERIAL_PARALLAX: this material has parallax occlusion mapping; MATERIAL_PARALLAX_HEIGHT_IN_ALPHA:
// its height is the normal map's alpha, else u_height_map.r; MATERIAL_PARALLAX_SELF_SHADOW. The
// renderer passes them (normal_mapping.material_defines); by default: no parallax.
#ifndef MATERIAL_PARALLAX
#define MATERIAL_PARALLAX 0
#endif
#ifndef MATERIAL_PARALLAX_HEIGHT_IN_ALPHA
#define MATERIAL_PARALLAX_HEIGHT_IN_ALPHA 0
#endif
#ifndef MATERIAL_PARALLAX_SELF_SHADOW
#define MATERIAL_PARALLAX_SELF_SHADOW 0
#endif
uniform sampler2D u_height_map;          // linear, sampled through u_normal_map_transform
uniform float u_parallax_depth;          // relief from height 1 to 0, texture widths (u-units)
uniform int u_parallax_min_steps;        // layers for a ray along the normal
uniform int u_parallax_max_steps;        // layers at grazing incidence
uniform int u_parallax_shadow_steps;
uniform float u_parallax_shadow_softness;  // relief fraction over which occluded light fades

float relief_height(MapCoords mc) {
#if MATERIAL_PARALLAX_HEIGHT_IN_ALPHA
    return sample_map(u_normal_map, u_normal_map_transform, mc).a;
#else
    return sample_map(u_height_map, u_normal_map_transform, mc).r;
#endif
}

// uv change of a world-space vector in the triangle's plane, through the dual basis of
// (dP/du, dP/dv): exact for any affine uv mapping, skewed or anisotropically scaled.
vec2 uv_delta(MapCoords mc, vec3 d_ws) {
    vec3 n = cross(mc.dp_du_ws, mc.dp_dv_ws);
    return vec2(dot(d_ws, cross(mc.dp_dv_ws, n)), dot(d_ws, cross(n, mc.dp_du_ws))) / dot(n, n);
}

// World depth of the whole relief (height 0) below the polygon.
float relief_depth_ws(MapCoords mc) {
    return u_parallax_depth * length(mc.dp_du_ws);
}

// uv offset of a ray from the polygon down to the bottom of the relief, moving along -dir_ws
// (dir_ws: unit, toward the eye or the light); zero where the ray grazes or the uvs degenerate.
vec2 relief_span(MapCoords mc, vec3 dir_ws) {
    float cos_n = dot(dir_ws, mc.normal_ws);
    if (cos_n <= 0.0 || dot(mc.dp_du_ws, mc.dp_du_ws) == 0.0) return vec2(0.0);
    vec3 lateral = (dir_ws - cos_n * mc.normal_ws) / cos_n;  // per metre of depth
    return -uv_delta(mc, lateral) * relief_depth_ws(mc);
}

// Moves mc.uv to where the view ray first meets the height field: a linear search over layers
// of equal depth, then the secant through the last two samples (exact for a planar relief).
void apply_parallax(inout MapCoords mc, vec3 view_dir_ws) {
#if MATERIAL_PARALLAX
    vec2 span = relief_span(mc, view_dir_ws);
    float cos_n = clamp(dot(view_dir_ws, mc.normal_ws), 0.0, 1.0);
    int steps = int(mix(float(u_parallax_max_steps), float(u_parallax_min_steps), cos_n) + 0.5);
    vec2 uv0 = mc.uv;
    // f(t) = ray depth - relief depth, both as fractions of the relief: < 0 above the surface.
    float t_prev = 0.0;
    float f_prev = relief_height(mc) - 1.0;
    float t_hit = 0.0;
    if (f_prev < 0.0) {
        for (int i = 1; i <= steps; ++i) {
            float t = float(i) / float(steps);
            mc.uv = uv0 + span * t;
            float f = t - 1.0 + relief_height(mc);
            if (f >= 0.0) {  // at t = 1, f = height >= 0: the search always ends here
                t_hit = t_prev + (t - t_prev) * (-f_prev) / (f - f_prev);
                break;
            }
            t_prev = t;
            f_prev = f;
        }
    }
    mc.uv = uv0 + span * t_hit;
    mc.depth = t_hit;
#endif
}

// Fraction of a light's direct contribution that the relief lets through at the hit point: the
// ray toward the light is sampled up to the polygon, and the highest rise of the relief above it
// fades the light over u_parallax_shadow_softness of the relief (Tatarchuk 2006's soft shadow,
// with a linear ramp).
float parallax_light(MapCoords mc, vec3 light_dir_ws) {
#if MATERIAL_PARALLAX && MATERIAL_PARALLAX_SELF_SHADOW
    if (mc.depth <= 0.0) return 1.0;
    vec2 span = -relief_span(mc, light_dir_ws) * mc.depth;  // from the hit point up to t = 0
    vec2 uv0 = mc.uv;
    float rise = 0.0;
    for (int k = 1; k <= u_parallax_shadow_steps; ++k) {
        float s = float(k) / float(u_parallax_shadow_steps);
        mc.uv = uv0 + span * s;
        float ray_height = 1.0 - mc.depth * (1.0 - s);
        rise = max(rise, relief_height(mc) - ray_height);
    }
    return 1.0 - clamp(rise / u_parallax_shadow_softness, 0.0, 1.0);
#else
    return 1.0;
#endif
}
