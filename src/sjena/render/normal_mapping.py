"""Surface-detail maps: per-material state for ``shaders/normal_mapping/``.

Normal mapping: the shader decodes the map (``n = normalize(2 * texel - 1)``, green negated for
the DirectX convention, z rebuilt for two-channel maps), scales its tilt by the material's
strength, rotates it back by the normal map's uv-transform rotation, and takes it from tangent
space to world space with the per-fragment re-orthogonalised frame (T, w * cross(N, T), N). An
object-space map's vector is taken to world space by the normal matrix instead. With normal
mapping off, or no map, the interpolated vertex normal is used unchanged.

Parallax occlusion mapping (``parallax.glsl``) moves the uvs every map is sampled at; specular
anti-aliasing (``specular_aa.glsl``) widens the specular lobe by the variance of the normals under
the pixel, read from a float texture of slope moments built here once per normal map (see
:func:`normal_moments`). Turning normal mapping off turns all three off.
"""

from __future__ import annotations

import enum
import weakref

import moderngl
import numpy as np

from ..gpu.resources import ResourceCache, configure_sampling
from ..scene.model import (
    Material,
    NormalMapConvention,
    NormalMapEncoding,
    NormalMapSpace,
    Texture,
)

GREEN_SIGN = {NormalMapConvention.GL: 1.0, NormalMapConvention.DX: -1.0}
#: Texture units of the maps this module binds (the renderer's own units are below 8).
UNIT_HEIGHT_MAP = 10
UNIT_NORMAL_MOMENTS = 11
#: A tangent-space normal this close to the tangent plane has its slope ``xy / z`` taken at this
#: z (a tilt of 86.4 degrees, slope 16), so that moments of extreme texels stay finite.
SLOPE_MIN_Z = 1.0 / 16.0


class ShaderSpace(enum.IntEnum):
    """:class:`NormalMapSpace` as the ``NORMAL_MAP_SPACE_*`` shader constants."""

    TANGENT = 0
    OBJECT = 1


class ShaderEncoding(enum.IntEnum):
    """:class:`NormalMapEncoding` as the ``NORMAL_MAP_ENCODING_*`` shader constants."""

    XYZ = 0
    XY = 1


#: Defines the forward program needs from this module (no numbers hide in the GLSL).
SHADER_DEFINES = {
    **{f"NORMAL_MAP_SPACE_{m.name}": int(m) for m in ShaderSpace},
    **{f"NORMAL_MAP_ENCODING_{m.name}": int(m) for m in ShaderEncoding},
    # A uv footprint whose area is below this fraction of its squared side length is degenerate
    # (the mesh's uvs collapse there): no Jacobian, so no parallax.
    "SURFACE_MAPS_MIN_UV_AREA": 1e-6,
    # Averaged object-space normals shorter than this are a full sphere of directions; Toksvig's
    # variance is capped there instead of dividing by ~0.
    "SPECULAR_AA_MIN_NORMAL_LENGTH": 1e-3,
}

_IDENTITY3 = np.eye(3)


def normal_moments(data: np.ndarray, space: NormalMapSpace, encoding: NormalMapEncoding
                   ) -> np.ndarray:
    """Level-0 moments of a normal map's texels for specular anti-aliasing, (H, W, 4) float32.

    Tangent space: with the decoded normal n (z rebuilt for ``xy``) and its slope
    ``b = (n.x, n.y) / max(n.z, SLOPE_MIN_Z)``, the channels are ``(b.x, b.y, |b|^2, 0)``. Slopes
    scale linearly with the material's strength, so one texture serves every strength, and
    filtering them (mip chain, anisotropy, bilinear) gives the mean and second moment under the
    footprint, whose difference is the slope variance (Olano and Baker 2010). Object space:
    ``(n, 0)`` with n normalised, so that the filtered length is Toksvig's 1 - variance measure
    with no 8-bit quantisation in it.
    """
    c = data.astype(np.float64) * (2.0 / 255.0) - 1.0
    if encoding is NormalMapEncoding.XY:
        xy = c[..., :2]
        n = np.concatenate([xy, np.sqrt(np.maximum(1.0 - np.sum(xy * xy, axis=-1,
                                                                keepdims=True), 0.0))], axis=-1)
    else:
        n = c[..., :3]
    out = np.zeros(data.shape[:2] + (4,), dtype=np.float64)
    if space is NormalMapSpace.OBJECT:
        out[..., :3] = n / np.maximum(np.linalg.norm(n, axis=-1, keepdims=True), 1e-12)
    else:
        b = n[..., :2] / np.maximum(n[..., 2:3], SLOPE_MIN_Z)
        out[..., :2] = b
        out[..., 2] = np.sum(b * b, axis=-1)
    return out.astype(np.float32)


class _MomentsCache:
    """Moment textures per (normal map, space, encoding), released with the normal map."""

    def __init__(self):
        self._by_texture: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()

    def get(self, resources: ResourceCache, tex: Texture, material: Material
            ) -> moderngl.Texture:
        per_tex = self._by_texture.get(tex)
        if per_tex is None:
            per_tex = self._by_texture[tex] = {}
            weakref.finalize(tex, _release_all, per_tex)
        key = (id(resources.ctx), material.normal_map_space, material.normal_map_encoding)
        gl_tex = per_tex.get(key)
        if gl_tex is None:
            m = normal_moments(tex.data, material.normal_map_space, material.normal_map_encoding)
            # Row 0 is the top (v = 1); GL's first row is v = 0, as for every texture.
            gl_tex = resources.ctx.texture(tex.size, 4, np.ascontiguousarray(m[::-1]).tobytes(),
                                           dtype="f4")
            if tex.mipmaps:
                gl_tex.build_mipmaps()
            configure_sampling(gl_tex, tex, resources.max_anisotropy)
            per_tex[key] = gl_tex
        return gl_tex


