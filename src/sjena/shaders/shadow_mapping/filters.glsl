// Shadow filters: named functions over shadow_compare(); SHADOW_FILTER (generated from the
// Python enum sjena.render.shadow_mapping.ShadowFilter) picks which one shadow_filter() is.

// The seed's test: one texel, lit or not. Sampling exactly at the texel centre makes the bilinear
// compare return that single texel's result.
float shadow_hard(ShadowCoord sc) {
    vec2 centre = (floor(sc.uv / sc.texel) + 0.5) * sc.texel;
    return shadow_compare(sc, centre);
}

// Percentage-closer filtering (Reeves, Salesin, Cook 1987) over a (2r+1)^2 grid of bilinear
// compares one texel apart: a box of compares convolved with the hardware tent.
float shadow_pcf(ShadowCoord sc, float radius_texels) {
    int r = int(radius_texels);
    float sum = 0.0;
    for (int y = -r; y <= r; ++y)
        for (int x = -r; x <= r; ++x)
            sum += shadow_compare(sc, sc.uv + vec2(x, y) * sc.texel);
    float taps = float((2 * r + 1) * (2 * r + 1));
    return sum / taps;
}

float shadow_filter(ShadowCoord sc, float radius_texels) {
#if SHADOW_FILTER == SHADOW_FILTER_HARD
    return shadow_hard(sc);
#elif SHADOW_FILTER == SHADOW_FILTER_PCF
    return shadow_pcf(sc, radius_texels);
#else
#error "unknown SHADOW_FILTER"
#endif
}
