// Lights, one uniform buffer (binding LIGHT_BINDING). Layout mirrors sjena/render/lights.py.
struct Light {
    vec4 position_ws;             // xyz metres
    vec4 direction_ws;            // xyz unit: where the light points
    vec4 ambient;                 // rgb La, linear
    vec4 diffuse;                 // rgb Ld
    vec4 specular;                // rgb Ls
    vec4 cone;                    // x cos(outer half-angle), y cos(inner), z shadowed (0/1)
    mat4 shadow_clip_from_world;  // light's projection * view
    vec4 shadow_tile;             // atlas uv = tile.xy + tile.zw * light uv
    vec4 shadow_bias;             // x constant (m), y normal offset (texels), z texel size per
                                  // metre of distance (m/m), w pcf radius (texels)
    vec4 shadow_depth;            // x near, y far (m), z 1 / map size, w map size (texels)
};

layout(std140) uniform LightBlock {
    Light u_lights[MAX_LIGHTS];
    ivec4 u_light_count;  // x: lights in use
};
