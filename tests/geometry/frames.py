"""What the geometry tests share: the primitives they check, the uv derivatives of a mesh solved
per triangle with numpy's linear algebra (independent of the tangent code), the check that a
tangent frame follows them, and the mirror-seam mesh."""

from __future__ import annotations

import numpy as np

from sjena.geometry import primitives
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


def check_frames_follow_uvs(mesh, tangents):
    """For every corner: t along dP/du, and w * cross(n, t) along dP/dv."""
    dpdu, dpdv = uv_derivatives(mesh)
    t = tangents[mesh.indices][..., :3].astype(np.float64)
    w = tangents[mesh.indices][..., 3:].astype(np.float64)
    n = mesh.normals[mesh.indices].astype(np.float64)
    b = w * np.cross(n, t)
    assert (np.einsum("mkj,mj->mk", t, dpdu) > 0).all()
    assert (np.einsum("mkj,mj->mk", b, dpdv) > 0).all()


# Two CCW triangles in the XY plane facing +Z, sharing the edge v1-v2. Triangle A (0, 1, 2) has
# u = 1 + x, v = y: dP/du = +X, w = +1. Triangle B (1, 3, 2) is mirrored: dP/du = -(2, 0.8, 0),
# dP/dv = +Y, w = -1. At v1 A's corner angle (116.6 deg) beats B's (68.2); at v2 B's (84.3 deg)
# beats A's (33.7). B's tangent is not along -X, so summing the losing side's corners too would
# tilt the winner's tangent.
SEAM_P = np.array([[-1, -0.5, 0], [0, 0, 0], [0, 1, 0], [2, 0.8, 0]], np.float64)
SEAM_N = np.tile([0.0, 0, 1], (4, 1))
SEAM_UV = np.array([[0, -0.5], [1, 0], [1, 1], [0, 0]], np.float64)
SEAM_IDX = np.array([[0, 1, 2], [1, 3, 2]], np.uint32)
