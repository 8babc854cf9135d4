// Shadow-map lookup for one light: project, bias, filter. Needs lights.glsl.
// All maps live in one depth atlas; u_shadow_atlas is bound with a comparison sampler
// (GL_COMPARE_REF_TO_TEXTURE, GL_LEQUAL, linear), so each fetch returns the bilinearly weighted
// fraction of the 2x2 texels whose stored depth >= the reference: 1 = lit.
uniform sampler2DShadow u_shadow_atlas;

struct ShadowCoord {
    vec2 uv;        // light uv in [0, 1] (before the atlas tile transform)
    float depth;    // biased reference depth at uv, window space [0, 1]
    vec2 dz_duv;    // receiver plane: d(depth)/d(uv), for the receiver-plane depth bias
    float footprint_bias;  // depth spread of the receiver plane over one bilinear footprint
    vec4 tile;      // atlas tile: uv_atlas = tile.xy + tile.zw * uv
    float texel;    // one texel in light uv
};

// The one comparison every filter shares: a bilinear hardware compare at light uv `uv`, against
// the receiver plane's depth extrapolated to `uv` (receiver-plane depth bias, Isidoro 2006), so
// that taps away from the pixel's own position do not compare the receiver with itself at the
// wrong depth. uv is clamped half a texel inside the light's tile: no tap reads another tile.
float shadow_compare(ShadowCoord sc, vec2 uv) {
    vec2 inner = clamp(uv, vec2(0.5 * sc.texel), vec2(1.0 - 0.5 * sc.texel));
    float ref = sc.depth + dot(inner - sc.uv, sc.dz_duv) - sc.footprint_bias;
    return texture(u_shadow_atlas, vec3(sc.tile.xy + sc.tile.zw * inner, ref));
}

#include "filters.glsl"

// Light uv (xy, [0, 1]) and window depth (z, [0, 1]) of a world point; w = clip w (distance).
vec4 light_uvz(Light light, vec3 position_ws) {
    vec4 clip = light.shadow_clip_from_world * vec4(position_ws, 1.0);
    return vec4(clip.xyz / clip.w * 0.5 + 0.5, clip.w);
}

// d(depth)/d(uv) of the receiver's plane from its screen-space derivatives (Isidoro 2006):
// invert the 2x2 Jacobian d(uv)/d(screen). Zero where it is singular (seen edge-on).
vec2 receiver_plane_slope(vec3 duvz_dx, vec3 duvz_dy) {
    float det = duvz_dx.x * duvz_dy.y - duvz_dx.y * duvz_dy.x;
    if (abs(det) < 1e-20) return vec2(0.0);
    return vec2(duvz_dy.y * duvz_dx.z - duvz_dx.y * duvz_dy.z,
                duvz_dx.x * duvz_dy.z - duvz_dy.x * duvz_dx.z) / det;
}

// Visibility of light `i` from world position `position_ws` with geometric normal `normal_ws`:
// 1 = fully lit, 0 = fully shadowed. Points outside the light's frustum are lit.
// dpdx_ws, dpdy_ws: screen-space derivatives of the position, taken by the caller in uniform
// control flow (derivatives inside the per-light branches would be undefined).
float shadow_visibility(int i, vec3 position_ws, vec3 normal_ws, vec3 dpdx_ws, vec3 dpdy_ws) {
    Light light = u_lights[i];
    vec3 to_light = normalize(light.position_ws.xyz - position_ws);
    float n_dot_l = clamp(dot(normal_ws, to_light), 0.0, 1.0);

    // Normal offset (Holbert 2011): move the receiver along its normal by a number of texels of
    // the shadow map's footprint at the receiver's distance, more at grazing light.
    vec4 clip0 = light.shadow_clip_from_world * vec4(position_ws, 1.0);
    float texel_ws = light.shadow_bias.z * max(clip0.w, 0.0);
    float sin_angle = sqrt(1.0 - n_dot_l * n_dot_l);
    vec3 p_ws = position_ws + normal_ws * (light.shadow_bias.y * texel_ws * sin_angle);

    vec4 uvz = light_uvz(light, p_ws);
    // The frustum bounds the casters (see fit_spot_frustum): beside it or in front of its near
    // plane nothing is in the way; beyond its far plane every caster texel is in front, which
    // a reference depth clamped to 1 gets right.
    if (uvz.w <= 0.0 || uvz.z < 0.0) return 1.0;
    if (any(greaterThan(abs(uvz.xy - 0.5), vec2(0.5)))) return 1.0;
    uvz.z = min(uvz.z, 1.0);

    // Constant bias, given in metres along the light ray, converted to window depth at this
    // distance: z_w(d) = f/(f-n) * (1 - n/d)  =>  dz_w/dd = f n / ((f-n) d^2), with d = clip w.
    float n = light.shadow_depth.x, f = light.shadow_depth.y;
    float bias_w = light.shadow_bias.x * f * n / ((f - n) * uvz.w * uvz.w);

    ShadowCoord sc;
    sc.uv = uvz.xy;
    sc.depth = uvz.z - bias_w;
    sc.texel = light.shadow_depth.z;
    sc.dz_duv = receiver_plane_slope(light_uvz(light, p_ws + dpdx_ws).xyz - uvz.xyz,
                                     light_uvz(light, p_ws + dpdy_ws).xyz - uvz.xyz);
    // Steep receivers (near edge-on to the light) give unbounded slopes; clamp them.
    float max_slope = SHADOW_MAX_RECEIVER_SLOPE / sc.texel;
    sc.dz_duv = clamp(sc.dz_duv, vec2(-max_slope), vec2(max_slope));
    // A bilinear tap spans +-1/2 texel around its uv: the plane varies that much within it.
    sc.footprint_bias = 0.5 * sc.texel * (abs(sc.dz_duv.x) + abs(sc.dz_duv.y));
    sc.tile = light.shadow_tile;
    return shadow_filter(sc, light.shadow_bias.w);
}
