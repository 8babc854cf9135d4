// The metallic-roughness BRDF of the glTF 2.0 specification, Appendix B ("BRDF Implementation"),
// in linear space:
//   metal_brdf      = specular_brdf(alpha) * (base + (1 - base) (1 - |VdotH|)^5)   (conductor)
//   dielectric_brdf = mix(diffuse_brdf(base), specular_brdf(alpha),
//                         0.04 + (1 - 0.04) (1 - |VdotH|)^5)                    (fresnel_mix)
//   material        = mix(dielectric_brdf, metal_brdf, metallic)
// with alpha = roughness^2, diffuse_brdf = base / pi (Lambert), specular_brdf = V * D:
//   D = alpha^2 chi+(NdotH) / (pi ((NdotH)^2 (alpha^2 - 1) + 1)^2)       (GGX, Trowbridge-Reitz)
//   V = 0.5 / (NdotL sqrt(NdotV^2 (1 - alpha^2) + alpha^2)
//              + NdotV sqrt(NdotL^2 (1 - alpha^2) + alpha^2))      (Smith, height-correlated)
// and Schlick's Fresnel with F0 = 0.04 for dielectrics (an index of refraction of 1.5).
// The written-out mix is kept (rather than the spec's folded c_diff / f0 form) so that the
// dielectric's diffuse is weighted by its own Fresnel term exactly as the spec's layering says.
// sjena/reference/pbr.py evaluates the same formulas in numpy (the tests compare the two).

#ifndef PBR_DIELECTRIC_F0
#define PBR_DIELECTRIC_F0 0.04
#endif
#ifndef PBR_PI
#define PBR_PI 3.14159265358979
#endif
// Perceptual roughness floor: GGX's D is a delta at 0. Filament's desktop
// MIN_PERCEPTUAL_ROUGHNESS ("Filament", section "Roughness remapping and clamping").
#ifndef PBR_MIN_ROUGHNESS
#define PBR_MIN_ROUGHNESS 0.045
#endif
// NdotV floor: normal-mapped normals can face slightly away from the eye.
#ifndef PBR_MIN_N_DOT_V
#define PBR_MIN_N_DOT_V 1e-4
#endif

struct PBRSurface {
    vec3 normal_ws;      // shading normal, unit
    vec3 view_dir_ws;    // unit, surface -> eye
    vec3 base_color;     // linear: factor x texture
    float metallic;      // [0, 1]
    float alpha_sq;      // (roughness^2)^2, clamped, widened by specular anti-aliasing
    float occlusion;     // ambient occlusion, [0, 1]
    vec3 emissive;       // emitted radiance
};

float pbr_d_ggx(float n_dot_h, float alpha_sq) {
    float f = n_dot_h * n_dot_h * (alpha_sq - 1.0) + 1.0;
    return n_dot_h > 0.0 ? alpha_sq / (PBR_PI * f * f) : 0.0;
}

float pbr_v_smith_ggx_correlated(float n_dot_l, float n_dot_v, float alpha_sq) {
    float gv = n_dot_l * sqrt(n_dot_v * n_dot_v * (1.0 - alpha_sq) + alpha_sq);
    float gl = n_dot_v * sqrt(n_dot_l * n_dot_l * (1.0 - alpha_sq) + alpha_sq);
    return 0.5 / max(gv + gl, 1e-12);
}

// f(l, v) * NdotL: what a unit of perpendicular irradiance from direction l reflects to v.
vec3 pbr_brdf_cos(PBRSurface s, vec3 light_dir_ws) {
    float n_dot_l = dot(s.normal_ws, light_dir_ws);
    if (n_dot_l <= 0.0) return vec3(0.0);
    float n_dot_v = max(dot(s.normal_ws, s.view_dir_ws), PBR_MIN_N_DOT_V);
    vec3 h = normalize(light_dir_ws + s.view_dir_ws);
    float v_dot_h = abs(dot(s.view_dir_ws, h));
    float specular = pbr_v_smith_ggx_correlated(n_dot_l, n_dot_v, s.alpha_sq)
                   * pbr_d_ggx(dot(s.normal_ws, h), s.alpha_sq);
    float schlick = pow(1.0 - v_dot_h, 5.0);
    vec3 metal = specular * (s.base_color + (1.0 - s.base_color) * schlick);
    float fr = PBR_DIELECTRIC_F0 + (1.0 - PBR_DIELECTRIC_F0) * schlick;
    vec3 dielectric = mix(s.base_color / PBR_PI, vec3(specular), fr);
    return mix(dielectric, metal, s.metallic) * n_dot_l;
}

// Light reflected from a uniform ambient radiance la: a constant environment, not image-based
// lighting. Diffuse albedo c_diff = base (1 - metallic); the specular's directional albedo is
// Karis's analytic fit of the split-sum environment BRDF ("Physically Based Shading on Mobile",
// 2014), with f0 = mix(0.04, base, metallic). Occlusion scales this term only.
vec3 pbr_ambient(PBRSurface s, vec3 la) {
    float n_dot_v = max(dot(s.normal_ws, s.view_dir_ws), PBR_MIN_N_DOT_V);
    float roughness = sqrt(sqrt(s.alpha_sq));
    const vec4 c0 = vec4(-1.0, -0.0275, -0.572, 0.022);
    const vec4 c1 = vec4(1.0, 0.0425, 1.04, -0.04);
    vec4 r = roughness * c0 + c1;
    float a004 = min(r.x * r.x, exp2(-9.28 * n_dot_v)) * r.x + r.y;
    vec2 ab = vec2(-1.04, 1.04) * a004 + r.zw;
    vec3 f0 = mix(vec3(PBR_DIELECTRIC_F0), s.base_color, s.metallic);
    vec3 albedo = s.base_color * (1.0 - s.metallic) + f0 * ab.x + ab.y;
    return la * albedo * s.occlusion;
}
