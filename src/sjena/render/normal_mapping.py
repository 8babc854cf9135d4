"""Tangent-space normal mapping: per-material state for ``shaders/normal_mapping/``.

The shader decodes the map (``n = normalize(2 * texel - 1)``, green negated for the DirectX
convention), scales its tilt by the material's strength, and rotates it from tangent space to
world space with the per-fragment re-orthogonalised frame (T, w * cross(N, T), N). With normal
mapping off, or no map, the interpolated vertex normal is used unchanged.
"""

from __future__ import annotations

import moderngl

from ..gpu.resources import ResourceCache
from ..scene.model import Material, NormalMapConvention

GREEN_SIGN = {NormalMapConvention.GL: 1.0, NormalMapConvention.DX: -1.0}


def bind(prog: moderngl.Program, material: Material, resources: ResourceCache, unit: int,
         enabled: bool) -> None:
    """Set the normal-map uniforms of ``prog`` for ``material`` and bind its map to ``unit``."""
    has_map = enabled and material.normal_map is not None
    if "u_has_normal_map" in prog:
        prog["u_has_normal_map"].value = has_map
    if not has_map:
        return
    resources.texture(material.normal_map).use(unit)
    for name, value in (("u_normal_map_strength", material.normal_map_strength),
                        ("u_normal_map_green_sign", GREEN_SIGN[material.normal_map_convention])):
        if name in prog:
            prog[name].value = value
