#version 330 core
// Scene pass fragment stage: the interpolants and their hardware screen derivatives, shaded by
// shade.glsl (which lists the defines).
#define SHADE_PIXEL gl_FragCoord.xy
#include "shade.glsl"

in vec3 v_position_ws;
in vec3 v_normal_ws;
in vec4 v_tangent_ws;
in vec2 v_uv;
#if OBJECT_SPACE_NORMAL_MAP
flat in mat3 v_normal_from_object;  // world from object, for normals (times |det|)
#endif
flat in vec4 v_ambient_shininess;  // Ma, shininess
flat in vec3 v_diffuse;            // Md
flat in vec3 v_specular;           // Ms

out vec4 f_out;

void main() {
    Fragment f;
    f.position_ws = v_position_ws;
    f.normal_ws = v_normal_ws;
    f.tangent_ws = v_tangent_ws;
    f.uv = v_uv;
    // Taken here, in uniform control flow: derivatives inside branches would be undefined.
    f.dp_dx_ws = dFdx(v_position_ws);
    f.dp_dy_ws = dFdy(v_position_ws);
    f.duv_dx = dFdx(v_uv);
    f.duv_dy = dFdy(v_uv);
#if OBJECT_SPACE_NORMAL_MAP
    f.normal_from_object = v_normal_from_object;
#else
    f.normal_from_object = mat3(1.0);  // unused: no object-space normal map
#endif
    f.ambient_shininess = v_ambient_shininess;
    f.diffuse = v_diffuse;
    f.specular = v_specular;
    f_out = shade(f);
}
