#version 330 core
// One direction of a separable Gaussian over EVSM moments, within one atlas tile: taps outside
// the tile are clamped to its edge, so tiles never bleed into each other.
uniform sampler2D u_source;
uniform ivec4 u_tile;       // x, y, size, radius (texels)
uniform ivec2 u_direction;  // (1, 0) or (0, 1)
out vec4 f_moments;

void main() {
    ivec2 texel = ivec2(gl_FragCoord.xy);
    int radius = u_tile.w;
    // sigma = radius / 2 puts the kernel's edge at 2 sigma (95 % of its weight inside).
    float sigma = max(float(radius) * 0.5, 0.5);
    vec4 sum = vec4(0.0);
    float weights = 0.0;
    for (int k = -radius; k <= radius; ++k) {
        ivec2 t = clamp(texel + k * u_direction, u_tile.xy, u_tile.xy + u_tile.z - 1);
        float w = exp(-0.5 * float(k * k) / (sigma * sigma));
        sum += w * texelFetch(u_source, t, 0);
        weights += w;
    }
    f_moments = sum / weights;
}
