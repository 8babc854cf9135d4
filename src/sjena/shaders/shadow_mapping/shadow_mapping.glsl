// Shadow-map lookup for one light: project, bias, filter. Needs lights.glsl.
// All maps live in one depth atlas; u_shadow_atlas is bound with a comparison sampler
// (GL_COMPARE_REF_TO_TEXTURE, GL_LEQUAL, linear), so each fetch returns the bilinearly weighted
// fraction of the 2x2 texels whose stored depth >= the reference: 1 = lit.
uniform sampler2DShadow u_shadow_atlas;

struct ShadowCoord {
    vec2 uv;       // light uv in [0, 1] (before the atlas tile transform)
    float depth;   // biased reference depth, window space [0, 1]
    vec4 tile;     // atlas tile: uv_atlas = tile.xy + tile.zw * uv
    float texel;   // one texel in light uv
};

// The one comparison every filter shares: a bilinear hardware compare at light uv `uv`,
// clamped half a texel inside the light's tile so that no tap reads a neighbouring tile.
float shadow_compare(ShadowCoord sc, vec2 uv) {
    vec2 inner = clamp(uv, vec2(0.5 * sc.texel), vec2(1.0 - 0.5 * sc.texel));
    return texture(u_shadow_atlas, vec3(sc.tile.xy + sc.tile.zw * inner, sc.depth));
}

#include "filters.glsl"

// Visibility of light `i` from world position `position_ws` with geometric normal `normal_ws`:
// 1 = fully lit, 0 = fully shadowed. Points outside the light's frustum are lit.
float shadow_visibility(int i, vec3 position_ws, vec3 normal_ws) {
    Light light = u_lights[i];
    vec3 to_light = normalize(light.position_ws.xyz - position_ws);
    float n_dot_l = clamp(dot(normal_ws, to_light), 0.0, 1.0);

    // Normal offset (Holbert 2011): move the receiver along its normal by a number of texels of
    // the shadow map's footprint at the receiver's distance, more at grazing light.
    vec4 clip0 = light.shadow_clip_from_world * vec4(position_ws, 1.0);
    float texel_ws = light.shadow_bias.z * max(clip0.w, 0.0);
    float sin_angle = sqrt(1.0 - n_dot_l * n_dot_l);
    vec3 offset_ws = normal_ws * (light.shadow_bias.y * texel_ws * sin_angle);
    vec4 clip = light.shadow_clip_from_world * vec4(position_ws + offset_ws, 1.0);

    if (clip.w <= 0.0) return 1.0;  // behind the light: outside its frustum
    vec3 ndc = clip.xyz / clip.w;
    if (any(greaterThan(abs(ndc), vec3(1.0)))) return 1.0;  // outside the frustum: lit

    // Constant bias, given in metres along the light ray, converted to window depth at this
    // distance: z_w(d) = f/(f-n) * (1 - n/d)  =>  dz_w/dd = f n / ((f-n) d^2), with d = clip.w.
    float n = light.shadow_depth.x, f = light.shadow_depth.y;
    float bias_w = light.shadow_bias.x * f * n / ((f - n) * clip.w * clip.w);

    ShadowCoord sc;
    sc.uv = ndc.xy * 0.5 + 0.5;
    sc.depth = (ndc.z * 0.5 + 0.5) - bias_w;
    sc.tile = light.shadow_tile;
    sc.texel = light.shadow_depth.z;
    return shadow_filter(sc, light.shadow_bias.w);
}
