"""Tests for sjena.geometry.tangents: tangent generation and mirror-seam splitting.

Expected values are computed independently of the code under test: analytic surface frames,
uv derivatives solved per triangle with numpy's linear algebra, and MikkTSpace's own output for
a small mesh (generated once with the reference mikktspace.c, genTangSpaceDefault).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sjena.geometry import primitives
from sjena.geometry.tangents import generate_tangents, split_mirrored_vertices
from sjena.scene.model import Mesh

from .frames import (
    SEAM_IDX,
    SEAM_N,
    SEAM_P,
    SEAM_UV,
    all_primitives,
    check_frames_follow_uvs,
    unit,
    uv_derivatives,
)

# ---- generate_tangents ------------------------------------------------------------------------


@pytest.mark.parametrize("mesh", all_primitives(), ids=lambda m: m.name)
def test_generated_frames_follow_uvs(mesh):
    check_frames_follow_uvs(mesh, generate_tangents(mesh.positions, mesh.normals, mesh.uvs,
                                                    mesh.indices))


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


# ---- mirror seams (the mesh: frames.SEAM_*) --------------------------------------------------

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
