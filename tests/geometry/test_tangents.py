"""Tests for sjena.geometry: tangent generation and procedural primitives.

Expected values are computed independently of the code under test: analytic surface frames,
uv derivatives solved per triangle with numpy's linear algebra, and MikkTSpace's own output for
a small mesh (generated once with the reference mikktspace.c, genTangSpaceDefault).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.geometry import primitives
from sjena.geometry.tangents import generate_tangents, split_mirrored_vertices
from sjena.scene.model import Mesh

Y = np.array([0.0, 1.0, 0.0])


def all_primitives():
    return [
        primitives.cube(2.0),
        primitives.plane((3.0, 2.0), (4, 3), (2.0, 1.5)),
        primitives.uv_sphere(1.5, 24, 12),
        primitives.torus(1.0, 0.3, 24, 12),
    ]


def uv_derivatives(mesh_or_arrays):
    """Per-triangle dP/du and dP/dv, each (M, 3), from the 2x2 system [e1 e2] = J [d1 d2]."""
    if isinstance(mesh_or_arrays, Mesh):
        p, uv, idx = mesh_or_arrays.positions, mesh_or_arrays.uvs, mesh_or_arrays.indices
    else:
        p, uv, idx = mesh_or_arrays
    p = np.asarray(p, np.float64)[idx]
    uv = np.asarray(uv, np.float64)[idx]
    e = np.stack([p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]], axis=2)  # (M, 3, 2)
    d = np.stack([uv[:, 1] - uv[:, 0], uv[:, 2] - uv[:, 0]], axis=2)  # (M, 2, 2)
    j = e @ np.linalg.inv(d)
    return j[:, :, 0], j[:, :, 1]


def unit(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# ---- primitives: counts and layout ---------------------------------------------------------


def test_cube_counts_and_extent():
    m = primitives.cube(3.0)
    assert len(m.positions) == 24 and m.triangle_count == 12
    assert np.allclose(np.abs(m.positions), 1.5)
    assert np.allclose(m.positions.mean(axis=0), 0.0)
    assert m.indices.dtype == np.uint32 and m.tangents.shape == (24, 4)


def test_plane_counts_and_layout():
    m = primitives.plane((4.0, 2.0), (5, 3), (2.0, 3.0))
    assert len(m.positions) == 6 * 4 and m.triangle_count == 2 * 5 * 3
    assert np.allclose(m.positions[:, 1], 0.0)
    lo, hi = m.bounds()
    assert np.allclose(lo, [-2, 0, -1]) and np.allclose(hi, [2, 0, 1])
    assert np.allclose(m.normals, Y)
    # u along +X, v along -Z: uv is an affine function of (x, z) fixed by the corners.
    x, z = m.positions[:, 0], m.positions[:, 2]
    assert np.allclose(m.uvs[:, 0], (x + 2.0) / 4.0 * 2.0, atol=1e-6)
    assert np.allclose(m.uvs[:, 1], (1.0 - z) / 2.0 * 3.0, atol=1e-6)


def test_sphere_counts_and_radius():
    m = primitives.uv_sphere(2.0, 16, 8)
    assert len(m.positions) == 7 * 17 + 2 * 16
    assert m.triangle_count == 2 * 16 * 8 - 2 * 16
    assert np.allclose(np.linalg.norm(m.positions, axis=1), 2.0, atol=1e-6)
    # Seam duplicated: the u = 0 and u = 1 columns coincide in position.
    a = m.positions[m.uvs[:, 0] == 0.0]
    b = m.positions[m.uvs[:, 0] == 1.0]
    assert len(a) == len(b) == 7 and np.allclose(a, b, atol=1e-6)
    # v = 1 is the north pole (+Y), u = 0.5 faces +Z on the equator.
    assert np.allclose(m.positions[m.uvs[:, 1] == 1.0], [0, 2, 0], atol=1e-6)
    eq = m.positions[(m.uvs[:, 0] == 0.5) & (m.uvs[:, 1] == 0.5)]
    assert np.allclose(eq, [[0, 0, 2]], atol=1e-6)


def test_torus_counts_and_shape():
    m = primitives.torus(2.0, 0.5, 12, 6)
    assert len(m.positions) == 13 * 7 and m.triangle_count == 2 * 12 * 6
    ring = np.linalg.norm(m.positions[:, [0, 2]], axis=1)
    # Distance from the tube's centre circle is the minor radius.
    assert np.allclose(np.hypot(ring - 2.0, m.positions[:, 1]), 0.5, atol=1e-6)


# ---- primitives: normals, winding, tangents -------------------------------------------------


@pytest.mark.parametrize("mesh", all_primitives(), ids=lambda m: m.name)
def test_normals_unit_and_winding_ccw_from_outside(mesh):
    assert np.allclose(np.linalg.norm(mesh.normals, axis=1), 1.0, atol=1e-6)
    p = mesh.positions.astype(np.float64)[mesh.indices]
    face = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert (np.linalg.norm(face, axis=1) > 0).all()
    # CCW seen from the side the normals point to: the face normal agrees with each corner's.
    assert (np.einsum("mj,mkj->mk", face, mesh.normals[mesh.indices]) > 0).all()


@pytest.mark.parametrize("mesh", [primitives.cube(2.0), primitives.uv_sphere(1.5, 24, 12)],
                         ids=lambda m: m.name)
def test_normals_outward_from_centre(mesh):
    assert (np.sum(mesh.normals * mesh.positions, axis=1) > 0).all()


def test_torus_normals_outward_from_tube():
    m = primitives.torus(1.0, 0.3, 24, 12)
    d = m.positions * [1.0, 0.0, 1.0]
    centre = d / np.linalg.norm(d, axis=1, keepdims=True) * 1.0
    off = m.positions - centre
    assert np.allclose(m.normals, off / 0.3, atol=1e-5)


@pytest.mark.parametrize("mesh", all_primitives(), ids=lambda m: m.name)
def test_tangents_unit_perpendicular_handedness(mesh):
    t, w = mesh.tangents[:, :3], mesh.tangents[:, 3]
    assert np.isfinite(mesh.tangents).all()
    assert np.allclose(np.linalg.norm(t, axis=1), 1.0, atol=1e-5)
    assert (np.abs(np.sum(t * mesh.normals, axis=1)) < 1e-4).all()
    assert set(np.unique(w)) <= {-1.0, 1.0}
    # Every primitive is mapped upright and unmirrored from outside.
    assert (w == 1.0).all()


def check_frames_follow_uvs(mesh, tangents):
    """For every corner: t along dP/du, and w * cross(n, t) along dP/dv."""
    dpdu, dpdv = uv_derivatives(mesh)
    t = tangents[mesh.indices][..., :3].astype(np.float64)
    w = tangents[mesh.indices][..., 3:].astype(np.float64)
    n = mesh.normals[mesh.indices].astype(np.float64)
    b = w * np.cross(n, t)
    assert (np.einsum("mkj,mj->mk", t, dpdu) > 0).all()
    assert (np.einsum("mkj,mj->mk", b, dpdv) > 0).all()


@pytest.mark.parametrize("mesh", all_primitives(), ids=lambda m: m.name)
def test_primitive_frames_follow_uvs(mesh):
    check_frames_follow_uvs(mesh, mesh.tangents)


@pytest.mark.parametrize("mesh", all_primitives(), ids=lambda m: m.name)
def test_generated_frames_follow_uvs(mesh):
    check_frames_follow_uvs(mesh, generate_tangents(mesh.positions, mesh.normals, mesh.uvs,
                                                    mesh.indices))


def test_cube_faces_upright_from_outside():
    size = 2.0
    m = primitives.cube(size)
    dpdu, dpdv = uv_derivatives(m)
    n = m.normals[m.indices[:, 0]].astype(np.float64)
    for axis, sign in [(a, s) for a in range(3) for s in (1.0, -1.0)]:
        normal = np.zeros(3)
        normal[axis] = sign
        faces = np.flatnonzero(np.all(np.isclose(n, normal), axis=1))
        assert len(faces) == 2
        verts = np.unique(m.indices[faces])
        assert len(verts) == 4
        assert np.allclose(m.uvs[verts].min(axis=0), 0) and np.allclose(m.uvs[verts].max(axis=0), 1)
        if axis == 1:
            # Top: u along +X, v along -Z. Bottom: u along +X, v along +Z.
            right, up = np.array([1.0, 0, 0]), np.array([0, 0, -sign])
        else:
            # Viewed from outside (looking along -normal, +Y up), u runs to the viewer's right.
            right, up = np.cross(-normal, Y), Y
        assert np.allclose(dpdu[faces], size * right, atol=1e-6)
        assert np.allclose(dpdv[faces], size * up, atol=1e-6)
        assert np.allclose(m.tangents[verts, :3], right, atol=1e-6)


def test_plane_uv_derivatives():
    m = primitives.plane((3.0, 2.0), (4, 3), (2.0, 1.5))
    dpdu, dpdv = uv_derivatives(m)
    assert np.allclose(dpdu, [3.0 / 2.0, 0, 0], atol=1e-5)
    assert np.allclose(dpdv, [0, 0, -2.0 / 1.5], atol=1e-5)
    assert np.allclose(m.tangents, [1, 0, 0, 1])


def test_sphere_tangents_analytic():
    m = primitives.uv_sphere(1.5, 48, 24)
    p = m.positions.astype(np.float64)
    phi = 2 * np.pi * m.uvs[:, 0].astype(np.float64)
    by_u = np.stack([-np.cos(phi), np.zeros_like(phi), np.sin(phi)], axis=1)
    assert np.allclose(m.tangents[:, :3], by_u, atol=1e-3)
    # Away from the poles, the longitude direction is also cross(+Y, P), independent of u.
    off_axis = np.hypot(p[:, 0], p[:, 2]) > 1e-6
    assert np.allclose(m.tangents[off_axis, :3], unit(np.cross(Y, p[off_axis])), atol=1e-3)
    # The poles' tangents are finite and horizontal.
    poles = ~off_axis
    assert poles.sum() == 2 * 48
    assert np.allclose(m.tangents[poles, 1], 0.0)


def test_torus_tangents_analytic():
    m = primitives.torus(1.0, 0.3, 32, 16)
    p = m.positions.astype(np.float64)
    assert np.allclose(m.tangents[:, :3], unit(np.cross(Y, p)), atol=1e-3)
    phi = 2 * np.pi * m.uvs[:, 0].astype(np.float64)
    assert np.allclose(m.tangents[:, :3], np.stack([-np.cos(phi), 0 * phi, np.sin(phi)], 1),
                       atol=1e-3)


# ---- generate_tangents ------------------------------------------------------------------------


@pytest.mark.parametrize("mesh", [primitives.cube(1.0), primitives.plane((2.0, 1.0), (3, 2))],
                         ids=lambda m: m.name)
def test_generate_matches_flat_primitives(mesh):
    t = generate_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.indices)
    assert t.dtype == np.float32 and t.shape == (len(mesh.positions), 4)
    assert np.allclose(t, mesh.tangents, atol=1e-6)


@pytest.mark.parametrize("mesh", [primitives.uv_sphere(1.0, 64, 32),
                                  primitives.torus(1.0, 0.25, 64, 32)], ids=lambda m: m.name)
def test_generate_matches_curved_primitives(mesh):
    t = generate_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.indices)
    err = np.linalg.norm(t[:, :3] - mesh.tangents[:, :3], axis=1)
    seam = (mesh.uvs[:, 0] == 0) | (mesh.uvs[:, 0] == 1)
    # Inside, neighbouring chords are symmetric about the vertex: the average is exact.
    assert err[~seam].max() < 1e-4
    # On the seam only one side's chords are seen: off by half a cell of longitude, pi / 64.
    assert err[seam].max() < 2 * math.sin(math.pi / 64 / 2) + 1e-4
    assert (t[:, 3] == 1).all()


def test_mirrored_plane_gives_negative_w_and_minus_x():
    m = primitives.plane((2.0, 2.0), (3, 3))
    uv = m.uvs.copy()
    uv[:, 0] = 1.0 - uv[:, 0]
    t = generate_tangents(m.positions, m.normals, uv, m.indices)
    assert np.allclose(t[:, :3], [-1, 0, 0], atol=1e-6)
    assert (t[:, 3] == -1).all()
    # Mesh generates the same when given no tangents.
    mesh = Mesh(m.positions, m.normals, uv, m.indices)
    assert np.array_equal(mesh.tangents, t)
    check_frames_follow_uvs(mesh, t)


def test_v_flipped_plane_gives_negative_w_and_plus_x():
    m = primitives.plane()
    uv = m.uvs.copy()
    uv[:, 1] = 1.0 - uv[:, 1]
    t = generate_tangents(m.positions, m.normals, uv, m.indices)
    assert np.allclose(t, [1, 0, 0, -1], atol=1e-6)


def test_normals_are_not_required_to_be_unit():
    m = primitives.plane()
    t = generate_tangents(m.positions, m.normals * 3.0, m.uvs, m.indices)
    assert np.allclose(t, [1, 0, 0, 1], atol=1e-6)


def test_tangent_projected_onto_vertex_normal_plane():
    # A flat triangle with tilted vertex normals: each tangent is dP/du projected onto the plane
    # of that vertex's normal (not the face's), then normalised.
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 0, -1]], np.float64)
    uv = np.array([[0, 0], [1, 0], [0, 1]], np.float64)
    n = unit(np.array([[0.5, 1, 0], [0, 1, 0.3], [-0.2, 1, -0.4]]))
    t = generate_tangents(p, n, uv, np.array([[0, 1, 2]], np.uint32))
    x = np.array([1.0, 0, 0])
    expected = unit(x - (n @ x)[:, None] * n)
    assert np.allclose(t[:, :3], expected, atol=1e-6)
    assert (t[:, 3] == 1).all()


# MikkTSpace reference: a bumpy 3x3 grid with skewed uvs and tilted normals; the tangents below
# are mikktspace.c's genTangSpaceDefault output (float32), identical at every corner of a vertex.
MIKK_P = np.array([[0, 0, 0], [1, 0.1, 0], [2, -0.05, 0], [0, 0.2, -1], [1, 0.3, -1],
                   [2, 0.1, -1], [0, -0.1, -2], [1, 0.05, -2], [2, 0.15, -2]])
MIKK_N = np.array([[0.1, 1, 0], [0, 1, 0.2], [-0.1, 1, 0.1], [0.2, 1, -0.1], [0, 1, 0],
                   [-0.2, 1, 0.1], [0.1, 1, 0.2], [0, 1, -0.2], [-0.1, 1, -0.1]])
MIKK_UV = np.array([[0, 0], [0.5, 0.05], [1, 0.2], [0.1, 0.4], [0.6, 0.45], [1.1, 0.6],
                    [0.2, 0.8], [0.7, 0.85], [1.2, 1]])
MIKK_IDX = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 4], [2, 5, 4], [3, 4, 6], [4, 7, 6],
                     [4, 5, 8], [4, 8, 7]], np.uint32)
MIKK_T = np.array([
    [0.987161, -0.098716, 0.125571, 1], [0.969036, -0.048425, 0.242124, 1],
    [0.921615, 0.053725, 0.384368, 1], [0.971257, -0.178505, 0.157465, 1],
    [0.970965, 0.0, 0.23922, 1], [0.903832, 0.140345, 0.404216, 1],
    [0.9909, -0.113546, 0.072282, 1], [0.963948, 0.052185, 0.260924, 1],
    [0.931532, 0.127221, 0.34068, 1],
])


def test_matches_mikktspace_reference():
    t = generate_tangents(MIKK_P, MIKK_N, MIKK_UV, MIKK_IDX)
    # Equal weights instead of corner angles would be off by ~2e-3 here.
    assert np.allclose(t, MIKK_T, atol=5e-6)


# ---- mirror seams -----------------------------------------------------------------------------

# Two CCW triangles in the XY plane facing +Z, sharing the edge v1-v2. Triangle A (0, 1, 2) has
# u = 1 + x, v = y: dP/du = +X, w = +1. Triangle B (1, 3, 2) is mirrored: dP/du = -(2, 0.8, 0),
# dP/dv = +Y, w = -1. At v1 A's corner angle (116.6 deg) beats B's (68.2); at v2 B's (84.3 deg)
# beats A's (33.7). B's tangent is not along -X, so summing the losing side's corners too would
# tilt the winner's tangent.
SEAM_P = np.array([[-1, -0.5, 0], [0, 0, 0], [0, 1, 0], [2, 0.8, 0]], np.float64)
SEAM_N = np.tile([0.0, 0, 1], (4, 1))
SEAM_UV = np.array([[0, -0.5], [1, 0], [1, 1], [0, 0]], np.float64)
SEAM_IDX = np.array([[0, 1, 2], [1, 3, 2]], np.uint32)
PLUS = [1, 0, 0, 1]
MINUS = [*unit([-2.0, -0.8, 0.0]), -1]


def test_seam_triangles_have_expected_uv_derivatives():
    dpdu, dpdv = uv_derivatives((SEAM_P, SEAM_UV, SEAM_IDX))
    assert np.allclose(dpdu, [[1, 0, 0], [-2, -0.8, 0]]) and np.allclose(dpdv, [[0, 1, 0]] * 2)


def test_mirror_tie_goes_to_plus_one():
    # Mirror-symmetric about x = 0 (u = 1 - |x|): equal corner angles on both sides.
    p = np.array([[-1, 0, 0], [0, 0, 0], [0, 1, 0], [1, 0, 0]], np.float64)
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 0]], np.float64)
    t = generate_tangents(p, SEAM_N, uv, SEAM_IDX)
    assert np.allclose(t, [PLUS, PLUS, PLUS, [-1, 0, 0, -1]], atol=1e-6)


def test_shared_mirror_vertex_majority_by_angle_wins():
    t = generate_tangents(SEAM_P, SEAM_N, SEAM_UV, SEAM_IDX)
    assert np.allclose(t, [PLUS, PLUS, MINUS, MINUS], atol=1e-6)


def test_split_mirrored_vertices():
    p, n, uv, idx, src = split_mirrored_vertices(SEAM_P, SEAM_N, SEAM_UV, SEAM_IDX,
                                                 return_source=True)
    assert len(p) == 6 and idx.dtype == np.uint32 and p.dtype == np.float32
    assert np.array_equal(src, [0, 1, 2, 3, 1, 2])
    # Copies are exact: float32, like Mesh stores them.
    assert np.array_equal(p, SEAM_P[src].astype(np.float32))
    assert np.array_equal(uv, SEAM_UV[src].astype(np.float32))
    assert np.array_equal(n, SEAM_N[src].astype(np.float32))
    # The w = +1 triangle keeps its vertices; the mirrored one moves to the copies.
    assert np.array_equal(idx, [[0, 1, 2], [4, 3, 5]])
    t = generate_tangents(p, n, uv, idx)
    assert np.allclose(t, [PLUS, PLUS, PLUS, MINUS, MINUS, MINUS], atol=1e-6)
    check_frames_follow_uvs(Mesh(p, n, uv, idx), t)
    # Four-tuple by default.
    assert len(split_mirrored_vertices(SEAM_P, SEAM_N, SEAM_UV, SEAM_IDX)) == 4


def test_split_mirrored_seam_through_plane():
    # u = 2|x| mirrors the texture about x = 0, through a column of shared vertices.
    m = primitives.plane((2.0, 1.0), (4, 2))
    uv = m.uvs.copy()
    uv[:, 0] = 2.0 * np.abs(m.positions[:, 0])
    p, n, uv2, idx = split_mirrored_vertices(m.positions, m.normals, uv, m.indices)
    on_seam = np.isclose(m.positions[:, 0], 0.0)
    assert len(p) == len(m.positions) + on_seam.sum()
    mesh = Mesh(p, n, uv2, idx)
    check_frames_follow_uvs(mesh, mesh.tangents)
    assert np.allclose(mesh.tangents[:, 0], np.where(mesh.tangents[:, 3] > 0, 1.0, -1.0))


def test_split_leaves_unmirrored_mesh_alone():
    m = primitives.uv_sphere(1.0, 12, 6)
    p, n, uv, idx = split_mirrored_vertices(m.positions, m.normals, m.uvs, m.indices)
    assert np.array_equal(p, m.positions) and np.array_equal(idx, m.indices)
    assert np.array_equal(n, m.normals) and np.array_equal(uv, m.uvs)


# ---- degenerate input -------------------------------------------------------------------------


def check_fallback(t, n):
    assert np.isfinite(t).all()
    assert np.allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-6)
    assert (np.abs(np.sum(t[:, :3] * unit(n), axis=1)) < 1e-6).all()


def test_degenerate_uv_triangle_contributes_nothing():
    # Triangle 0 (u = x, v = y) is fine; triangle 1 shares its edge v1-v2.
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], np.float64)
    n = np.tile([0.0, 0, 1], (4, 1))
    idx = np.array([[0, 1, 2], [1, 3, 2]], np.uint32)
    # Triangle 1's uvs on a line (v3 on the segment from v1's (1, 0) to v2's (0, 1)): zero area.
    uv_line = np.array([[0, 0], [1, 0], [0, 1], [0.5, 0.5]], np.float64)
    t = generate_tangents(p, n, uv_line, idx)
    check_fallback(t, n)
    assert np.allclose(t[:3], [PLUS] * 3, atol=1e-6)  # only triangle 0 counts
    assert t[3, 3] == 1.0  # no valid contribution: any perpendicular, w = +1
    # A triangle whose three uvs are equal, sharing only v1 with triangle 0.
    p2 = np.vstack([p, [[2, 1, 0]]])
    n2 = np.tile([0.0, 0, 1], (5, 1))
    uv_point = np.array([[0, 0], [1, 0], [0, 1], [1, 0], [1, 0]], np.float64)
    t = generate_tangents(p2, n2, uv_point, np.array([[0, 1, 2], [1, 4, 3]], np.uint32))
    check_fallback(t, n2)
    assert np.allclose(t[:3], [PLUS] * 3, atol=1e-6)
    assert (t[:, 3] == 1).all()


def test_all_degenerate_and_collapsed_triangles_are_finite():
    m = primitives.uv_sphere(1.0, 8, 4)
    t = generate_tangents(m.positions, m.normals, np.zeros_like(m.uvs), m.indices)
    check_fallback(t, m.normals)
    assert (t[:, 3] == 1).all()
    # Zero-area triangles (repeated vertex) and unused vertices.
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 0, 0], [5, 5, 5]], np.float64)
    n = unit(np.array([[0, 1, 0], [0, 1, 0], [1, 1, 0], [1, 2, 3]], np.float64))
    uv = np.array([[0, 0], [1, 0], [0, 1], [0, 0]], np.float64)
    t = generate_tangents(p, n, uv, np.array([[0, 1, 2], [0, 1, 1]], np.uint32))
    check_fallback(t, n)
    t = generate_tangents(p, n, uv, np.zeros((0, 3), np.uint32))
    check_fallback(t, n)
    assert generate_tangents(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2)),
                             np.zeros((0, 3), np.uint32)).shape == (0, 4)


# ---- bad input --------------------------------------------------------------------------------

GOOD = (SEAM_P, SEAM_N, SEAM_UV, SEAM_IDX)


def with_arg(i, value):
    args = list(GOOD)
    args[i] = value
    return args


def nan_at(a, row):
    a = np.array(a, np.float64)
    a[row, 0] = np.nan
    return a


@pytest.mark.parametrize("args, match", [
    (with_arg(0, SEAM_P[:, :2]), "positions"),
    (with_arg(0, SEAM_P.reshape(-1)), "positions"),
    (with_arg(1, SEAM_N[:3]), "normals"),
    (with_arg(2, SEAM_UV[:, :1]), "uvs"),
    (with_arg(2, SEAM_UV[:3]), "uvs"),
    (with_arg(0, nan_at(SEAM_P, 1)), "positions.*NaN"),
    (with_arg(1, nan_at(SEAM_N, 2)), "normals.*NaN"),
    (with_arg(2, np.where(SEAM_UV == 1, np.inf, SEAM_UV)), "uvs.*infinity"),
    (with_arg(1, np.zeros((4, 3))), "normals.*zero"),
    (with_arg(3, SEAM_IDX.astype(np.float32)), "indices.*integers"),
    (with_arg(3, SEAM_IDX.reshape(-1)), r"indices.*\(M, 3\)"),
    (with_arg(3, np.array([[0, 1, 4]])), "indices.*range|indices.*lie"),
    (with_arg(3, np.array([[0, -1, 2]])), "indices"),
    (with_arg(0, "abc"), "positions"),
])
@pytest.mark.parametrize("fn", [generate_tangents, split_mirrored_vertices])
def test_bad_input_raises(fn, args, match):
    with pytest.raises(InputError, match=match):
        fn(*args)


@pytest.mark.parametrize("call, match", [
    (lambda: primitives.cube(0.0), "size"),
    (lambda: primitives.cube(float("nan")), "size"),
    (lambda: primitives.cube("big"), "size"),
    (lambda: primitives.plane((1.0, -1.0)), "size"),
    (lambda: primitives.plane(subdivisions=(0, 1)), "subdivisions"),
    (lambda: primitives.plane(subdivisions=(1.5, 1)), "subdivisions"),
    (lambda: primitives.plane(uv_repeat=(1.0, 0.0)), "uv_repeat"),
    (lambda: primitives.plane(size=(1.0, 2.0, 3.0)), "size"),
    (lambda: primitives.uv_sphere(segments=2), "segments"),
    (lambda: primitives.uv_sphere(rings=1), "rings"),
    (lambda: primitives.uv_sphere(radius=-1.0), "radius"),
    (lambda: primitives.torus(1.0, 1.0), "minor_radius"),
    (lambda: primitives.torus(sides=2), "sides"),
    (lambda: primitives.torus(major_radius=float("inf")), "major_radius"),
])
def test_primitive_bad_arguments(call, match):
    with pytest.raises(InputError, match=match):
        call()


def test_primitive_names():
    assert primitives.cube(name="box").name == "box"
    assert [m.name for m in all_primitives()] == ["cube", "plane", "sphere", "torus"]
