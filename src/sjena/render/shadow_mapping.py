"""Shadow mapping (Williams 1978, "Casting curved shadows on curved surfaces").

Pass 1 renders the casters' depth from every shadowed light into one depth atlas: one tile for a
spot light, six cube faces for a point light, one per cascade for a directional light. Pass 2
projects each shaded point into its light's view and compares its depth with the stored one through
a hardware comparison sampler (``sampler2DShadow``). Filters are named GLSL functions in
``shaders/shadow_mapping/filters.glsl`` sharing one compare helper; each light picks its own, and
the ``SHADOW_FILTERS`` define (a bit mask generated from :class:`ShadowFilter`) compiles in only
the filters a frame uses.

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

from ..checks import integer, number
from ..enums import parse_enum
from ..errors import InputError

#: Receiver-plane depth slopes are clamped to this tangent (depth change along the light per unit
#: of distance across it; 5.7 = 80 degrees from facing the light): a receiver nearly edge-on to
#: the light would otherwise extrapolate its plane past real occluders at shadow edges.
MAX_RECEIVER_SLOPE = 5.67

MIN_SHADOW_MAP_SIZE = 16

#: Extra field of view of each cube face, beyond 90 degrees, in texels: a filter kernel at a face's
#: edge then still reads that face's own texels.
CUBE_FACE_MARGIN_TEXELS = 8


class ShadowFilter(enum.IntEnum):
    """Shadow filters. Values become ``SHADOW_FILTER_*`` defines and the per-light filter id."""

    HARD = 0  #: binary: the half level of four bilinear compares (the seed's test, between texels)
    PCF = 1  #: percentage-closer filtering: (2r+2)^2 bilinear hardware comparisons
    POISSON = 2  #: a Vogel disc of taps, rotated per pixel by interleaved gradient noise
    PCSS = 3  #: percentage-closer soft shadows: blocker search, penumbra from the light size
    EVSM = 4  #: exponential variance shadow maps: blurred, mipmapped moments, Chebyshev bound

    @classmethod
    def parse(cls, value: str | ShadowFilter) -> ShadowFilter:
        return parse_enum(cls, value, "shadow filter")


@dataclass(frozen=True)
class ShadowSettings:
    """Per-light shadow-map settings.

    Attributes:
        map_size: side of each square shadow map in texels (per cube face, per cascade),
            16 .. the GPU's limit. Default 2048.
        filter: the :class:`ShadowFilter`. Default PCF.
        pcf_radius: PCF kernel radius in texels: a (2r+2)^2 grid of bilinear compares one texel
            apart at half-texel offsets, reaching r + 1.5 texels from the point, 0 .. 8.
            Default 0: four compares, a 3x3 binomial (one compare places edges less well).
        disc_radius_texels: Poisson/Vogel disc radius in texels, in (0, 32]. Default 1.5.
        edge_sharpness: how many times the PCF, Poisson and EVSM filters' transition is narrowed
            about its half level (``clamp((v - 1/2) s + 1/2, 0, 1)``), in [1, 16]; 1 leaves the
            filter as it is. Default 3: the transition of a wide kernel (which places the edge
            well) over a third of its texels. On ``shadows`` at 2048 and 1920x1080 lit pixels
            rendered darker than 0.9 beside edges fall from 0.120 % to 0.033 % (Poisson) and
            0.124 % to 0.037 % (EVSM) and the outline does not move (docs/shadow_mapping.md).
            PCSS is left alone: its penumbra is the light's.
        taps: taps of the Poisson disc and of the PCSS filter, 1 .. 64. Default 16.
        blocker_taps: taps of the PCSS blocker search, 1 .. 64. Default 16.
        max_penumbra_texels: largest PCSS filter radius, texels, in (0, 64]. Default 24.
        evsm_exponents: EVSM warp exponents (positive, negative), each in (0, 42] (fp32 range).
            Default (40, 40): both warps as steep as 32-bit moments allow (Lauritzen & McCool
            2008). The negative warp bounds the light that the positive one's bound lets bleed
            through at a shadow edge; at 5 it hardly did (on ``shadows``, 2048: leak 0.188 %
            at (40, 5), 0.064 % at (40, 40)).
        evsm_blur_texels: EVSM separable Gaussian blur radius, texels, 0 .. 8. Default 1.
        light_bleeding: EVSM light-bleeding reduction: probabilities below it become 0, the rest
            rescale to [0, 1], in [0, 1). Default 0.1: with both warps at 40 the Chebyshev
            bound is tight and only a little is left to cut (0.3 made lit pixels beside edges
            darker; measured in docs/shadow_mapping.md).
        evsm_anisotropy: anisotropic filtering of the EVSM moments, 1..16. Default 1: on Mesa's
            llvmpipe 16x makes a 1080p frame 20x slower (measured); raise it on a GPU.
        constant_bias_m: depth bias in metres along the light ray, >= 0. Default 0.002.
        slope_scale: ``glPolygonOffset`` factor in the depth pass (in units of the caster's
            depth slope), >= 0. Default 1.5.
        offset_units: ``glPolygonOffset`` units (smallest resolvable depth steps), >= 0.
            Default 1.
        normal_offset_texels: receiver displacement along its normal, in shadow-map texels at the
            receiver's distance, >= 0. Default 0: the receiver-plane depth bias already removes
            acne on flat receivers, and any offset moves shadow edges (measured in
            docs/shadow_mapping.md); raise it for curved receivers at grazing light.
        near_m: smallest near plane a light's frustum is fitted with, metres, > 0. Default 0.05.
    """

    map_size: int = 2048
    filter: ShadowFilter = ShadowFilter.PCF
    pcf_radius: int = 0
    disc_radius_texels: float = 1.5
    edge_sharpness: float = 3.0
    taps: int = 16
    blocker_taps: int = 16
    max_penumbra_texels: float = 24.0
    evsm_exponents: tuple = (40.0, 40.0)
    evsm_blur_texels: int = 1
    light_bleeding: float = 0.1
    evsm_anisotropy: float = 1.0
    constant_bias_m: float = 0.002
    slope_scale: float = 1.5
    offset_units: float = 1.0
    normal_offset_texels: float = 0.0
    near_m: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "filter", ShadowFilter.parse(self.filter))
        # Each check returns the canonical value (an int, a float), stored in place of what was
        # given: a numpy scalar in, a Python number out; a bool is no number.
        for name, lo, hi in (("map_size", MIN_SHADOW_MAP_SIZE, None), ("pcf_radius", 0, 8),
                             ("taps", 1, 64), ("blocker_taps", 1, 64),
                             ("evsm_blur_texels", 0, 8)):
            object.__setattr__(self, name, integer(f"shadow {name}", getattr(self, name), lo, hi))
        for name, lo, hi, lo_open in (
                ("disc_radius_texels", 0.0, 32.0, True), ("edge_sharpness", 1.0, 16.0, False),
                ("max_penumbra_texels", 0.0, 64.0, True), ("light_bleeding", 0.0, 0.999, False),
                ("evsm_anisotropy", 1.0, 16.0, False), ("constant_bias_m", 0.0, None, False),
                ("slope_scale", 0.0, None, False), ("offset_units", 0.0, None, False),
                ("normal_offset_texels", 0.0, None, False), ("near_m", 0.0, None, True)):
            object.__setattr__(self, name, number(f"shadow {name}", getattr(self, name), lo, hi,
                                                  lo_open))
        e = self.evsm_exponents
        if isinstance(e, np.ndarray):
            e = e.tolist()
        if not isinstance(e, (tuple, list)) or len(e) != 2:
            raise InputError("shadow evsm_exponents: expected two numbers (positive, negative), "
                             f"got {self.evsm_exponents!r}")
        object.__setattr__(self, "evsm_exponents", tuple(
            number(f"shadow evsm_exponents[{k}]", x, 0.0, 42.0, lo_open=True)
            for k, x in enumerate(e)))


@dataclass(frozen=True)
class CascadeSettings:
    """Cascaded shadow maps of a directional light (Engel, "Cascaded shadow maps", ShaderX5 2006;
    Zhang et al., "Parallel-split shadow maps", 2006).

    Attributes:
        count: number of cascades, 1..4. Default 4.
        split_lambda: blend of logarithmic (1) and uniform (0) split distances, in [0, 1]
            (the practical split scheme). Default 0.9: with a near plane of centimetres and a
            far one of hundreds of metres, the uniform part would otherwise make the first
            cascade tens of metres deep.
        blend_fraction: width of the band at a cascade's far end where it is blended into the
            next, as a fraction of the cascade's depth range, in [0, 0.5]. Default 0.1.
        max_distance_m: view distance the cascades cover, metres, > 0; None: the camera's far
            plane. Beyond it points are lit.
    """

    count: int = 4
    split_lambda: float = 0.9
    blend_fraction: float = 0.1
    max_distance_m: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "count", integer("cascades count", self.count, 1, 4))
        for name, hi in (("split_lambda", 1.0), ("blend_fraction", 0.5)):
            object.__setattr__(self, name, number(f"cascades {name}", getattr(self, name), 0, hi))
        if self.max_distance_m is not None:
            object.__setattr__(self, "max_distance_m", number(
                "cascades max_distance_m", self.max_distance_m, 0, lo_open=True))


@dataclass(frozen=True)
class ShadowView:
    """One shadow map of a frame: a projection from a light into one atlas tile.

    ``texel_ws`` is the world size of one texel: per metre of distance from the light for a
    perspective view, in metres for an orthographic one. ``split_far`` is the camera view depth
    where a cascade ends (directional lights), else 0.
    """

    view_from_world: np.ndarray
    clip_from_view: np.ndarray
    near: float
    far: float
    ortho: bool
    texel_ws: float
    tile: tuple[int, int, int]  #: x, y, size in atlas texels
    split_near: float = 0.0
    split_far: float = 0.0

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


def ortho(left: float, right: float, bottom: float, top: float, near: float, far: float
          ) -> np.ndarray:
    """Orthographic projection (``glOrtho``), depth to [-1, 1]."""
    m = np.eye(4)
    m[0, 0], m[0, 3] = 2.0 / (right - left), -(right + left) / (right - left)
    m[1, 1], m[1, 3] = 2.0 / (top - bottom), -(top + bottom) / (top - bottom)
    m[2, 2], m[2, 3] = -2.0 / (far - near), -(far + near) / (far - near)
    return m


def fit_perspective(view: np.ndarray, half_tan: float, settings: ShadowSettings,
                    caster_points: np.ndarray, tile: tuple[int, int, int]) -> ShadowView:
    """A perspective shadow view looking down -Z of ``view``, inside a square of half-angle
    tangent ``half_tan``, cut down to the angular bounds of ``caster_points`` (world points that
    bound every caster, e.g. their boxes' corners) with a margin of a few texels for filter
    kernels, and with a depth range spanning the casters only.

    A receiver outside such a frustum needs no lookup: beside it or in front of its near plane no
    caster is in the way (lit); beyond its far plane every texel holding a caster is in front of
    it, which the shader gets right by clamping the reference depth to 1. Fewer wasted texels
    mean sharper shadows.
    """
    size = tile[2]
    pts = np.asarray(caster_points, dtype=np.float64).reshape(-1, 3)
    v = pts @ view[:3, :3].T + view[:3, 3]
    depth = -v[:, 2]
    front = depth > settings.near_m
    if not front.any():  # nothing can cast here: any valid frustum will do
        n = settings.near_m
        return ShadowView(view, frustum(-half_tan, half_tan, -half_tan, half_tan, n, 2 * n), n,
                          2 * n, False, 2 * half_tan / size, tile)
    # A box corner behind the light makes that box span the whole view: clamp to the cone.
    with np.errstate(divide="ignore", invalid="ignore"):
        sx = np.where(front, v[:, 0] / depth, np.sign(v[:, 0]) * np.inf)
        sy = np.where(front, v[:, 1] / depth, np.sign(v[:, 1]) * np.inf)
    left, right = max(np.nanmin(sx), -half_tan), min(np.nanmax(sx), half_tan)
    bottom, top = max(np.nanmin(sy), -half_tan), min(np.nanmax(sy), half_tan)
    if right <= left or top <= bottom:  # casters entirely outside the cone
        left, right, bottom, top = -half_tan, half_tan, -half_tan, half_tan
    margin = (max(settings.pcf_radius, settings.disc_radius_texels,
                  settings.evsm_blur_texels) + 2) / size
    wx, wy = (right - left) * margin, (top - bottom) * margin
    left, right = max(left - wx, -half_tan), min(right + wx, half_tan)
    bottom, top = max(bottom - wy, -half_tan), min(top + wy, half_tan)
    # Depth is linear over a box, so its nearest point is a corner; a box reaching behind the
    # light (a corner at depth < near_m) makes the near plane as close as allowed.
    near = max(float(depth.min()) * 0.99, settings.near_m)
    far = max(float(depth.max()) * 1.01, near * 1.01)
    texel = max(right - left, top - bottom) / size
    return ShadowView(view, frustum(left, right, bottom, top, near, far), near, far, False, texel,
                      tile)


def spot_views(light, caster_points: np.ndarray, tiles: list) -> list[ShadowView]:
    return [fit_perspective(light.view_from_world(), math.tan(math.radians(light.outer_cone_deg)),
                            light.shadow, caster_points, tiles[0])]


#: Cube faces (+X, -X, +Y, -Y, +Z, -Z) as (forward, up), the OpenGL cube-map convention.
CUBE_FACES = (((1, 0, 0), (0, -1, 0)), ((-1, 0, 0), (0, -1, 0)), ((0, 1, 0), (0, 0, 1)),
              ((0, -1, 0), (0, 0, -1)), ((0, 0, 1), (0, -1, 0)), ((0, 0, -1), (0, -1, 0)))


def point_views(light, caster_points: np.ndarray, tiles: list) -> list[ShadowView]:
    """Six perspective views, one per cube face (the shader picks a face by the major axis of
    light-to-point). Each covers a little more than 90 degrees so kernels at edges stay inside."""
    from ..scene import transforms as tf

    p = np.asarray(light.position)
    half = 1.0 + 2.0 * CUBE_FACE_MARGIN_TEXELS / light.shadow.map_size
    return [fit_perspective(tf.look_at(p, p + np.asarray(fwd, float), up), half, light.shadow,
                            caster_points, tile)
            for (fwd, up), tile in zip(CUBE_FACES, tiles, strict=True)]


def tiles_needed(light) -> int:
    from ..scene.model import DirectionalLight, PointLight

    if isinstance(light, PointLight):
        return 6
    if isinstance(light, DirectionalLight):
        return light.cascades.count
    return 1


def pack_atlas(sizes: list[int], max_size: int) -> tuple[int, list[tuple[int, int, int]]]:
    """Place square tiles in one square atlas (shelf packing, largest first). Returns (atlas
    side, [(x, y, size)] in the input order). Power-of-two tiles land on multiples of their own
    size, so each tile's mipmap chain never mixes in a neighbour (EVSM relies on it)."""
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

            raise GPUError(f"shadow maps of sizes {sorted(sizes, reverse=True)} do not fit one "
                           f"{max_size}x{max_size} atlas (the GPU's limit): use smaller map_size "
                           "values or fewer shadowed lights")
        side *= 2
