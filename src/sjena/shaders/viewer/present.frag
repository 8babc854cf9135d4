#version 330 core
// Composes the viewer's window from the renderer's offscreen frames. Texels are copied one to one
// (texelFetch: no filtering, no scaling), so each window pixel of a colour frame is a byte the
// renderer wrote. In split view, columns left of u_divider_px come from u_left, the rest from
// u_right. Non-colour AOVs are mapped for display as `sjena render` maps them into PNGs.
// Defines: DISPLAY_* (the values of sjena.viewer.present.Display), PALETTE_SIZE (the length of
// render/output.py's CASCADE_COLORS: "none", then one per cascade); the Presenter passes them,
// the defaults let the file compile alone.
#ifndef DISPLAY_GREY
#define DISPLAY_GREY 1
#endif
#ifndef DISPLAY_SIGNED
#define DISPLAY_SIGNED 2
#endif
#ifndef DISPLAY_DEPTH
#define DISPLAY_DEPTH 3
#endif
#ifndef DISPLAY_INDEX
#define DISPLAY_INDEX 4
#endif
#ifndef DISPLAY_CLAMP
#define DISPLAY_CLAMP 5
#endif
#ifndef PALETTE_SIZE
#define PALETTE_SIZE 5
#endif

uniform sampler2D u_left;
uniform sampler2D u_right;
uniform int u_divider_px;
uniform ivec2 u_display;   // Display of the left and right frames
uniform float u_far;       // camera far plane, metres (DEPTH display)
uniform vec3 u_palette[PALETTE_SIZE];  // INDEX display: colour of "none" (-1), then of 0, 1, ...

out vec4 f_out;

vec3 display(vec4 t, int mode) {
    if (mode == DISPLAY_GREY) return vec3(clamp(t.r, 0.0, 1.0));
    if (mode == DISPLAY_SIGNED) return (clamp(t.rgb, -1.0, 1.0) + 1.0) * 0.5;
    if (mode == DISPLAY_DEPTH) return vec3(clamp(t.r / u_far, 0.0, 1.0));
    if (mode == DISPLAY_INDEX) {
        int i = clamp(int(round(t.r)), -1, PALETTE_SIZE - 2) + 1;
        return u_palette[i];
    }
    if (mode == DISPLAY_CLAMP) return clamp(t.rgb, 0.0, 1.0);
    return t.rgb;  // DISPLAY_COPY
}

void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    bool left = p.x < u_divider_px;
    vec4 t = left ? texelFetch(u_left, p, 0) : texelFetch(u_right, p, 0);
    f_out = vec4(display(t, left ? u_display.x : u_display.y), 1.0);
}
