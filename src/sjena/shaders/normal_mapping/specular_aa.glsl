// Specular anti-aliasing for normal maps. A minified normal map averages the normals under a
// pixel; shading the one averaged normal with the original exponent gives a highlight that is too
// narrow (and sparkles as the pixel footprint moves). The spread of the normals under the
// footprint is read from a texture of slope moments, filtered by the same mip chain and
// anisotropic lookups as the map (LEAN mapping's moments: Olano and Baker, "LEAN mapping", I3D
// 2010), and the Blinn-Phong lobe is widened by it with Toksvig's rule ("Mipmapping normal maps",
// JGT 10(3), 2005): a lobe cos^s ~ exp(-s theta^2 / 2) convolved with normals of per-axis slope
// variance var is exp(-s' theta^2 / 2) with 1/s' = 1/s + var, scaled by (1 + s') / (1 + s) so
// that it reflects the same energy. Needs surface_maps.glsl and blinn_phong.glsl.
#include "../common/blinn_phong.glsl"
#include "surface_maps.glsl"

// Defines (normal_mapping.material_defines and SHADER_DEFINES; the renderer passes them, the
// defaults, a material without maps, let the file compile alone):
#ifndef MATERIAL_NORMAL_MAP
#define MATERIAL_NORMAL_MAP 0
#endif
#ifndef MATERIAL_NORMAL_MAP_SPACE
#define MATERIAL_NORMAL_MAP_SPACE 0
#endif
#ifndef MATERIAL_SPECULAR_AA
#define MATERIAL_SPECULAR_AA 0
#endif
#ifndef NORMAL_MAP_SPACE_OBJECT
#define NORMAL_MAP_SPACE_OBJECT 1
#endif
#ifndef SPECULAR_AA_MIN_NORMAL_LENGTH
#define SPECULAR_AA_MIN_NORMAL_LENGTH 0.001
#endif
// Compiled in for materials with MATERIAL_NORMAL_MAP and MATERIAL_SPECULAR_AA.
uniform sampler2D u_normal_moments;  // tangent space: (E[bx], E[by], E[bx^2 + by^2]) of the
                                     // slopes b = xy / z; object space: (E[n]) of unit normals

// The per-axis variance of the normals' slopes under the pixel's footprint (0 without a map).
float specular_aa_variance(MapCoords mc) {
#if MATERIAL_NORMAL_MAP && MATERIAL_SPECULAR_AA
    vec3 m = sample_map(u_normal_moments, u_normal_map_transform, mc).xyz;
#if MATERIAL_NORMAL_MAP_SPACE == NORMAL_MAP_SPACE_OBJECT
    // Toksvig's variance from the length of the averaged unit normal.
    float len = max(length(m), SPECULAR_AA_MIN_NORMAL_LENGTH);
    return max(1.0 - len, 0.0) / len;
#else
    // Slopes scale with the strength; per axis, half the trace of their covariance.
    float k = u_normal_map_strength;
    return 0.5 * k * k * max(m.z - dot(m.xy, m.xy), 0.0);
#endif
#else
    return 0.0;
#endif
}

void apply_specular_aa(inout Surface s, MapCoords mc) {
#if MATERIAL_NORMAL_MAP && MATERIAL_SPECULAR_AA
    float variance = specular_aa_variance(mc);
    float shininess = s.shininess / (1.0 + s.shininess * variance);
    s.specular *= (1.0 + shininess) / (1.0 + s.shininess);
    s.shininess = shininess;
#endif
}
