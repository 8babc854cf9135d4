"""A normal-mapped two-triangle plane against the displaced high-poly mesh its map was baked
from, under the same light: the picture normal mapping is meant to fake."""

import numpy as np
import pytest

from sjena.geometry.primitives import plane
from sjena.scene.model import Camera, ColorSpace, Material, Mesh, Node, Scene, SpotLight, Texture
from sjena.textures.procedural import encode_normals

SIDE = 2.0  # metres; uv 0..1 spans the plane, u along +X, v along -Z
DEPTH = 0.04  # relief amplitude of height 1, texture widths (0.08 m)
GRID = 160  # high-poly cells per side
MAP = 512  # normal-map texels per side
SIZE = (128, 128)


def _height(u, v):
    """A smooth tileable height field and its analytic partial derivatives."""
    a = 2 * np.pi
    h = 0.5 + 0.25 * np.sin(a * 2 * u) * np.sin(a * 3 * v) + 0.2 * np.cos(a * (u + 2 * v))
    dh_du = 0.25 * a * 2 * np.cos(a * 2 * u) * np.sin(a * 3 * v) - 0.2 * a * np.sin(a * (u + 2 * v))
    dh_dv = 0.25 * a * 3 * np.sin(a * 2 * u) * np.cos(a * 3 * v) - 0.4 * a * np.sin(a * (u + 2 * v))
    return h, dh_du, dh_dv


def _tangent_normals(u, v):
    # z = DEPTH * h in texture widths over the unit uv square: n_ts ~ (-DEPTH dh/du,
    # -DEPTH dh/dv, 1) with x along +u, y along +v.
    _, du, dv = _height(u, v)
    n = np.stack([-DEPTH * du, -DEPTH * dv, np.ones_like(du)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def _high_poly() -> Mesh:
    t = np.linspace(0.0, 1.0, GRID + 1)
    u, v = np.meshgrid(t, t)
    u, v = u.reshape(-1), v.reshape(-1)
    h, _, _ = _height(u, v)
    metres = SIDE  # per uv unit
    pos = np.stack([(u - 0.5) * metres, DEPTH * metres * h, (0.5 - v) * metres], axis=1)
    n_ts = _tangent_normals(u, v)  # T = +X, B = -Z, N = +Y
    normals = np.stack([n_ts[:, 0], n_ts[:, 2], -n_ts[:, 1]], axis=1)
    ref = plane((SIDE, SIDE), subdivisions=(GRID, GRID))
    return Mesh(pos, normals, np.stack([u, v], 1), ref.indices, name="displaced")


def _normal_map() -> Texture:
    c = (np.arange(MAP) + 0.5) / MAP
    u, v = np.meshgrid(c, 1.0 - c)  # row 0 is the top of the image, v = 1
    return Texture(encode_normals(_tangent_normals(u, v)), color_space=ColorSpace.LINEAR)


def _scene(node: Node) -> Scene:
    light = SpotLight.aimed((-1.5, 2.2, 1.2), (0.0, 0.0, 0.0), inner_cone_deg=50.0,
                            outer_cone_deg=60.0, ambient=(0.05,) * 3, diffuse=(0.9,) * 3,
                            specular=(0.6,) * 3, casts_shadows=False)
    cam = Camera(eye=(0.4, 3.4, 1.6), target=(0.0, 0.0, 0.0), fov_y_deg=38.0)
    return Scene([node], [light], cam, background=(0, 0, 0))


def _material(**kw):
    return Material(ambient=(1, 1, 1), diffuse=(0.8, 0.8, 0.8), specular=(0.5, 0.5, 0.5),
                    shininess=24.0, **kw)


@pytest.fixture(scope="module")
def images(renderer):
    # The displaced mesh sits DEPTH * h above the plane; the flat plane is lifted to the mean
    # height (0.5) so both are, on average, at the same place.
    from sjena.scene import transforms as tf

    lift = tf.translation((0.0, DEPTH * SIDE * 0.5, 0.0))
    high = renderer.render(_scene(Node(_high_poly(), _material())), SIZE, shadows=False)
    low = renderer.render(_scene(Node(plane((SIDE, SIDE)), _material(normal_map=_normal_map()),
                                      lift)), SIZE, shadows=False)
    flat = renderer.render(_scene(Node(plane((SIDE, SIDE)), _material(), lift)), SIZE,
                           shadows=False)
    return high.astype(float), low.astype(float), flat.astype(float)


def _psnr(a, b, mask):
    mse = np.mean((a[mask] - b[mask]) ** 2)
    return 10 * np.log10(255.0 ** 2 / mse)


def test_normal_mapped_plane_matches_the_displaced_mesh(images):
    high, low, flat = images
    lit = (high.sum(-1) > 0) & (low.sum(-1) > 0)
    # the plane's interior only: at its silhouette the relief shows and the flat plane cannot
    inner = lit.copy()
    for axis in (0, 1):
        for shift in (-2, 2):
            inner &= np.roll(lit, shift, axis=axis)
    assert inner.sum() > 0.3 * inner.size
    psnr = _psnr(high, low, inner)
    assert psnr >= 30.0, psnr
    # and the map is what does it: without it the plane is far off
    assert _psnr(high, flat, inner) < psnr - 8.0
