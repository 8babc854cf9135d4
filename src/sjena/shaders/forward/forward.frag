#version 330 core
// Scene pass fragment stage: normal mapping, Blinn-Phong per light, shadow lookup, AOVs.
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

in vec3 v_position_ws;
in vec3 v_normal_ws;
in vec4 v_tangent_ws;
in vec2 v_uv;
#if OBJECT_SPACE_NORMAL_MAP
flat in mat3 v_normal_from_object;  // world from object, for normals (times |det|)
#else
const mat3 v_normal_from_object = mat3(1.0);  // unused: no object-space normal map
#endif
flat in vec4 v_ambient_shininess;  // Ma, shininess
flat in vec3 v_diffuse;            // Md
flat in vec3 v_specular;           // Ms

uniform sampler2D u_color_map;     // sRGB internal format: texels arrive linear

out vec4 f_out;

// Map coordinates (moved by parallax occlusion mapping) and the normal-mapped shading normal.
vec3 shading_normal_ws(vec3 normal_ws, out MapCoords mc) {
    mc = surface_coords(v_position_ws, normal_ws, v_uv);
    apply_parallax(mc, normalize(u_camera_pos_ws.xyz - v_position_ws));
    return mapped_normal_ws(mc, v_tangent_ws, v_normal_from_object);
}

float light_visibility(int i, vec3 normal_ws, vec3 dpdx_ws, vec3 dpdy_ws) {
#if SHADOWS
    return shadow_visibility(i, v_position_ws, normal_ws, dpdx_ws, dpdy_ws);
#else
    return 1.0;
#endif
}

void main() {
    vec3 normal_ws = normalize(v_normal_ws);
    MapCoords mc;
    vec3 n_ws = shading_normal_ws(normal_ws, mc);
    vec3 dpdx_ws = dFdx(v_position_ws);  // here, in uniform control flow
    vec3 dpdy_ws = dFdy(v_position_ws);

#if OUTPUT == OUTPUT_VISIBILITY
    float visibility = AOV_LIGHT < u_light_count.x
        ? light_visibility(AOV_LIGHT, normal_ws, dpdx_ws, dpdy_ws) : 0.0;
    f_out = vec4(vec3(visibility), 1.0);
#elif OUTPUT == OUTPUT_NORMAL
    f_out = vec4(n_ws, 1.0);
#elif OUTPUT == OUTPUT_SHADOW_DEPTH
    float stored = 1.0;
#if SHADOWS
    if (AOV_LIGHT < u_light_count.x) stored = shadow_map_depth(AOV_LIGHT, v_position_ws);
#endif
    f_out = vec4(vec3(stored), 1.0);
#elif OUTPUT == OUTPUT_TANGENT
    // The tangent frame's T as the shader uses it: Gram-Schmidt against the vertex normal.
    vec3 t_ws = v_tangent_ws.xyz - normal_ws * dot(normal_ws, v_tangent_ws.xyz);
    f_out = vec4(length(t_ws) > 1e-6 ? normalize(t_ws) : vec3(0.0), 1.0);
#elif OUTPUT == OUTPUT_CASCADE
    int cascade = -1;
#if SHADOWS
    if (AOV_LIGHT < u_light_count.x) cascade = shadow_cascade(AOV_LIGHT, v_position_ws);
#endif
    f_out = vec4(vec3(float(cascade)), 1.0);
#elif OUTPUT == OUTPUT_DEPTH
    f_out = vec4(vec3(-(u_view_from_world * vec4(v_position_ws, 1.0)).z), 1.0);
#else
    Surface s;
    s.position_ws = v_position_ws;
    s.normal_ws = n_ws;
    s.view_dir_ws = normalize(u_camera_pos_ws.xyz - v_position_ws);
    s.ambient = v_ambient_shininess.rgb;
    s.diffuse = v_diffuse;
    s.specular = v_specular;
    s.shininess = v_ambient_shininess.a;
    apply_specular_aa(s, mc);

    vec3 color = vec3(0.0);
    // LIGHT_COUNT, the scene's light count, is a define: the loop unrolls and every uniform-block
    // offset is a constant (on llvmpipe a dynamic index made each fragment gather whole structs).
    for (int i = 0; i < LIGHT_COUNT; ++i) {
        Light light = light_at(i);
        vec3 light_dir_ws = light.info.x == LIGHT_DIRECTIONAL
            ? -light.direction_ws.xyz : normalize(light.position_ws.xyz - v_position_ws);
        // Smooth spotlight cone between the outer and inner half-angles; outside: ambient only.
        // (Point and directional lights store a cone that contains every direction.)
        float cos_angle = dot(-light_dir_ws, light.direction_ws.xyz);
        float cone = smoothstep(light.cone.x, light.cone.y, cos_angle);
        float lit = cone > 0.0 ? cone * light_visibility(i, normal_ws, dpdx_ws, dpdy_ws) : 0.0;
        lit *= parallax_light(mc, light_dir_ws);
        color += blinn_phong(s, light_dir_ws, light.ambient.rgb, light.diffuse.rgb,
                             light.specular.rgb, lit);
    }
    // The seed multiplies the whole lit colour by the colour map; so do we.
#if MATERIAL_COLOR_MAP
    color *= color_map_texel(u_color_map, mc);
#endif
    f_out = vec4(srgb_from_linear(color), 1.0);
#endif
}
