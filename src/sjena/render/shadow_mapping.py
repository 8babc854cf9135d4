"""Shadow mapping (Williams 1978, "Casting curved shadows on curved surfaces").

Pass 1 renders scene depth from each shadow-casting light into a depth texture; pass 2 projects
every shaded point into the light's clip space and compares its depth with the stored one through a
hardware comparison sampler (``sampler2DShadow``). Filters are named GLSL functions in
``shaders/shadow_mapping/filters.glsl`` sharing one compare helper; the one used is chosen by the
``SHADOW_FILTER`` define generated from :class:`ShadowFilter`.

Bias, three parts (see docs/shadow_mapping.md):

* slope-scaled, applied in the depth pass by ``glPolygonOffset(slope_scale, constant_units)``;
* constant, in metres along the light ray, converted per fragment to window depth;
* normal offset: the receiver's position moved along its geometric normal by a number of shadow
  texels (the texel's world footprint at the receiver's distance), scaled by ``sin`` of the angle
  between normal and light, which removes acne at grazing angles without peter-panning
  (Holbert, "Normal offset shadows", GDC 2011).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: Shadow maps are square; sizes must lie in this range and be a power of two or a multiple of 64.
MIN_SHADOW_MAP_SIZE = 16


class ShadowFilter(enum.IntEnum):
    """Which GLSL filter function ``shadow_filter()`` resolves to. Values become ``#define``s."""

    HARD = 0  #: one nearest-texel comparison, the seed's shadow test
    PCF = 1  #: percentage-closer filtering: (2r+1)^2 bilinear hardware comparisons

    @classmethod
    def parse(cls, value: str | ShadowFilter) -> ShadowFilter:
        if isinstance(value, ShadowFilter):
            return value
        try:
            return cls[str(value).upper()]
        except KeyError:
            names = "|".join(m.name.lower() for m in cls)
            raise InputError(f"unknown shadow filter {value!r}: expected one of {names}") from None


@dataclass(frozen=True)
class ShadowSettings:
    """Per-light shadow-map settings.

    Attributes:
        map_size: side of the square depth texture in texels, 16 .. the GPU's max texture size.
            Default 2048.
        filter: which filter function resolves visibility. Default PCF.
        pcf_radius: PCF kernel radius in texels (kernel of (2r+1)^2 bilinear taps), 0 .. 8.
            Default 1.
        constant_bias_m: depth bias in metres along the light ray, >= 0. Default 0.002.
        slope_scale: ``glPolygonOffset`` factor applied while rendering the depth map (in units of
            the depth slope of the caster's polygon), >= 0. Default 1.5.
        offset_units: ``glPolygonOffset`` units (in the depth buffer's smallest resolvable
            step), >= 0. Default 1.
        normal_offset_texels: receiver displacement along its normal, in shadow-map texels at the
            receiver's distance, >= 0. Default 1.0.
        near_m: smallest near plane the light frustum is fitted with, metres, > 0. Default 0.05.
    """

    map_size: int = 2048
    filter: ShadowFilter = ShadowFilter.PCF
    pcf_radius: int = 1
    constant_bias_m: float = 0.002
    slope_scale: float = 1.5
    offset_units: float = 1.0
    normal_offset_texels: float = 1.0
    near_m: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "filter", ShadowFilter.parse(self.filter))
        if not isinstance(self.map_size, (int, np.integer)) or isinstance(self.map_size, bool):
            raise InputError(f"shadow map_size: expected an integer, got {self.map_size!r}")
        if self.map_size < MIN_SHADOW_MAP_SIZE:
            raise InputError(
                f"shadow map_size: expected at least {MIN_SHADOW_MAP_SIZE}, got {self.map_size}"
            )
        if not isinstance(self.pcf_radius, (int, np.integer)) or not 0 <= self.pcf_radius <= 8:
            raise InputError(
                f"shadow pcf_radius: expected an integer in 0..8, got {self.pcf_radius!r}")
        for name in ("constant_bias_m", "slope_scale", "offset_units", "normal_offset_texels"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise InputError(f"shadow {name}: expected a finite number >= 0, got {v!r}")
        if not (isinstance(self.near_m, (int, float)) and math.isfinite(self.near_m)
                and self.near_m > 0):
            raise InputError(f"shadow near_m: expected a number > 0, got {self.near_m!r}")


@dataclass(frozen=True)
class LightShadowFrame:
    """One light's shadow projection for a frame, fitted to the scene's bounds."""

    view_from_world: np.ndarray
    clip_from_view: np.ndarray
    near: float
    far: float
    fov_y_deg: float
    tile: tuple[int, int, int]  # x, y, size in atlas texels

    @property
    def clip_from_world(self) -> np.ndarray:
        return self.clip_from_view @ self.view_from_world

    @property
    def texel_per_metre(self) -> float:
        """World size of one texel per metre of distance from the light (m / m)."""
        return 2.0 * math.tan(math.radians(self.fov_y_deg) / 2.0) / self.tile[2]


def fit_spot_frustum(light, scene_lo: np.ndarray, scene_hi: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, float, float, float]:
    """Spot light projection covering its cone, with near/far fitted to the scene's bounds.

    A tight depth range spends the depth buffer's precision where the casters are. Returns
    (view_from_world, clip_from_view, near, far, fov_y_deg).
    """
    from ..scene import transforms as tf

    view = light.view_from_world()
    corners = np.array([[x, y, z] for x in (scene_lo[0], scene_hi[0])
                        for y in (scene_lo[1], scene_hi[1]) for z in (scene_lo[2], scene_hi[2])])
    depth = -(corners @ view[:3, :3].T + view[:3, 3])[:, 2]
    far = float(depth.max()) * 1.001 + 1e-3
    near = max(float(depth.min()) * 0.999, light.shadow.near_m)
    if far <= near:  # the scene lies behind the light: nothing can cast, any range will do
        far = near * 2.0
    fov = 2.0 * light.outer_cone_deg
    return view, tf.perspective(fov, 1.0, near, far), near, far, fov


def pack_atlas(sizes: list[int], max_size: int) -> tuple[int, list[tuple[int, int, int]]]:
    """Place square tiles in one square atlas (shelf packing, largest first, sizes rounded to
    whole texels). Returns (atlas side, [(x, y, size)] in the input order)."""
    if not sizes:
        return MIN_SHADOW_MAP_SIZE, []
    order = sorted(range(len(sizes)), key=lambda i: -sizes[i])
    side = max(sizes)
    while True:
        placed: dict[int, tuple[int, int, int]] = {}
        x = y = shelf = 0
        ok = True
        for i in order:
            s = sizes[i]
            if x + s > side:
                x, y, shelf = 0, y + shelf, 0
            if y + s > side:
                ok = False
                break
            placed[i] = (x, y, s)
            x += s
            shelf = max(shelf, s)
        if ok:
            return side, [placed[i] for i in range(len(sizes))]
        if side * 2 > max_size:
            from ..errors import GPUError

            raise GPUError(f"shadow maps of sizes {sizes} do not fit one {max_size}x{max_size} "
                           "atlas (the GPU's limit): use smaller map_size values")
        side *= 2
