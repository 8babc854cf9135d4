// The scene's shading, whichever pass found the surface: normal mapping, Blinn-Phong per light,
// shadow lookup, AOVs. forward.frag calls it with its interpolants and the hardware's screen
// derivatives; the visibility-buffer pass (visibility_buffer/shade.comp) with attributes it
// interpolated itself and analytic derivatives. The caller defines SHADE_PIXEL (the pixel centre
// in window coordinates) before including this file.
// Defines: MAX_LIGHTS, LIGHT_COUNT, LIGHT_STATIC_* (lights.py), SHADOW_FILTERS (+ the filter
// ids), OUTPUT (+ values), SHADOWS, AOV_LIGHT (light whose visibility the visibility AOV shows),
// MATERIAL_* (the kind of material: which maps it has, normal_mapping.material_defines).
#include "../common/frame.glsl"
#include "../normal_mapping/material_kind.glsl"
#include "../common/lights.glsl"
#include "../common/color.glsl"
#include "../common/blinn_phong.glsl"
#include "../normal_mapping/parallax.glsl"
#include "../normal_mapping/specular_aa.glsl"
#include "../shadow_mapping/shadow_mapping.glsl"

uniform sampler2D u_color_map;     // sRGB internal format: texels arrive linear

// One surface point as the vertex stage's outputs describe it, with its screen derivatives.
struct Fragment {
    vec3 position_ws;
    vec3 normal_ws;             // interpolated vertex normal (not normalised)
    vec4 tangent_ws;            // xyz tangent, w handedness
    vec2 uv;                    // mesh uv times the material's uv scale
    vec3 dp_dx_ws, dp_dy_ws;    // position one pixel right / up
    vec2 duv_dx, duv_dy;        // uv one pixel right / up
    mat3 normal_from_object;    // for object-space normal maps (times |det|)
    vec4 ambient_shininess;     // Ma, shininess
    vec3 diffuse;               // Md
    vec3 specular;              // Ms
};

// Map coordinates (moved by parallax occlusion mapping) and the normal-mapped shading normal.
vec3 shading_normal_ws(Fragment f, vec3 normal_ws, out MapCoords mc) {
    mc = surface_coords(normal_ws, f.uv, f.duv_dx, f.duv_dy, f.dp_dx_ws, f.dp_dy_ws);
    apply_parallax(mc, normalize(u_camera_pos_ws.xyz - f.position_ws));
    return mapped_normal_ws(mc, f.tangent_ws, f.normal_from_object);
}

float light_visibility(int i, Fragment f, vec3 normal_ws) {
#if SHADOWS
    return shadow_visibility(i, f.position_ws, normal_ws, f.dp_dx_ws, f.dp_dy_ws);
#else
    return 1.0;
#endif
}

