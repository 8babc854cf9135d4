"""Packing lights into the ``LightBlock`` uniform buffer (std140; mirrors common/lights.glsl)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import InputError
from ..scene.model import SpotLight
from .shadow_mapping import LightShadowFrame

#: Size of the uniform array; a define in the shaders, so one compiled program serves any count.
MAX_LIGHTS = 8
_VEC4S_PER_LIGHT = 6 + 4 + 3  # six vec4, one mat4, three vec4
LIGHT_STRIDE_BYTES = _VEC4S_PER_LIGHT * 16
BLOCK_BYTES = MAX_LIGHTS * LIGHT_STRIDE_BYTES + 16


def pack_lights(lights: list[SpotLight], shadows: dict[int, LightShadowFrame],
                atlas_side: int) -> bytes:
    """std140 bytes for ``LightBlock``. ``shadows`` maps light index -> its shadow frame."""
    if len(lights) > MAX_LIGHTS:
        raise InputError(f"scene has {len(lights)} lights; at most {MAX_LIGHTS} are supported")
    data = np.zeros((MAX_LIGHTS, _VEC4S_PER_LIGHT, 4), dtype=np.float32)
    for i, light in enumerate(lights):
        row = data[i]
        row[0, :3] = light.position
        row[1, :3] = light.direction
        row[2, :3] = light.ambient
        row[3, :3] = light.diffuse
        row[4, :3] = light.specular
        cos_outer = math.cos(math.radians(light.outer_cone_deg))
        # smoothstep needs edge0 < edge1: an inner cone equal to the outer one is a hard edge.
        cos_inner = max(math.cos(math.radians(light.inner_cone_deg)), cos_outer + 1e-6)
        sf = shadows.get(i)
        row[5] = (cos_outer, cos_inner, 1.0 if sf is not None else 0.0, 0.0)
        if sf is not None:
            # std140 mat4: four column vec4s; rows of M.T are the columns of M.
            row[6:10] = sf.clip_from_world.T
            x, y, size = sf.tile
            row[10] = (x / atlas_side, y / atlas_side, size / atlas_side, size / atlas_side)
            s = light.shadow
            row[11] = (s.constant_bias_m, s.normal_offset_texels, sf.texel_per_metre,
                       s.pcf_radius)
            row[12] = (sf.near, sf.far, 1.0 / size, size)
    count = np.array([len(lights), 0, 0, 0], dtype=np.int32)
    return data.tobytes() + count.tobytes()
