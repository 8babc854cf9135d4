#version 330 core
// One triangle covering the viewport; the fragment stage addresses texels by gl_FragCoord.
void main() {
    vec2 p = vec2(float(gl_VertexID & 1), float(gl_VertexID >> 1)) * 4.0 - 1.0;
    gl_Position = vec4(p, 0.0, 1.0);
}
