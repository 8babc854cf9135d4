#version 330 core
// Shadow pass: depth only, from the light. Slope-scaled bias comes from glPolygonOffset.
uniform mat4 u_clip_from_world;
in vec3 a_position_os;
in mat4 a_world_from_object;

void main() {
    gl_Position = u_clip_from_world * (a_world_from_object * vec4(a_position_os, 1.0));
}