// The value of a non-colour AOV ``which`` (one of the OUTPUT_* ids, a constant wherever it is
// called, so each call compiles to its one branch) at this point. Shared by the single-AOV
// output (shade, below) and the several render targets of forward.frag (AOV_COUNT > 1).
vec4 aov_value(Fragment f, const int which) {
    vec3 normal_ws = normalize(f.normal_ws);
    MapCoords mc;
    vec3 n_ws = shading_normal_ws(f, normal_ws, mc);
    if (which == OUTPUT_VISIBILITY) {
        float visibility = AOV_LIGHT < u_light_count.x ? light_visibility(AOV_LIGHT, f, normal_ws)
                                                       : 0.0;
        return vec4(vec3(visibility), 1.0);
    }
    if (which == OUTPUT_NORMAL) return vec4(n_ws, 1.0);
    if (which == OUTPUT_SHADOW_DEPTH) {
        float stored = 1.0;
#if SHADOWS
        if (AOV_LIGHT < u_light_count.x) stored = shadow_map_depth(AOV_LIGHT, f.position_ws);
#endif
        return vec4(vec3(stored), 1.0);
    }
    if (which == OUTPUT_TANGENT) {
        // The tangent frame's T as the shader uses it: Gram-Schmidt against the vertex normal.
        vec3 t_ws = f.tangent_ws.xyz - normal_ws * dot(normal_ws, f.tangent_ws.xyz);
        return vec4(length(t_ws) > 1e-6 ? normalize(t_ws) : vec3(0.0), 1.0);
    }
    if (which == OUTPUT_CASCADE) {
        int cascade = -1;
#if SHADOWS
        if (AOV_LIGHT < u_light_count.x) cascade = shadow_cascade(AOV_LIGHT, f.position_ws);
#endif
        return vec4(vec3(float(cascade)), 1.0);
    }
    if (which == OUTPUT_DEPTH)
        return vec4(vec3(-(u_view_from_world * vec4(f.position_ws, 1.0)).z), 1.0);
    if (which == OUTPUT_POSITION) return vec4(f.position_ws, 1.0);
    if (which == OUTPUT_UV) return vec4(f.uv, 0.0, 1.0);
    if (which == OUTPUT_ALBEDO) {
        // The unlit base colour: the material's diffuse colour Md times the colour map's
        // linear texel, at the (parallax-moved) map coordinates the colour output samples.
        vec3 albedo = f.diffuse;
#if MATERIAL_COLOR_MAP
        albedo *= color_map_texel(u_color_map, mc);
#endif
        return vec4(albedo, 1.0);
    }
    if (which == OUTPUT_DEPTH_ZBUFFER) {
        // Window-space depth as glDepthRange(0, 1) maps it: z_ndc / 2 + 1/2 (OpenGL 4.6 core
        // spec, 13.8.1 "Controlling the Viewport"), from the point's clip position.
        vec4 clip = u_clip_from_world * vec4(f.position_ws, 1.0);
        return vec4(vec3(0.5 * clip.z / clip.w + 0.5), 1.0);
    }
    if (which == OUTPUT_NORMAL_VIEW) return vec4(mat3(u_view_from_world) * n_ws, 1.0);
    return vec4(0.0);
}

// What the frame outputs at this point (OUTPUT: the AOV).
vec4 shade(Fragment f) {
#if OUTPUT != OUTPUT_COLOR
    return aov_value(f, OUTPUT);
#else
    vec3 normal_ws = normalize(f.normal_ws);
    MapCoords mc;
    vec3 n_ws = shading_normal_ws(f, normal_ws, mc);
    Surface s;
    s.position_ws = f.position_ws;
    s.normal_ws = n_ws;
    s.view_dir_ws = normalize(u_camera_pos_ws.xyz - f.position_ws);
    s.ambient = f.ambient_shininess.rgb;
    s.diffuse = f.diffuse;
    s.specular = f.specular;
    s.shininess = f.ambient_shininess.a;
    apply_specular_aa(s, mc);

    vec3 color = vec3(0.0);
    // LIGHT_COUNT, the scene's light count, is a define: the loop unrolls and every uniform-block
    // offset is a constant (on llvmpipe a dynamic index made each fragment gather whole structs).
    for (int i = 0; i < LIGHT_COUNT; ++i) {
        Light light = light_at(i);
        vec3 light_dir_ws = light.info.x == LIGHT_DIRECTIONAL
            ? -light.direction_ws.xyz : normalize(light.position_ws.xyz - f.position_ws);
        // Smooth spotlight cone between the outer and inner half-angles; outside: ambient only.
        // (Point and directional lights store a cone that contains every direction.)
        float cos_angle = dot(-light_dir_ws, light.direction_ws.xyz);
        float cone = smoothstep(light.cone.x, light.cone.y, cos_angle);
        float lit = cone > 0.0 ? cone * light_visibility(i, f, normal_ws) : 0.0;
        lit *= parallax_light(mc, light_dir_ws);
        color += blinn_phong(s, light_dir_ws, light.ambient.rgb, light.diffuse.rgb,
                             light.specular.rgb, lit);
    }
    // The seed multiplies the whole lit colour by the colour map; so do we.
#if MATERIAL_COLOR_MAP
    color *= color_map_texel(u_color_map, mc);
#endif
    return vec4(srgb_from_linear(color), 1.0);
#endif
}
