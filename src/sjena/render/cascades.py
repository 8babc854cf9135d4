"""Cascaded shadow maps for directional lights.

The camera's view range is split by the practical split scheme (Zhang et al., "Parallel-split
shadow maps for large-scale virtual environments", 2006): ``d_i = lambda * n (f/n)^(i/N) +
(1 - lambda) * (n + (f - n) i/N)``. Each slice gets an orthographic shadow view around the slice's
bounding sphere, whose radius depends only on the camera's fov, aspect and the split distances —
not on where it looks — and whose centre is snapped to whole texels of the light's view. So the
shadow map's content does not change when the camera turns, nor when it moves by less than a
texel: no crawling edges (Valient, "Stable rendering of cascaded shadow maps", ShaderX6 2008).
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


def slice_sphere(a: float, b: float, tan_x: float, tan_y: float) -> tuple[float, float]:
    """Smallest sphere centred on the view axis holding the frustum slice between depths a < b:
    returns (centre depth, radius)."""
    k2 = tan_x * tan_x + tan_y * tan_y  # squared half-diagonal per unit depth
    # Centre z equidistant from the near and far rectangles' corners, clamped into the slice.
    z = 0.5 * (a + b) * (1.0 + k2)
    z = min(max(z, a), b)
    r = math.sqrt(max((z - a) ** 2 + a * a * k2, (b - z) ** 2 + b * b * k2))
    return z, r


def cascade_views(light, camera, aspect: float, tiles: list) -> list[ShadowView]:
    """One orthographic view per cascade, its depth range just the slice's bounding sphere.
    Casters between the light and that range are not lost: the depth pass runs with depth
    clamping, so they are flattened onto the near plane ("pancaking") and still occlude. A
    tight range keeps depth precision, and EVSM's exponential warp, where the receivers are."""
    from ..scene import transforms as tf

    cs = light.cascades
    far = camera.far if cs.max_distance_m is None else min(cs.max_distance_m, camera.far)
    splits = split_distances(camera.near, far, cs.count, cs.split_lambda)
    d = np.asarray(light.direction)
    up = (0.0, 1.0, 0.0) if abs(d[1]) < 0.99 else (1.0, 0.0, 0.0)
    light_view = tf.look_at(np.zeros(3), d, up)  # fixed orientation: stable under camera motion
    cam_view = camera.view_from_world()
    eye = np.asarray(camera.eye)
    forward = -cam_view[2, :3]
    tan_y = math.tan(math.radians(camera.fov_y_deg) / 2.0)
    tan_x = tan_y * aspect
    views = []
    for k, tile in enumerate(tiles):
        a, b = splits[k], splits[k + 1]
        z, r = slice_sphere(a, b, tan_x, tan_y)
        r = math.ceil(r * 64.0) / 64.0  # identical radius frame to frame despite rounding
        size = tile[2]
        texel = 2.0 * r / size
        centre = light_view[:3, :3] @ (eye + forward * z) + light_view[:3, 3]
        # Snapped to whole texels, depth too, so that sub-texel motion changes nothing.
        cx, cy, cz = (math.floor(c / texel) * texel for c in centre)
        near, far = -cz - r, -cz + r
        proj = ortho(cx - r, cx + r, cy - r, cy + r, near, far)
        views.append(ShadowView(light_view, proj, near, far, True, texel, tile, a, b))
    return views
