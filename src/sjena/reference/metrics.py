"""Scoring a rendered shadow against the ray-cast truth (:mod:`sjena.reference.raycast`): which
pixels are scored, and the acne, leak, outline and penumbra metrics over them.

Pure numpy, no embree: images are (H, W) arrays, row 0 at the top, as
:func:`~sjena.reference.raycast.visibility` returns them; a rendered shadow factor is 1 lit,
0 shadowed. docs/quality.md defines every metric, and the scoring convention with which
:mod:`sjena.quality` applies them.
"""

from __future__ import annotations

import numpy as np

from ..checks import array, integer, number
from ..errors import InputError
from ..limits import MAX_IMAGE_SIDE

#: How far past [0, 1] a rendered shadow factor may stray: GPU arithmetic (a cascade blend's
#: ``mix``) can step a few float32 ulps out; a value further out is another quantity (a 0..255
#: image), not rounding.
FACTOR_SLACK = 1e-3


def _image_arg(name: str, value, shape: tuple[int, int] | None = None, dtype=np.float64):
    try:
        a = np.asarray(value, dtype=dtype)
    except (TypeError, ValueError):
        raise InputError(f"{name}: expected a numeric (H, W) array, "
                         f"got {type(value).__name__}") from None
    if a.ndim != 2:
        raise InputError(f"{name}: expected an (H, W) array, got shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise InputError(f"{name}: expected shape {shape} (as the first image), got {a.shape}")
    return a


def _mask_arg(name: str, value, shape: tuple[int, int]) -> np.ndarray:
    a = np.asarray(value)
    if a.dtype != np.bool_:
        raise InputError(f"{name}: expected a bool array, got dtype {a.dtype}")
    if a.shape != shape:
        raise InputError(f"{name}: expected shape {shape}, got {a.shape}")
    return a


def _ref_arrays(ref) -> dict:
    if not isinstance(ref, dict):
        raise InputError(f"ref: expected the dict visibility() returns, got {type(ref).__name__}")
    need = ("hit", "object_id", "in_cone", "n_dot_l")
    missing = [k for k in need if k not in ref]
    if missing:
        raise InputError(f"ref: missing keys {missing} (pass the dict visibility() returns)")
    hit = np.asarray(ref["hit"])
    if hit.ndim != 2:
        raise InputError(f"ref['hit']: expected an (H, W) array, got shape {hit.shape}")
    # hit and in_cone are masks: a float or string there would be cast to bool, 0.5 as True;
    # n_dot_l may be NaN (not scored)
    kinds = {"hit": "b", "object_id": "iu", "in_cone": "b", "n_dot_l": "fiu"}
    return {k: array(f"ref[{k!r}]", ref[k], (hit.shape[0], hit.shape[1]), kinds[k],
                     finite=False, nonempty=False) for k in need}


def silhouette_mask(object_id) -> np.ndarray:
    """(H, W) bool: pixels whose 3x3 neighbourhood holds a different object id (background is
    -1) or reaches outside the image."""
    ids = np.asarray(object_id)
    if ids.ndim != 2 or ids.dtype.kind not in "iu":
        raise InputError(f"object_id: expected an (H, W) integer array, got shape {ids.shape} "
                         f"dtype {ids.dtype}")
    ids = ids.astype(np.int64)
    # pad with an id no pixel has, so border pixels always count as near a silhouette
    pad = np.pad(ids, 1, constant_values=ids.min(initial=0) - 2)
    h, w = ids.shape
    near = np.zeros(ids.shape, bool)
    for dr in range(3):
        for dc in range(3):
            near |= pad[dr:dr + h, dc:dc + w] != ids
    return near


def scored_mask(ref: dict, n_dot_l_min: float = 0.1) -> np.ndarray:
    """(H, W) bool: pixels where a shadow judgement is meaningful.

    A pixel is scored when it hits geometry, lies inside the light's outer cone, has
    ``n_dot_l > n_dot_l_min`` (lit side, away from the terminator where shading hides shadows),
    and is not within one pixel of a silhouette (:func:`silhouette_mask`: a different object id,
    background, or the image border in its 3x3 neighbourhood), where rasterisation and ray casting
    legitimately disagree about which surface a pixel shows.
    """
    a = _ref_arrays(ref)
    n_dot_l_min = number("n_dot_l_min", n_dot_l_min)
    ndl = np.nan_to_num(a["n_dot_l"].astype(np.float64), nan=-np.inf)
    return a["hit"] & a["in_cone"] & (ndl > n_dot_l_min) & ~silhouette_mask(a["object_id"])


def _ratio(num: int, den: int) -> float:
    return float(num) / den if den else float("nan")


def _boundary(t: np.ndarray, m: np.ndarray) -> np.ndarray:
    boundary = np.zeros(t.shape, bool)
    # compare each pixel with its right and lower neighbour; mark both ends of a differing edge
    dh = m[:, :-1] & m[:, 1:] & (t[:, :-1] != t[:, 1:])
    boundary[:, :-1] |= dh
    boundary[:, 1:] |= dh
    dv = m[:-1, :] & m[1:, :] & (t[:-1, :] != t[1:, :])
    boundary[:-1, :] |= dv
    boundary[1:, :] |= dv
    return boundary


def boundary_mask(truth, mask) -> np.ndarray:
    """(H, W) bool: the true shadow outline, as :func:`shadow_metrics` counts it: scored pixels
    whose truth differs from one of their 4 neighbours that is itself scored."""
    t = _image_arg("truth", truth)
    return _boundary(t, _mask_arg("mask", mask, t.shape))


def shadow_metrics(rendered, truth, mask) -> dict:
    """Compare a rendered shadow factor with hard-shadow truth over scored pixels.

    Args:
        rendered: (H, W) shadow factor in [0, 1] from the renderer (1 lit, 0 shadowed); must be
            finite on scored pixels.
        truth: (H, W) true visibility, values in {0, 1} on scored pixels.
        mask: (H, W) bool, :func:`scored_mask`.

    Returns a dict:
        ``scored``, ``lit`` (truth 1), ``shadowed`` (truth 0): pixel counts within the mask.
        ``acne``: fraction of scored lit pixels rendered darker than 0.9 (NaN if none are lit).
        ``leak``: fraction of scored shadowed pixels rendered brighter than 0.5 (NaN if none).
        ``boundary_pixels``: scored pixels whose truth differs from one of their 4 neighbours,
            counting only neighbours that are themselves scored (an unscored neighbour's truth
            is background, out-of-cone or a different surface, not a shadow edge).
        ``misclassified``: scored pixels where ``(rendered >= 0.5) != (truth >= 0.5)``.
        ``outline_error``: ``misclassified / boundary_pixels`` (misclassified pixels per pixel of
            true shadow outline, i.e. roughly how many pixels the outline is off); 0 when both
            are 0, inf when there is no outline but misclassified pixels.
    """
    r = _image_arg("rendered", rendered)
    t = _image_arg("truth", truth, r.shape)
    m = _mask_arg("mask", mask, r.shape)
    if not np.isfinite(r[m]).all():
        raise InputError("rendered: contains NaN or infinity on scored pixels")
    _factor_range("rendered", r[m])
    tm = t[m]
    if not np.isin(tm, (0.0, 1.0)).all():
        raise InputError("truth: expected values in {0, 1} on scored pixels (hard visibility)")
    lit = m & (t == 1.0)
    shadowed = m & (t == 0.0)
    n_lit, n_sh = int(lit.sum()), int(shadowed.sum())
    n_boundary = int(_boundary(t, m).sum())
    mis = int((m & ((r >= 0.5) != (t >= 0.5))).sum())
    # no true outline: perfect if nothing is misclassified, unboundedly wrong otherwise
    outline = mis / n_boundary if n_boundary else (0.0 if mis == 0 else float("inf"))
    return {
        "scored": int(m.sum()),
        "lit": n_lit,
        "shadowed": n_sh,
        "acne": _ratio(int((lit & (r < 0.9)).sum()), n_lit),
        "leak": _ratio(int((shadowed & (r > 0.5)).sum()), n_sh),
        "boundary_pixels": n_boundary,
        "misclassified": mis,
        "outline_error": outline,
    }


def _factor_range(name: str, values: np.ndarray) -> None:
    if values.size and (values.min() < -FACTOR_SLACK or values.max() > 1 + FACTOR_SLACK):
        raise InputError(f"{name}: expected values in [0, 1] on scored pixels (a shadow factor, "
                         f"1 lit), got {values.min():g} .. {values.max():g}")


def _spread(a: np.ndarray, radius: int, axis: int) -> np.ndarray:
    """Pixels within ``radius`` of a True pixel along ``axis``: a difference of running counts,
    so the cost does not grow with the radius."""
    n = a.shape[axis]
    counts = np.cumsum(a, axis=axis)
    counts = np.concatenate([np.zeros_like(counts.take([0], axis=axis)), counts], axis=axis)
    i = np.arange(n)
    return (counts.take(np.minimum(i + radius + 1, n), axis=axis)
            - counts.take(np.maximum(i - radius, 0), axis=axis)) > 0


def dilate(mask, radius: int = 2) -> np.ndarray:
    """Binary dilation by a (2 radius + 1)^2 square, numpy only; outside the image is False."""
    a = np.asarray(mask)
    if a.ndim != 2:
        raise InputError(f"mask: expected an (H, W) array, got shape {a.shape}")
    if a.dtype != np.bool_:  # a float mask cast to bool would count 0.5 as True
        raise InputError(f"mask: expected a bool array, got dtype {a.dtype}")
    # bounded as image sides are: a larger radius is a mistake (and reaches no farther)
    r = integer("radius", radius, 0, MAX_IMAGE_SIDE)
    if a.size == 0:
        return a.copy()
    # the square is separable: dilate the rows, then the columns
    return _spread(_spread(a, r, 1), r, 0)


def penumbra_error(rendered, soft_truth, mask) -> float:
    """Mean ``|rendered - soft_truth|`` over the penumbra: scored pixels with
    ``0 < soft_truth < 1``, dilated by 2 pixels (5 x 5 square) and intersected with ``mask``.
    NaN when the scored region has no penumbra."""
    r = _image_arg("rendered", rendered)
    s = _image_arg("soft_truth", soft_truth, r.shape)
    m = _mask_arg("mask", mask, r.shape)
    # a NaN truth is neither penumbra nor not: it would read as "no penumbra" (NaN returned)
    sm = s[m]
    if not np.isfinite(sm).all() or (sm.size and (sm.min() < 0 or sm.max() > 1)):
        raise InputError("soft_truth: expected finite values in [0, 1] on scored pixels (the "
                         "visible fraction soft_visibility returns)")
    pen = m & (s > 0) & (s < 1)
    region = dilate(pen, 2) & m
    if not region.any():
        return float("nan")
    diff = np.abs(r[region] - s[region])
    if not np.isfinite(diff).all():
        raise InputError("rendered: contains NaN or infinity in the penumbra region")
    return float(diff.mean())
