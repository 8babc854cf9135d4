"""Cascaded shadow maps for directional lights.

The camera's view range is split by the practical split scheme (Zhang et al., "Parallel-split
shadow maps for large-scale virtual environments", 2006): ``d_i = lambda * n (f/n)^(i/N) +
(1 - lambda) * (n + (f - n) i/N)``. Each slice gets an orthographic shadow view around the slice's
bounding sphere, whose radius depends only on the camera's projection, aspect and the split
distances — not on where it looks — and whose centre is snapped to whole texels of the light's
view. So the shadow map's content does not change when the camera turns, nor when it moves by
less than a texel: no crawling edges (Valient, "Stable rendering of cascaded shadow maps",
ShaderX6 2008).
"""

from __future__ import annotations

import math

import numpy as np

from ..scene.transforms import ortho
from .shadow_mapping import ShadowView


def split_distances(near: float, far: float, count: int, split_lambda: float) -> list[float]:
    """``count + 1`` view depths from ``near`` to ``far``."""
    out = []
    for i in range(count + 1):
        t = i / count
        log = near * (far / near) ** t
        uni = near + (far - near) * t
        out.append(split_lambda * log + (1.0 - split_lambda) * uni)
    out[0], out[-1] = near, far
    return out


def slice_corners(clip_from_view: np.ndarray, a: float, b: float
                  ) -> tuple[np.ndarray, np.ndarray]:
    """View-space corners, (4, 3) each, of the camera frustum's cross-sections at view depths
    ``a`` and ``b``: the NDC corners unprojected through ``inv(clip_from_view)`` onto the near
    and far planes, and interpolated along each edge (view depth is linear along it), so any
    projection serves (symmetric, off-axis from intrinsics, orthographic)."""
    inv = np.linalg.inv(clip_from_view)
    xy = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    ends = []
    for z in (-1.0, 1.0):
        h = np.column_stack([xy, np.full(4, z), np.ones(4)]) @ inv.T
        ends.append(h[:, :3] / h[:, 3:])
    near_pts, far_pts = ends
    n, f = -near_pts[0, 2], -far_pts[0, 2]
    edge = far_pts - near_pts
    return (near_pts + edge * ((a - n) / (f - n)), near_pts + edge * ((b - n) / (f - n)))


def slice_sphere(corners_a: np.ndarray, corners_b: np.ndarray) -> tuple[np.ndarray, float]:
    """Smallest sphere centred on the segment between the centres of a frustum slice's two
    cross-sections that holds all eight corners: returns (centre, radius), view space.

    On a symmetric frustum the segment is the view axis (the centre equidistant from the near
    and far rectangles' corners, clamped into the slice). Along the segment ``S(t)`` each
    corner's squared distance is a quadratic in t with the same leading coefficient, so the
    largest of them is least at an endpoint, at one quadratic's vertex or where two of them
    cross (a linear equation): every such t is tried, exactly.
    """
    pts = np.vstack([corners_a, corners_b])
    c0 = corners_a.mean(axis=0)
    d = corners_b.mean(axis=0) - c0
    q = c0 - pts  # |S(t) - p|^2 = L t^2 + B t + C, S(t) = c0 + t d
    lead = float(d @ d)
    lin = 2.0 * (q @ d)
    const = np.einsum("ij,ij->i", q, q)
    ts = [0.0, 1.0]
    if lead > 0:
        ts += list(-lin / (2.0 * lead))
    i, j = np.triu_indices(len(pts), 1)
    dl = lin[j] - lin[i]
    ok = np.abs(dl) > 1e-300
    ts += list((const[i] - const[j])[ok] / dl[ok])
    t = np.clip(np.array(ts), 0.0, 1.0)
    worst = (lead * t[:, None] ** 2 + lin[None] * t[:, None] + const[None]).max(axis=1)
    k = int(np.argmin(worst))
    return c0 + t[k] * d, math.sqrt(max(float(worst[k]), 0.0))


def cascade_views(light, camera, aspect: float, tiles: list) -> list[ShadowView]:
    """One orthographic view per cascade, its depth range just the slice's bounding sphere.
    Casters between the light and that range are not lost: the depth pass runs with depth
    clamping, so they are flattened onto the near plane ("pancaking") and still occlude. A
    tight range keeps depth precision, and EVSM's exponential warp, where the receivers are.

    The slices are the camera's own frustum's (:func:`slice_corners`), so off-axis and
    orthographic cameras get cascades that cover what they see."""
    from ..scene import transforms as tf

    cs = light.cascades
    far = camera.far if cs.max_distance_m is None else min(cs.max_distance_m, camera.far)
    splits = split_distances(camera.near, far, cs.count, cs.split_lambda)
    d = np.asarray(light.direction)
    up = (0.0, 1.0, 0.0) if abs(d[1]) < 0.99 else (1.0, 0.0, 0.0)
    light_view = tf.look_at(np.zeros(3), d, up)  # fixed orientation: stable under camera motion
    # View space to the light's: the slice spheres are found in view space, where they do
    # not depend on where the camera looks.
    light_from_view = light_view @ np.linalg.inv(camera.view_from_world())
    clip_from_view = camera.clip_from_view(aspect)
    views = []
    for k, tile in enumerate(tiles):
        a, b = splits[k], splits[k + 1]
        centre_vs, r = slice_sphere(*slice_corners(clip_from_view, a, b))
        r = math.ceil(r * 64.0) / 64.0  # identical radius frame to frame despite rounding
        size = tile[2]
        texel = 2.0 * r / size
        centre = light_from_view[:3, :3] @ centre_vs + light_from_view[:3, 3]
        # Snapped to whole texels, depth too, so that sub-texel motion changes nothing.
        cx, cy, cz = (math.floor(c / texel) * texel for c in centre)
        near, far = -cz - r, -cz + r
        proj = ortho(cx - r, cx + r, cy - r, cy + r, near, far)
        views.append(ShadowView(light_view, proj, near, far, True, texel, tile, a, b))
    return views
