#version 330 core
// The shadow-map debug view: one light's views (a spot light's map, a point light's six cube
// faces, a sun's cascades) side by side across the frame, each texel's stored depth linear and
// normalised over its view's depth range (1 = no caster), resampled to the frame (nearest).
#include "../common/lights.glsl"

uniform sampler2D u_shadow_depth;  // the atlas, raw depths
uniform int u_light;

in vec2 v_uv;
out vec4 f_out;

void main() {
    Light light = u_lights[u_light];
    int count = light.info.w;
    if (count == 0) {
        f_out = vec4(0.0);
        return;
    }
    float x = clamp(v_uv.x, 0.0, 1.0) * float(count);
    int k = min(int(x), count - 1);
    ShadowView view = u_shadow_views[light.info.z + k];
    vec2 uv = vec2(x - float(k), v_uv.y);
    float z = texture(u_shadow_depth, view.tile.xy + view.tile.zw * uv).r;
    float n = view.depth.x, f = view.depth.y;
    float d = view.depth.w > 0.5 ? z : (n * f / (f - z * (f - n)) - n) / (f - n);
    f_out = vec4(vec3(clamp(d, 0.0, 1.0)), 1.0);
}
