"""The procedural NormalTangentTest plane (after Khronos' NormalTangentTest and
NormalTangentMirrorTest sample models) that the glTF, OBJ and scene-file tests import: its
geometry, its 3 x 3-region normal map and the world normals a top-down view of it must show,
worked out from the regions' tilts and the plane's analytic tangent frame."""

import numpy as np

from sjena.scene.model import Camera, Scene
from sjena.textures.procedural import encode_normals

from ..render.small_scenes import pixel_points_on_ground
from .gltf_files import png_bytes

# 3 x 3 regions of TILE texels; region (row r from the top, column c) tilts the normal by
# x = TILTS[c] along +u and y = TILTS[2 - r] along +v (up the image), as Khronos' test's bumps.
TILTS = (-0.5, 0.0, 0.5)
TILE = 16
SIZE = 96


def region_normals_ts():
    n = np.zeros((3, 3, 3))
    for r in range(3):
        for c in range(3):
            x, y = TILTS[c], TILTS[2 - r]
            n[r, c] = (x, y, np.sqrt(1 - x * x - y * y))
    return n


def normal_map_png():
    n = np.repeat(np.repeat(region_normals_ts(), TILE, axis=0), TILE, axis=1)
    return png_bytes(encode_normals(n))


def plane_arrays(mirrored):
    """A 2 x 2 m plane at y = 0 facing +Y; glTF uvs (v down: v = 0 at z = -1, the image top
    seen from above with -Z up); mirrored: u runs along -X. Tangents: T = dP/du, w chosen so
    that w * cross(N, T) points up the image (-Z), as glTF defines the bitangent."""
    p = np.array([[-1, 0, 1], [1, 0, 1], [1, 0, -1], [-1, 0, -1]], float)
    u = (1 - p[:, 0]) / 2 if mirrored else (p[:, 0] + 1) / 2
    uv = np.stack([u, (p[:, 2] + 1) / 2], axis=1)
    n = np.tile([0.0, 1.0, 0.0], (4, 1))
    t = np.tile([-1.0 if mirrored else 1.0, 0.0, 0.0, -1.0 if mirrored else 1.0], (4, 1))
    return p, n, uv, np.array([[0, 1, 2], [0, 2, 3]]), t


def analytic_normals(mirrored):
    """World normal per pixel of the top-down view, and a mask of pixels inside a region's
    interior (3 texels from its borders: bilinear filtering blends across them)."""
    cam = Camera(eye=(0.0, 4.0, 0.0001), target=(0, 0, 0), up=(0, 0, -1), fov_y_deg=30.0)
    p = pixel_points_on_ground(Scene(camera=cam), SIZE, SIZE)
    x, z = p[..., 0], p[..., 2]
    u = (1 - x) / 2 if mirrored else (x + 1) / 2
    v = (1 - z) / 2  # sjena's v up
    col = np.clip(np.floor(u * 3), 0, 2).astype(int)
    row = np.clip(np.floor((1 - v) * 3), 0, 2).astype(int)
    t = np.stack([u * 3 - col, (1 - v) * 3 - row], axis=-1)
    margin = 3 / TILE
    inside = (np.abs(x) < 1) & (np.abs(z) < 1) & (t > margin).all(-1) & (t < 1 - margin).all(-1)
    n_ts = region_normals_ts()[row, col]
    tu = np.array([-1.0 if mirrored else 1.0, 0.0, 0.0])  # dP/du
    tv = np.array([0.0, 0.0, -1.0])  # dP/dv (v up)
    want = n_ts[..., :1] * tu + n_ts[..., 1:2] * tv + n_ts[..., 2:] * np.array([0, 1.0, 0])
    return want, inside
