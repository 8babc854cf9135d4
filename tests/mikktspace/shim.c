/* ctypes entry point for the MikkTSpace reference: an indexed triangle mesh in, one tangent
 * (xyz, sign) per face corner out, (3 * nfaces, 4) floats. */
#include "mikktspace.h"

typedef struct {
    int faces;
    const float *positions, *normals, *uvs;
    const unsigned *indices;
    float *out;
} Mesh;

static const Mesh *mesh(const SMikkTSpaceContext *c) { return (const Mesh *)c->m_pUserData; }
static int num_faces(const SMikkTSpaceContext *c) { return mesh(c)->faces; }
static int corners(const SMikkTSpaceContext *c, int f) { (void)c; (void)f; return 3; }
static unsigned vertex(const SMikkTSpaceContext *c, int f, int k) {
    return mesh(c)->indices[3 * f + k];
}
static void position(const SMikkTSpaceContext *c, float o[], int f, int k) {
    for (int i = 0; i < 3; ++i) o[i] = mesh(c)->positions[3 * vertex(c, f, k) + i];
}
static void normal(const SMikkTSpaceContext *c, float o[], int f, int k) {
    for (int i = 0; i < 3; ++i) o[i] = mesh(c)->normals[3 * vertex(c, f, k) + i];
}
static void texcoord(const SMikkTSpaceContext *c, float o[], int f, int k) {
    for (int i = 0; i < 2; ++i) o[i] = mesh(c)->uvs[2 * vertex(c, f, k) + i];
}
static void store(const SMikkTSpaceContext *c, const float t[], float sign, int f, int k) {
    float *o = ((Mesh *)c->m_pUserData)->out + 4 * (3 * f + k);
    o[0] = t[0]; o[1] = t[1]; o[2] = t[2]; o[3] = sign;
}

int mikk_tangents(int faces, const float *positions, const float *normals, const float *uvs,
                  const unsigned *indices, float *out) {
    Mesh m = {faces, positions, normals, uvs, indices, out};
    SMikkTSpaceInterface iface = {0};
    iface.m_getNumFaces = num_faces;
    iface.m_getNumVerticesOfFace = corners;
    iface.m_getPosition = position;
    iface.m_getNormal = normal;
    iface.m_getTexCoord = texcoord;
    iface.m_setTSpaceBasic = store;
    SMikkTSpaceContext ctx = {&iface, &m};
    return genTangSpaceDefault(&ctx);
}
