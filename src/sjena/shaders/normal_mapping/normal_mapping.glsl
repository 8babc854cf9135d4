// Tangent-space normal mapping (Cohen et al. 1998; Kilgard 2000). The map stores the unit normal
// in the frame (T, B, N) remapped to [0, 1]; B = w * cross(N, T) with w the tangent's handedness
// (glTF / MikkTSpace convention).

// Decode one texel to a unit tangent-space normal. `strength` scales the tilt (xy), as glTF's
// normalTexture.scale; `green_sign` is +1 for the OpenGL convention, -1 for DirectX (-Y in green).
vec3 decode_normal_ts(vec3 texel, float strength, float green_sign) {
    vec3 n_ts = texel * 2.0 - 1.0;
    n_ts.y *= green_sign;
    n_ts.xy *= strength;
    return normalize(n_ts);
}

// Tangent space -> world space. T is re-orthogonalised against N per fragment (Gram-Schmidt)
// because interpolation across the triangle breaks orthogonality.
vec3 perturb_normal_ws(vec3 normal_ws, vec4 tangent_ws, vec3 n_ts) {
    vec3 n = normalize(normal_ws);
    vec3 t = tangent_ws.xyz - n * dot(n, tangent_ws.xyz);
    float len_t = length(t);
    if (len_t < 1e-6) return n;  // no usable tangent (degenerate uvs): keep the vertex normal
    t /= len_t;
    vec3 b = (tangent_ws.w < 0.0 ? -1.0 : 1.0) * cross(n, t);
    return normalize(mat3(t, b, n) * n_ts);
}

// Two-channel maps (BC5 / 3Dc) store x and y only; z >= 0 is rebuilt from |n| = 1 before the
// convention and strength are applied, as for a three-channel texel.
vec3 decode_normal_xy(vec2 texel, float strength, float green_sign) {
    vec2 xy = texel * 2.0 - 1.0;
    vec3 n_ts = vec3(xy, sqrt(max(1.0 - dot(xy, xy), 0.0)));
    n_ts.y *= green_sign;
    n_ts.xy *= strength;
    return normalize(n_ts);
}
