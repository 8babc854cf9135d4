#version 330 core
// Scene pass vertex stage: object -> world, with per-instance transforms (instanced draws).
#include "../common/frame.glsl"

in vec3 a_position_os;
in vec3 a_normal_os;
in vec2 a_uv;
in vec4 a_tangent_os;           // xyz tangent, w handedness
in mat4 a_world_from_object;    // per instance
in mat3 a_normal_from_object;   // per instance: inverse transpose of the upper 3x3

uniform vec2 u_uv_scale;

out vec3 v_position_ws;
out vec3 v_normal_ws;
out vec4 v_tangent_ws;
out vec2 v_uv;
flat out mat3 v_normal_from_object;  // for object-space normal maps

void main() {
    vec4 position_ws = a_world_from_object * vec4(a_position_os, 1.0);
    mat3 world_from_object = mat3(a_world_from_object);
    v_position_ws = position_ws.xyz;
    v_normal_ws = a_normal_from_object * a_normal_os;
    // Tangents follow the surface (they are differences of positions), so they take the model
    // matrix itself; a mirroring transform flips the frame's handedness.
    float mirror = determinant(world_from_object) < 0.0 ? -1.0 : 1.0;
    v_tangent_ws = vec4(world_from_object * a_tangent_os.xyz, a_tangent_os.w * mirror);
    v_uv = a_uv * u_uv_scale;
    v_normal_from_object = a_normal_from_object;
    gl_Position = u_clip_from_world * position_ws;
}
