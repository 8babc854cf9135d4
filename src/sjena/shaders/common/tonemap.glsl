// Exposure and tone mapping of the linear radiance before sRGB encoding (RenderSettings.tonemap,
// .exposure). Defines: TONEMAP (one of TONEMAP_NONE, TONEMAP_ACES, TONEMAP_PBR_NEUTRAL), and
// TONE_EXPOSURE (1: multiply by u_exposure; 0: exposure 1, no code).
#ifndef TONEMAP_NONE
#define TONEMAP_NONE 0
#define TONEMAP_ACES 1
#define TONEMAP_PBR_NEUTRAL 2
#endif
#ifndef TONEMAP
#define TONEMAP TONEMAP_NONE
#endif
#ifndef TONE_EXPOSURE
#define TONE_EXPOSURE 0
#endif

uniform float u_exposure;

// Narkowicz, "ACES Filmic Tone Mapping Curve" (2015): a rational fit of the ACES reference
// rendering and output transforms, (x (2.51 x + 0.03)) / (x (2.43 x + 0.59) + 0.14).
vec3 tonemap_aces(vec3 x) {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0);
}

// Khronos PBR Neutral tone mapper (Khronos 3D Formats Working Group, 2024): identity below
// 0.8 - 0.04 after a small toe offset, a rational shoulder and a desaturation toward white above.
vec3 tonemap_pbr_neutral(vec3 color) {
    const float start_compression = 0.8 - 0.04;
    const float desaturation = 0.15;
    float x = min(color.r, min(color.g, color.b));
    float offset = x < 0.08 ? x - 6.25 * x * x : 0.04;
    color -= offset;
    float peak = max(color.r, max(color.g, color.b));
    if (peak < start_compression) return color;
    const float d = 1.0 - start_compression;
    float new_peak = 1.0 - d * d / (peak + d - start_compression);
    color *= new_peak / peak;
    float g = 1.0 - 1.0 / (desaturation * (peak - new_peak) + 1.0);
    return mix(color, vec3(new_peak), g);
}

vec3 tone_mapped(vec3 radiance) {
#if TONE_EXPOSURE
    radiance *= u_exposure;
#endif
#if TONEMAP == TONEMAP_ACES
    return tonemap_aces(radiance);
#elif TONEMAP == TONEMAP_PBR_NEUTRAL
    return tonemap_pbr_neutral(max(radiance, 0.0));
#else
    return radiance;
#endif
}
