"""Shadow mapping (Williams 1978, "Casting curved shadows on curved surfaces").

Pass 1 renders scene depth from each shadow-casting light into a depth texture; pass 2 projects
every shaded point into the light's clip space and compares its depth with the stored one through a
hardware comparison sampler (``sampler2DShadow``). Filters are named GLSL functions in
``shaders/shadow_mapping/filters.glsl`` sharing one compare helper; the one used is chosen by the
``SHADOW_FILTER`` define generated from :class:`ShadowFilter`.

Bias, four parts (see docs/shadow_mapping.md):

* slope-scaled, applied in the depth pass by ``glPolygonOffset(slope_scale, offset_units)``;
* constant, in metres along the light ray, converted per fragment to window depth;
* receiver-plane depth bias (Isidoro, "Shadow mapping: GPU-based tips and techniques", GDC 2006):
  the receiver's depth is extrapolated along its own plane to every filter tap, so wide kernels do
  not compare a surface with itself at the wrong depth;
* normal offset: the receiver's position moved along its geometric normal by a number of shadow
  texels (the texel's world footprint at the receiver's distance), scaled by ``sin`` of the angle
  between normal and light (Holbert, "Normal offset shadows", GDC 2011). Off by default: it moves
  shadow edges, and the receiver-plane bias already removes acne on flat receivers.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: Receiver-plane depth slopes are clamped to this many window-depth units per texel: beyond it
#: the receiver is nearly edge-on to the light and extrapolating its plane over a kernel would
#: push the reference depth past real occluders.
MAX_RECEIVER_SLOPE = 0.01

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
            receiver's distance, >= 0. Default 0: the receiver-plane depth bias already removes
            acne on flat receivers, and any offset moves shadow edges (measured in
            docs/shadow_mapping.md); raise it for curved receivers at grazing light.
        near_m: smallest near plane the light frustum is fitted with, metres, > 0. Default 0.05.
    """

    map_size: int = 2048
    filter: ShadowFilter = ShadowFilter.PCF
    pcf_radius: int = 1
    constant_bias_m: float = 0.002
    slope_scale: float = 1.5
    offset_units: float = 1.0
    normal_offset_texels: float = 0.0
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
class CascadeSettings:
    """Cascaded shadow maps of a directional light (Engel, "Cascaded shadow maps", ShaderX5 2006;
    Zhang et al., "Parallel-split shadow maps", 2006).

    Attributes:
        count: number of cascades, 1..4. Default 4.
        split_lambda: blend of logarithmic (1) and uniform (0) split distances, in [0, 1]
            (the practical split scheme). Default 0.8.
        blend_fraction: width of the band at a cascade's far end where it is blended into the
            next, as a fraction of the cascade's depth range, in [0, 0.5]. Default 0.1.
        max_distance_m: view distance the cascades cover, metres, > 0; None: the camera's far
            plane. Beyond it points are lit.
    """

    count: int = 4
    split_lambda: float = 0.8
    blend_fraction: float = 0.1
    max_distance_m: float | None = None

    def __post_init__(self) -> None:
        if isinstance(self.count, bool) or not isinstance(self.count, (int, np.integer)) or \
                not 1 <= self.count <= 4:
            raise InputError(f"cascades count: expected an integer in 1..4, got {self.count!r}")
        for name, hi in (("split_lambda", 1.0), ("blend_fraction", 0.5)):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or not 0 <= v <= hi:
                raise InputError(f"cascades {name}: expected a number in [0, {hi}], got {v!r}")
        m = self.max_distance_m
        if m is not None and (not isinstance(m, (int, float)) or not math.isfinite(m) or m <= 0):
            raise InputError(f"cascades max_distance_m: expected a number > 0, got {m!r}")


@dataclass(frozen=True)
class LightShadowFrame:
    """One light's shadow projection for a frame, fitted to the shadow casters."""

    view_from_world: np.ndarray
    clip_from_view: np.ndarray
    near: float
    far: float
    texel_per_metre: float  #: world size of one texel per metre of distance from the light
    tile: tuple[int, int, int]  #: x, y, size in atlas texels

    @property
    def clip_from_world(self) -> np.ndarray:
        return self.clip_from_view @ self.view_from_world


def frustum(left: float, right: float, bottom: float, top: float, near: float, far: float
            ) -> np.ndarray:
    """Off-axis perspective (``glFrustum``); the extents are slopes (tangents) of the edges."""
    m = np.zeros((4, 4))
    m[0, 0] = 2.0 / (right - left)
    m[0, 2] = (right + left) / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[1, 2] = (top + bottom) / (top - bottom)
    m[2, 2] = (far + near) / (near - far)
    m[2, 3] = 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def fit_spot_frustum(light, caster_points: np.ndarray, tile: tuple[int, int, int]
                     ) -> LightShadowFrame:
    """The spot light's projection, fitted to its casters.

    The frustum is the light's cone (a square of half-angle ``outer_cone_deg``) cut down to the
    angular bounds of ``caster_points`` (world points bounding every shadow caster, e.g. their
    box corners), with a margin of a few texels for filter kernels; its depth range spans the
    casters only. A receiver outside it is correctly lit or shadowed without a lookup: beside it
    no caster is in the way (lit), beyond its far plane every texel with a caster occludes it
    (the shader clamps the reference depth to 1). Fewer wasted texels mean sharper shadows.
    """
    view = light.view_from_world()
    cone = math.tan(math.radians(light.outer_cone_deg))
    size = tile[2]
    pts = np.asarray(caster_points, dtype=np.float64).reshape(-1, 3)
    if len(pts):
        v = pts @ view[:3, :3].T + view[:3, 3]
        depth = -v[:, 2]
        front = depth > light.shadow.near_m
    if not len(pts) or not front.any():  # nothing can cast: any valid frustum will do
        return LightShadowFrame(view, frustum(-cone, cone, -cone, cone, light.shadow.near_m,
                                              light.shadow.near_m * 2), light.shadow.near_m,
                                light.shadow.near_m * 2, 2 * cone / size, tile)
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = np.where(front, v[:, 0] / depth, np.sign(v[:, 0]) * np.inf)
        sy = np.where(front, v[:, 1] / depth, np.sign(v[:, 1]) * np.inf)
    left, right = max(np.nanmin(sx), -cone), min(np.nanmax(sx), cone)
    bottom, top = max(np.nanmin(sy), -cone), min(np.nanmax(sy), cone)
    if right <= left or top <= bottom:  # casters entirely outside the cone
        left, right, bottom, top = -cone, cone, -cone, cone
    # Margin: a PCF kernel reaching over the frustum's edge must still read "no caster".
    margin = (light.shadow.pcf_radius + 2) / size
    wx, wy = (right - left) * margin, (top - bottom) * margin
    left, right = max(left - wx, -cone), min(right + wx, cone)
    bottom, top = max(bottom - wy, -cone), min(top + wy, cone)
    near = max(float(depth[front].min()) * 0.99, light.shadow.near_m)
    far = max(float(depth.max()) * 1.01, near * 1.01)
    texel = max(right - left, top - bottom) / size
    return LightShadowFrame(view, frustum(left, right, bottom, top, near, far), near, far,
                            texel, tile)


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
