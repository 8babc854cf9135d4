"""A numpy evaluation of the PBR shading, for checking the renderer against the specifications.

Independent of the GLSL (shaders/pbr/brdf.glsl): written from the same formulas, in float64.

* :func:`brdf_cos`: glTF 2.0 specification, Appendix B, the metallic-roughness BRDF times n.l
  (Lambert diffuse, GGX distribution, Smith height-correlated visibility, Schlick Fresnel with
  F0 = 0.04, mixed by metallic).
* :func:`ambient`: the constant-environment term (documented in docs/materials.md).
* :func:`punctual_scale`, :func:`spot_cone`: KHR_lights_punctual's inverse-square falloff with
  the range window, and its cone attenuation.
* :func:`srgb_encode`, :func:`tonemap_aces`, :func:`tonemap_pbr_neutral`: the output transforms.
"""

from __future__ import annotations

import numpy as np

DIELECTRIC_F0 = 0.04
MIN_ROUGHNESS = 0.045  # as brdf.glsl's PBR_MIN_ROUGHNESS (Filament's)
MIN_N_DOT_V = 1e-4


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1, keepdims=True)


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def alpha_sq(roughness) -> np.ndarray:
    a = np.maximum(np.asarray(roughness, dtype=np.float64), MIN_ROUGHNESS) ** 2
    return a * a


def brdf_cos(n, v, light_dir, base, metallic, roughness) -> np.ndarray:
    """f(l, v) (n . l) per point: (N, 3) linear RGB per unit of perpendicular irradiance.
    ``n, v, light_dir``: (N, 3) unit normal, direction to the eye, direction to the light;
    ``base`` (N, 3) or (3,); ``metallic``, ``roughness`` scalars or (N, 1)."""
    n, v, l = (np.asarray(x, dtype=np.float64) for x in (n, v, light_dir))  # noqa: E741
    base = np.broadcast_to(np.asarray(base, dtype=np.float64), n.shape)
    metallic = np.asarray(metallic, dtype=np.float64)
    a2 = alpha_sq(roughness)
    n_dot_l = _dot(n, l)
    n_dot_v = np.maximum(_dot(n, v), MIN_N_DOT_V)
    h = _unit(l + v)
    n_dot_h = _dot(n, h)
    v_dot_h = np.abs(_dot(v, h))
    # Appendix B.3.2: D = a^2 chi+(NdotH) / (pi ((NdotH)^2 (a^2 - 1) + 1)^2)
    d = np.where(n_dot_h > 0, a2 / (np.pi * (n_dot_h ** 2 * (a2 - 1) + 1) ** 2), 0.0)
    # Smith height-correlated V (Appendix B.3.2)
    nl = np.maximum(n_dot_l, 0.0)
    vis = 0.5 / (nl * np.sqrt(n_dot_v ** 2 * (1 - a2) + a2)
                 + n_dot_v * np.sqrt(nl ** 2 * (1 - a2) + a2))
    specular = vis * d
    schlick = (1 - v_dot_h) ** 5
    metal = specular * (base + (1 - base) * schlick)  # conductor_fresnel
    fr = DIELECTRIC_F0 + (1 - DIELECTRIC_F0) * schlick  # fresnel_mix with ior 1.5
    dielectric = (1 - fr) * base / np.pi + fr * specular
    f = (1 - metallic) * dielectric + metallic * metal
    return np.where(n_dot_l > 0, f * nl, 0.0)


def ambient(n, v, base, metallic, roughness, la, occlusion=1.0) -> np.ndarray:
    """Light reflected from a uniform ambient radiance ``la``: diffuse albedo base (1 - metallic)
    plus Karis's (2014) analytic environment-BRDF fit for the specular, times occlusion."""
    n_dot_v = np.maximum(_dot(np.asarray(n, float), np.asarray(v, float)), MIN_N_DOT_V)
    base = np.broadcast_to(np.asarray(base, dtype=np.float64), np.shape(n))
    r = np.sqrt(np.sqrt(alpha_sq(roughness)))
    c0 = np.array([-1.0, -0.0275, -0.572, 0.022])
    c1 = np.array([1.0, 0.0425, 1.04, -0.04])
    rr = r * c0 + c1  # roughness () or (N, 1) -> (4,) or (N, 4)
    rx, ry, rz, rw = (rr[..., k:k + 1] for k in range(4))
    a004 = np.minimum(rx * rx, np.exp2(-9.28 * n_dot_v)) * rx + ry
    ab_x, ab_y = -1.04 * a004 + rz, 1.04 * a004 + rw
    f0 = DIELECTRIC_F0 * (1 - metallic) + base * metallic
    albedo = base * (1 - metallic) + f0 * ab_x + ab_y
    return np.asarray(la) * albedo * occlusion


def punctual_scale(distance_m, intensity: float, range_m: float | None = None) -> np.ndarray:
    """KHR_lights_punctual: a point or spot light's irradiance scale at ``distance_m``,
    ``intensity / d^2``, windowed by ``clamp(1 - (d / range)^4, 0, 1)^2`` when a range is set."""
    d = np.asarray(distance_m, dtype=np.float64)
    window = 1.0 if range_m is None else np.clip(1 - (d / range_m) ** 4, 0, 1) ** 2
    return intensity * window / (d * d)


def spot_cone(cos_angle, inner_rad: float, outer_rad: float) -> np.ndarray:
    """KHR_lights_punctual's spot attenuation: saturate(cd * scale + offset)^2 with
    scale = 1 / max(0.001, cos(inner) - cos(outer)), offset = -cos(outer) * scale."""
    scale = 1.0 / max(0.001, np.cos(inner_rad) - np.cos(outer_rad))
    offset = -np.cos(outer_rad) * scale
    return np.clip(np.asarray(cos_angle) * scale + offset, 0, 1) ** 2


def srgb_encode(linear) -> np.ndarray:
    """IEC 61966-2-1 encoding of clamped linear values, as floats in [0, 1]."""
    c = np.clip(np.asarray(linear, dtype=np.float64), 0, 1)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def tonemap_aces(x) -> np.ndarray:
    """Narkowicz 2015: x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14), clamped to [0, 1]."""
    x = np.asarray(x, dtype=np.float64)
    return np.clip(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0, 1)


def tonemap_pbr_neutral(color) -> np.ndarray:
    """Khronos PBR Neutral, per RGB row of ``color`` (..., 3)."""
    c = np.maximum(np.asarray(color, dtype=np.float64), 0.0)
    start, desat = 0.8 - 0.04, 0.15
    x = c.min(axis=-1, keepdims=True)
    offset = np.where(x < 0.08, x - 6.25 * x * x, 0.04)
    c = c - offset
    peak = c.max(axis=-1, keepdims=True)
    d = 1 - start
    new_peak = 1 - d * d / (peak + d - start)
    scaled = c * new_peak / np.where(peak > 0, peak, 1)
    g = 1 - 1 / (desat * (peak - new_peak) + 1)
    out = scaled * (1 - g) + new_peak * g
    return np.where(peak < start, c, out)


def srgb_decode(encoded) -> np.ndarray:
    """IEC 61966-2-1 decoding of values in [0, 1] to linear."""
    c = np.asarray(encoded, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