def _release_all(per_tex: dict) -> None:
    for gl_tex in per_tex.values():
        gl_tex.release()
    per_tex.clear()


_moments = _MomentsCache()


def tilt_rotation(uv_transform: np.ndarray | None) -> np.ndarray:
    """The 2x2 matrix that takes a normal map's tilt from the texture's axes to the mesh's.

    With ``uv_tex = L @ uv + offset``, a direction d along the mesh's uvs is ``L @ d`` along the
    texture's, so the map's vectors turn by L's orthogonal polar factor Q (``L = Q P``, Q from
    the SVD: rotation and any mirroring; the scale P only tiles the map and does not steepen
    it). The tilt goes back through ``Q^T``.
    """
    if uv_transform is None:
        return np.eye(2)
    u, _, vt = np.linalg.svd(np.asarray(uv_transform, dtype=np.float64)[:2, :2])
    return (u @ vt).T


def _set(prog: moderngl.Program, name: str, value) -> None:
    # Program.get: moderngl's Program has no __contains__, so `name in prog` would walk every
    # member name.
    member = prog.get(name, None)
    if member is not None:
        member.value = value


def _set_matrix(prog: moderngl.Program, name: str, m: np.ndarray) -> None:
    member = prog.get(name, None)
    if member is not None:  # GLSL matrices are column-major: the bytes of M.T row-major
        member.write(np.ascontiguousarray(m.T, dtype=np.float32).tobytes())


def material_defines(material: Material, enabled: bool) -> tuple[tuple[str, int], ...]:
    """The ``MATERIAL_*`` defines of the kind of material ``material`` is, with normal mapping
    ``enabled`` or not: which maps it has and how they are encoded. The forward program is built
    per kind (and cached), so that a surface runs only the map code it needs: on a software
    rasteriser every side of a branch on a uniform runs, so with uniform flags every surface
    paid for the normal-map path, though only the cubes of ``shadows`` have a normal map
    (docs/performance.md, "Costs behind code choices"). Hashable: part of the program's cache
    key."""
    has_map = enabled and material.normal_map is not None
    p = material.parallax if enabled else None
    return (
        ("MATERIAL_COLOR_MAP", int(material.color_map is not None)),
        ("MATERIAL_NORMAL_MAP", int(has_map)),
        ("MATERIAL_NORMAL_MAP_SPACE",
         int(ShaderSpace[material.normal_map_space.name]) if has_map else 0),
        ("MATERIAL_NORMAL_MAP_ENCODING",
         int(ShaderEncoding[material.normal_map_encoding.name]) if has_map else 0),
        ("MATERIAL_SPECULAR_AA", int(has_map and material.specular_aa)),
        ("MATERIAL_PARALLAX", int(p is not None)),
        ("MATERIAL_PARALLAX_HEIGHT_IN_ALPHA", int(p is not None and p.height_map is None)),
        ("MATERIAL_PARALLAX_SELF_SHADOW", int(p is not None and p.self_shadow)),
    )


def bind(prog: moderngl.Program, material: Material, resources: ResourceCache, unit: int,
         enabled: bool) -> None:
    """Set ``prog``'s surface-map uniforms for ``material`` and bind its maps (see
    :func:`bind_textures`). Which of them the program uses is fixed by
    :func:`material_defines`; the values are set here. A program keeps them: the renderer calls
    this only when another kind of material was drawn with ``prog`` last."""
    _set_matrix(prog, "u_color_map_transform",
                _IDENTITY3 if material.color_map_transform is None
                else material.color_map_transform)
    normal_xf = (_IDENTITY3 if material.normal_map_transform is None
                 else material.normal_map_transform)
    _set_matrix(prog, "u_normal_map_transform", normal_xf)
    # Every sampler gets its own unit even when unused: two sampler types on one unit (these
    # and the shadow atlas's sampler2DShadow on unit 0) make draws fail (GL 3.3 core, 2.11.7).
    _set(prog, "u_height_map", UNIT_HEIGHT_MAP)
    _set(prog, "u_normal_moments", UNIT_NORMAL_MOMENTS)
    p = material.parallax
    if enabled and p is not None:
        _set(prog, "u_parallax_depth", p.depth)
        _set(prog, "u_parallax_min_steps", p.min_steps)
        _set(prog, "u_parallax_max_steps", p.max_steps)
        _set(prog, "u_parallax_shadow_steps", p.shadow_steps)
        _set(prog, "u_parallax_shadow_softness", p.shadow_softness)
    if enabled and material.normal_map is not None:
        _set(prog, "u_normal_map_strength", material.normal_map_strength)
        _set(prog, "u_normal_map_green_sign", GREEN_SIGN[material.normal_map_convention])
        _set_matrix(prog, "u_normal_map_rotation", tilt_rotation(material.normal_map_transform))
    bind_textures(prog, material, resources, unit, enabled)


def bind_textures(prog: moderngl.Program, material: Material, resources: ResourceCache,
                  unit: int, enabled: bool) -> None:
    """Bind ``material``'s surface maps for a draw with ``prog``: the normal map to ``unit``,
    the height map and normal moments to this module's units (texture units are the context's,
    so every draw binds its own)."""
    if not enabled:
        return
    p = material.parallax
    if p is not None and p.height_map is not None and prog.get("u_height_map", None) is not None:
        resources.texture(p.height_map).use(UNIT_HEIGHT_MAP)
    if material.normal_map is None:
        return
    resources.texture(material.normal_map).use(unit)
    if material.specular_aa and prog.get("u_normal_moments", None) is not None:
        _moments.get(resources, material.normal_map, material).use(UNIT_NORMAL_MOMENTS)
