#version 330 core
// Level-0 moments of a normal map for specular anti-aliasing (specular_aa.glsl reads them), one
// fragment per texel, the texel fetched unfiltered. normal_mapping.build_moments draws this into
// a float target the size of the map and then lets the GPU build the mip chain: its box filter
// averages the moments, which is what filtering them needs (LEAN mapping: Olano and Baker, I3D
// 2010; Toksvig, JGT 10(3), 2005).
//   tangent space: (b.x, b.y, |b|^2) of the slope b = n.xy / max(n.z, NORMAL_MOMENTS_SLOPE_MIN_Z)
//     of the decoded texel n = 2 * texel - 1, not normalised (z rebuilt as sqrt(1 - x^2 - y^2)
//     for xy maps).
//     Slopes scale linearly with the material's strength, so one texture serves every strength.
//   object space: the unit normal n / |n|, whose filtered length is Toksvig's 1 - variance
//     measure with no 8-bit quantisation in it.
#ifndef NORMAL_MAP_SPACE_TANGENT
#define NORMAL_MAP_SPACE_TANGENT 0
#endif
#ifndef NORMAL_MAP_SPACE_OBJECT
#define NORMAL_MAP_SPACE_OBJECT 1
#endif
#ifndef NORMAL_MAP_ENCODING_XYZ
#define NORMAL_MAP_ENCODING_XYZ 0
#endif
#ifndef NORMAL_MAP_ENCODING_XY
#define NORMAL_MAP_ENCODING_XY 1
#endif
#ifndef NORMAL_MOMENTS_SPACE
#define NORMAL_MOMENTS_SPACE NORMAL_MAP_SPACE_TANGENT
#endif
#ifndef NORMAL_MOMENTS_ENCODING
#define NORMAL_MOMENTS_ENCODING NORMAL_MAP_ENCODING_XYZ
#endif
// A normal this close to the tangent plane has its slope taken at this z (slope 16 at most), so
// that the moments of extreme texels stay finite.
#ifndef NORMAL_MOMENTS_SLOPE_MIN_Z
#define NORMAL_MOMENTS_SLOPE_MIN_Z 0.0625
#endif

uniform sampler2D u_normal_map;  // the uploaded 8-bit map, linear, 2 to 4 channels
out vec4 f_moments;              // .xyz; .w is 0 (a four-channel target where three do not draw)

void main() {
    vec4 texel = texelFetch(u_normal_map, ivec2(gl_FragCoord.xy), 0);
    // In units of 1/255: the stored byte k exactly (a unorm read may be an ulp off k / 255), so
    // i = 2 k - 255 and n = i / 255. Every sum of squares of i below is an integer under 2^24,
    // exact in float32, so each moment is one rounded division (or square root): computed as
    // 2 k / 255 - 1 in float32 the decode alone cancels to 1e-5 of relative error near k = 128,
    // where most tangent-space texels are, and the rebuilt z of an xy map far worse at grazing.
    vec3 i = 2.0 * round(texel.xyz * 255.0) - 255.0;
#if NORMAL_MOMENTS_SPACE == NORMAL_MAP_SPACE_OBJECT
    // |i| >= sqrt(3) (2 k - 255 is odd, never 0): no division by zero.
    f_moments = vec4(i / sqrt(dot(i, i)), 0.0);
#else
    float xy2 = dot(i.xy, i.xy);
    // The slope's denominator max(n.z, SLOPE_MIN_Z) times 255, and its square.
    float z_min = 255.0 * NORMAL_MOMENTS_SLOPE_MIN_Z;
#if NORMAL_MOMENTS_ENCODING == NORMAL_MAP_ENCODING_XY
    float z2 = max(255.0 * 255.0 - xy2, 0.0);  // z = sqrt(1 - x^2 - y^2), times 255, squared
    float z = max(sqrt(z2), z_min);
    float denom2 = max(z2, z_min * z_min);
#else
    float z = max(i.z, z_min);
    float denom2 = z * z;
#endif
    f_moments = vec4(i.xy / z, xy2 / denom2, 0.0);
#endif
}
