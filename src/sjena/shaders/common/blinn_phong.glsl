// Blinn-Phong as the seed lab describes it (Blinn 1977), with the seed's mistakes fixed:
// n.l (not n.1), the specular lobe clamped at 0 and present only where n.l > 0, and the lit/shadow
// decision applied to diffuse and specular alike.
struct Surface {
    vec3 position_ws;
    vec3 normal_ws;      // shading normal, unit
    vec3 view_dir_ws;    // unit, surface -> eye
    vec3 ambient;        // Ma
    vec3 diffuse;        // Md
    vec3 specular;       // Ms
    float shininess;
};

// Light reflected toward the eye. `visibility` (shadow) and `cone` scale diffuse and specular;
// ambient stays, so a shadowed or out-of-cone point keeps Ma*La as in the seed.
vec3 blinn_phong(Surface s, vec3 light_dir_ws, vec3 la, vec3 ld, vec3 ls, float lit) {
    float n_dot_l = max(dot(s.normal_ws, light_dir_ws), 0.0);
    vec3 half_ws = normalize(light_dir_ws + s.view_dir_ws);
    float spec = n_dot_l > 0.0 ? pow(max(dot(s.normal_ws, half_ws), 0.0), s.shininess) : 0.0;
    return s.ambient * la + lit * (s.diffuse * ld * n_dot_l + s.specular * ls * spec);
}
