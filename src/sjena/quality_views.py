"""Where a shadow's errors are: which shadow view shaded each pixel (the spot's map, a cube face,
a cascade), the metrics of :mod:`sjena.quality` per view, and a per-pixel error picture.

The view of a pixel is the one the forward shader picks (shaders/shadow_mapping/
shadow_mapping.glsl): a point light's cube face by the major axis of light-to-point (ties to x,
then y); a directional light's cascade from the renderer's own cascade AOV (pixels in a blend
band count for the cascade blending out); a spot light's one map. The per-view counts use the
same scored pixels, truths and boundary (against all four neighbours, in whichever view) as the
whole-image metrics, so the views' misclassified pixels add up to the image's.

Error picture (:func:`error_image`), over the render dimmed to grey: green where a scored pixel
is right, red a leak (truly shadowed, rendered brighter than 0.5), blue acne (truly lit,
rendered darker than 0.9); for a filter scored against the area light, yellow where a penumbra
pixel is off the area-light truth by more than :data:`PENUMBRA_WRONG`; unscored pixels grey.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .errors import InputError
from .reference import metrics
from .scene.model import DirectionalLight, PointLight

#: Cube faces in the shader's order (faces 0..5).
CUBE_FACE_NAMES = ("+X", "-X", "+Y", "-Y", "+Z", "-Z")

#: A penumbra pixel this far off the area-light truth is drawn yellow in the error picture.
PENUMBRA_WRONG = 0.25

VIEW_CSV_COLUMNS = ("scene", "light", "filter", "map_size", "cascades", "view", "truth",
                    "scored", "lit", "shadowed", "acne", "leak", "boundary_pixels",
                    "misclassified", "outline_error", "penumbra_error", "penumbra_pixels")


@dataclass(frozen=True)
class ViewRow:
    """The metrics of one shadow view in one render (fractions; NaN where the view has none of
    the pixels a ratio divides by). ``view``: "spot", a cube face ("+X" ..) or "cascade k"."""

    scene: str
    light: int
    filter: str
    map_size: int
    cascades: int | None
    view: str
    truth: str
    scored: int
    lit: int
    shadowed: int
    acne: float
    leak: float
    boundary_pixels: int
    misclassified: int
    outline_error: float
    penumbra_error: float
    penumbra_pixels: int

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def view_names(light, cascades: int | None = None) -> tuple[str, ...]:
    """Names of a light's shadow views: one spot map, six cube faces, or ``cascades`` cascades
    (default: the light's own count)."""
    if isinstance(light, PointLight):
        return CUBE_FACE_NAMES
    if isinstance(light, DirectionalLight):
        n = light.cascades.count if cascades is None else int(cascades)
        return tuple(f"cascade {k}" for k in range(n))
    return ("spot",)


def cube_faces(position_ws: np.ndarray, light_position) -> np.ndarray:
    """(H, W) int cube face (0..5, :data:`CUBE_FACE_NAMES`) of each point, by the major axis of
    light-to-point as the shader's cube_face() picks it (ties to x, then y); -1 where the point
    is not finite (background)."""
    d = np.asarray(position_ws, np.float64) - np.asarray(light_position, np.float64)
    a = np.abs(d)
    x_major = (a[..., 0] >= a[..., 1]) & (a[..., 0] >= a[..., 2])
    y_major = ~x_major & (a[..., 1] >= a[..., 2])
    axis = np.where(x_major, 0, np.where(y_major, 1, 2))
    positive = np.take_along_axis(d, axis[..., None], -1)[..., 0] > 0
    face = 2 * axis + np.where(positive, 0, 1)
    return np.where(np.isfinite(d).all(axis=-1), face, -1)


def view_index(light, hard: dict, cascade_aov: np.ndarray | None = None) -> np.ndarray:
    """(H, W) int: which of ``light``'s views (:func:`view_names`) shades each pixel, -1 none.

    ``hard``: :func:`~sjena.reference.raycast.visibility`'s dict (its hit points); for a
    directional light ``cascade_aov``, the renderer's ``aov="cascade"`` image of the same
    frame and settings (its own split distances)."""
    hit = np.asarray(hard["hit"], bool)
    if isinstance(light, PointLight):
        return np.where(hit, cube_faces(hard["position_ws"], light.position), -1)
    if isinstance(light, DirectionalLight):
        if cascade_aov is None:
            raise InputError("cascade_aov: a directional light's views need the renderer's "
                             "cascade AOV of the same frame")
        k = np.rint(np.nan_to_num(np.asarray(cascade_aov, np.float64), nan=-1)).astype(int)
        return np.where(hit, k, -1)
    return np.where(hit, 0, -1)


def view_rows(rendered: np.ndarray, hard: dict, soft: np.ndarray, mask: np.ndarray,
              index: np.ndarray, names, area_light: bool, **labels) -> list[ViewRow]:
    """One :class:`ViewRow` per view name: the metrics of :func:`sjena.quality.score` over the
    scored pixels that view shades. ``labels``: scene, light, filter, map_size, cascades."""
    r = np.asarray(rendered, np.float64)
    point = np.asarray(hard["visibility"], np.float64)
    boundary = metrics.boundary_mask(point, mask)
    wrong = mask & ((r >= 0.5) != (point >= 0.5))
    if area_light:
        lit, shadowed = mask & (soft == 1), mask & (soft == 0)
    else:
        lit, shadowed = mask & (point == 1), mask & (point == 0)
    acne, leak = lit & (r < 0.9), shadowed & (r > 0.5)
    region = metrics.dilate(mask & (soft > 0) & (soft < 1), 2) & mask
    diff = np.abs(r - soft)
    out = []
    for k, name in enumerate(names):
        v = index == k
        n_lit, n_sh = int((lit & v).sum()), int((shadowed & v).sum())
        n_b, n_wrong = int((boundary & v).sum()), int((wrong & v).sum())
        pen = region & v
        out.append(ViewRow(
            view=name, truth="area" if area_light else "point", scored=int((mask & v).sum()),
            lit=n_lit, shadowed=n_sh,
            acne=int((acne & v).sum()) / n_lit if n_lit else float("nan"),
            leak=int((leak & v).sum()) / n_sh if n_sh else float("nan"),
            boundary_pixels=n_b, misclassified=n_wrong,
            outline_error=n_wrong / n_b if n_b else (0.0 if n_wrong == 0 else float("inf")),
            penumbra_error=float(diff[pen].mean()) if pen.any() else float("nan"),
            penumbra_pixels=int(pen.sum()), **labels))
    return out


def error_image(rendered: np.ndarray, hard: dict, soft: np.ndarray, mask: np.ndarray,
                area_light: bool) -> np.ndarray:
    """(H, W, 3) uint8 picture of a render's errors (see the module docstring)."""
    r = np.clip(np.nan_to_num(np.asarray(rendered, np.float64)), 0.0, 1.0)
    point = np.asarray(hard["visibility"], np.float64)
    grey = 0.25 + 0.45 * r
    rgb = np.repeat((0.6 * grey)[..., None], 3, axis=2)
    rgb[mask] = np.stack([0.55 * grey, grey, 0.55 * grey], axis=-1)[mask]
    if area_light:
        lit, shadowed = mask & (soft == 1), mask & (soft == 0)
        off = mask & (soft > 0) & (soft < 1) & (np.abs(r - soft) > PENUMBRA_WRONG)
        rgb[off] = (1.0, 0.85, 0.0)
    else:
        lit, shadowed = mask & (point == 1), mask & (point == 0)
    rgb[shadowed & (r > 0.5)] = (1.0, 0.08, 0.08)
    rgb[lit & (r < 0.9)] = (0.15, 0.4, 1.0)
    return np.round(rgb * 255).astype(np.uint8)
