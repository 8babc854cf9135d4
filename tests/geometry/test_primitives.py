"""Tests for sjena.geometry.primitives: counts and layout, normals and winding, and the
analytic tangent frames each primitive ships with.

Expected values are computed independently of the code under test: analytic surface frames and
uv derivatives solved per triangle (frames.uv_derivatives).
"""

from __future__ import annotations

import numpy as np
import pytest

from sjena.geometry import primitives

from .frames import Y, all_primitives, check_frames_follow_uvs, unit, uv_derivatives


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


@pytest.mark.parametrize("mesh", all_primitives(), ids=lambda m: m.name)
def test_primitive_frames_follow_uvs(mesh):
    check_frames_follow_uvs(mesh, mesh.tangents)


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


def test_primitive_names():
    assert primitives.cube(name="box").name == "box"
    assert [m.name for m in all_primitives()] == ["cube", "plane", "sphere", "torus"]
