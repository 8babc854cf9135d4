"""The one renderer under the library, the CLI and the viewer.

:class:`Renderer` owns a moderngl context, compiled programs and GPU copies of scene data, and
renders a :class:`~sjena.scene.Scene` into any framebuffer (:meth:`Renderer.render_to`) or into a
numpy array (:meth:`Renderer.render`). Per frame it runs one depth pass per shadowed light into a
shared depth atlas, then one forward pass drawing every (mesh, material) group with a single
instanced draw call.
"""

from __future__ import annotations

import enum
import time
import weakref
from dataclasses import dataclass, field

import moderngl
import numpy as np

from ..errors import GPUError, InputError
from ..gpu.context import create_context, gpu_info
from ..gpu.resources import VERTEX_ATTRIBUTES, VERTEX_FORMAT, ResourceCache
from ..gpu.shaders import ProgramCache, enum_defines
from ..scene.model import Material, Mesh, Scene
from . import normal_mapping
from .lights import BLOCK_BYTES, MAX_LIGHTS, pack_lights
from .shadow_mapping import (
    MAX_RECEIVER_SLOPE,
    LightShadowFrame,
    ShadowFilter,
    fit_spot_frustum,
    pack_atlas,
)

FRAME_BINDING = 0
LIGHT_BINDING = 1
UNIT_SHADOW_ATLAS = 0
UNIT_COLOR_MAP = 1
UNIT_NORMAL_MAP = 2
#: Largest render target side accepted (the GPU's viewport limit is checked too).
MAX_IMAGE_SIDE = 16384


class AOV(enum.IntEnum):
    """What a frame outputs. Values become the ``OUTPUT_*`` defines of forward.frag."""

    COLOR = 0  #: lit colour, sRGB-encoded uint8 RGB
    VISIBILITY = 1  #: shadow factor of one light, 1 lit .. 0 blocked; background 0
    NORMAL = 2  #: world-space shading normal after normal mapping; background 0
    DEPTH = 3  #: linear view depth in metres; background 0

    @classmethod
    def parse(cls, value: str | AOV) -> AOV:
        if isinstance(value, AOV):
            return value
        try:
            return cls[str(value).upper()]
        except KeyError:
            names = "|".join(m.name.lower() for m in cls)
            raise InputError(f"unknown aov {value!r}: expected one of {names}") from None


@dataclass(frozen=True)
class RenderSettings:
    """Frame-wide switches (per-light shadow settings live on each light).

    Attributes:
        normal_mapping: apply materials' normal maps (off: vertex normals only).
        shadows: render and apply shadow maps (off: every light reaches everything in its cone).
        aov: what to output.
        aov_light: index of the light whose visibility the ``visibility`` AOV shows.
    """

    normal_mapping: bool = True
    shadows: bool = True
    aov: AOV = AOV.COLOR
    aov_light: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "aov", AOV.parse(self.aov))


@dataclass
class FrameStats:
    """Timings of the last frame: GPU time by timer query, CPU time spent in Python/GL calls."""

    gpu_ms: float = 0.0
    cpu_ms: float = 0.0
    draw_calls: int = 0
    shadow_maps: int = 0
    extra: dict = field(default_factory=dict)


def _check_size(size) -> tuple[int, int]:
    try:
        w, h = (int(v) for v in size)
        if (w, h) != tuple(size):
            raise ValueError
    except (TypeError, ValueError):
        raise InputError(f"size: expected (width, height) integers, got {size!r}") from None
    if not (1 <= w <= MAX_IMAGE_SIDE and 1 <= h <= MAX_IMAGE_SIDE):
        raise InputError(f"size: expected 1..{MAX_IMAGE_SIDE} per side, got {w}x{h}")
    return w, h


class _Group:
    """One instanced draw: a mesh, a material and the instances' transforms on the GPU."""

    def __init__(self, ctx: moderngl.Context, mesh: Mesh, material: Material | None):
        self.ctx = ctx
        self.mesh = mesh
        self.material = material
        self.matrices = np.zeros((0, 4, 4))
        self.buffer: moderngl.Buffer | None = None
        self.vaos: dict[int, moderngl.VertexArray] = {}

    def set_instances(self, matrices: np.ndarray) -> None:
        if self.buffer is not None and matrices.shape == self.matrices.shape and np.array_equal(
                matrices, self.matrices):
            return
        m = matrices.astype(np.float32)
        # Column-major mat4 per instance, then the normal matrix inv(M3)^T as column-major mat3,
        # whose bytes are those of inv(M3) row-major.
        world = m.transpose(0, 2, 1).reshape(-1, 16)
        normal = np.linalg.inv(matrices[:, :3, :3]).astype(np.float32).reshape(-1, 9)
        data = np.hstack([world, normal]).astype(np.float32).tobytes()
        if self.buffer is not None and self.buffer.size == len(data):
            self.buffer.write(data)
        else:
            self.release_buffers()
            self.buffer = self.ctx.buffer(data)
        self.matrices = matrices.copy()

    def vao(self, prog: moderngl.Program, mesh_gpu) -> moderngl.VertexArray:
        vao = self.vaos.get(prog.glo)
        if vao is None:
            content = [_content(prog, mesh_gpu.vbo, VERTEX_FORMAT.split(), VERTEX_ATTRIBUTES, ""),
                       _content(prog, self.buffer, ["16f", "9f"],
                                ("a_world_from_object", "a_normal_from_object"), "/i")]
            vao = self.vaos[prog.glo] = self.ctx.vertex_array(
                prog, content, index_buffer=mesh_gpu.ibo, index_element_size=4)
        return vao

    def release_buffers(self) -> None:
        for vao in self.vaos.values():
            vao.release()
        self.vaos.clear()
        if self.buffer is not None:
            self.buffer.release()
            self.buffer = None

    @property
    def count(self) -> int:
        return len(self.matrices)


def _content(prog, buffer, formats, names, suffix):
    """A vertex_array content tuple that skips (pads over) attributes the program optimised out."""
    fmt, used = [], []
    for f, name in zip(formats, names, strict=True):
        if name in prog:
            fmt.append(f)
            used.append(name)
        else:
            fmt.append(f"{int(f[:-1]) * 4}x")
    return (buffer, " ".join(fmt) + suffix, *used)


class _SceneState:
    """GPU-side state of one scene: instanced groups for the forward and shadow passes."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.forward: dict[tuple, _Group] = {}
        self.casters: dict[tuple, _Group] = {}

    def update(self, scene: Scene) -> None:
        fwd: dict[tuple, list] = {}
        cast: dict[tuple, list] = {}
        for item in scene.draw_items():
            fwd.setdefault((item.mesh, item.material), []).append(item.world_from_object)
            if item.casts_shadows:
                cast.setdefault((item.mesh,), []).append(item.world_from_object)
        self._sync(self.forward, fwd)
        self._sync(self.casters, cast)

    def _sync(self, groups: dict, wanted: dict) -> None:
        for key in [k for k in groups if k not in wanted]:
            groups.pop(key).release_buffers()
        for key, mats in wanted.items():
            g = groups.get(key)
            if g is None:
                g = groups[key] = _Group(self.ctx, key[0], key[1] if len(key) > 1 else None)
            g.set_instances(np.concatenate(mats, axis=0))

    def release(self) -> None:
        for g in [*self.forward.values(), *self.casters.values()]:
            g.release_buffers()
        self.forward.clear()
        self.casters.clear()


class Renderer:
    """Renders scenes with normal mapping and shadow mapping on one OpenGL context.

    Args:
        ctx: an existing moderngl context (a window's, say); by default a headless EGL one.
        device_index: EGL device for the headless context (see :func:`sjena.gpu.create_context`).
    """

    def __init__(self, ctx: moderngl.Context | None = None, device_index: int | None = None):
        self.ctx = ctx if ctx is not None else create_context(device_index)
        self.info = gpu_info(self.ctx)
        self.programs = ProgramCache(self.ctx)
        self.resources = ResourceCache(self.ctx)
        self.frame_ubo = self.ctx.buffer(reserve=4 * 16 * 2 + 16)
        self.light_ubo = self.ctx.buffer(reserve=BLOCK_BYTES)
        self._scenes: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._atlas: moderngl.Texture | None = None
        self._atlas_fbo: moderngl.Framebuffer | None = None
        self._targets: dict[tuple, moderngl.Framebuffer] = {}
        self._query = self.ctx.query(time=True)
        # The first non-empty measurement of a time query reads 2^32 - 1 ns (seen with moderngl
        # 5.13 on Mesa 22.3 llvmpipe); one throw-away round on a 1x1 target primes it.
        prime = self.ctx.simple_framebuffer((1, 1))
        with self._query:
            prime.use()
            prime.clear()
        _ = self._query.elapsed
        prime.release()
        self.last_stats = FrameStats()

    # ----------------------------------------------------------------------------------------
    # public API
    def render(self, scene: Scene, size=(640, 480), aov: str | AOV = "color",
               normal_mapping: bool = True, shadows: bool = True, aov_light: int = 0
               ) -> np.ndarray:
        """Render ``scene`` and read it back.

        Returns (H, W, 3) uint8 sRGB for ``color``; float32 (H, W) for ``visibility`` and
        ``depth``, (H, W, 3) for ``normal``. Row 0 is the top of the image; pixel (r, c) samples
        the camera ray through its centre (no multisampling).
        """
        settings = RenderSettings(normal_mapping, shadows, aov, aov_light)
        w, h = _check_size(size)
        fbo = self._target(w, h, settings.aov is AOV.COLOR)
        self.render_to(fbo, scene, settings)
        if settings.aov is AOV.COLOR:
            raw = fbo.read(components=3, dtype="f1", alignment=1)
            img = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 3)
        else:
            comps = 3 if settings.aov is AOV.NORMAL else 1
            raw = fbo.read(components=comps, dtype="f4")
            img = np.frombuffer(raw, dtype=np.float32).reshape(h, w, comps)
            if comps == 1:
                img = img[:, :, 0]
        return np.ascontiguousarray(img[::-1])  # GL's first row is the bottom

    def render_to(self, fbo: moderngl.Framebuffer, scene: Scene,
                  settings: RenderSettings = RenderSettings()) -> FrameStats:
        """Render into ``fbo`` (any framebuffer: offscreen, or a window's). Returns the stats."""
        t0 = time.perf_counter()
        if not isinstance(scene, Scene):
            raise InputError(f"scene: expected a sjena Scene, got {type(scene).__name__}")
        if not 0 <= settings.aov_light < max(len(scene.lights), 1):
            raise InputError(f"aov_light: scene has {len(scene.lights)} light(s), "
                             f"got index {settings.aov_light}")
        state = self._scenes.get(scene)
        if state is None:
            state = self._scenes[scene] = _SceneState(self.ctx)
            weakref.finalize(scene, state.release)
        state.update(scene)
        stats = FrameStats()
        with self._query:
            shadow_frames, atlas_side, shadow_filter = self._shadow_pass(scene, state, settings,
                                                                         stats)
            self._forward_pass(fbo, scene, state, settings, shadow_frames, atlas_side,
                               shadow_filter, stats)
        stats.cpu_ms = (time.perf_counter() - t0) * 1e3
        stats.gpu_ms = self._query.elapsed / 1e6
        self.last_stats = stats
        return stats

    def release(self) -> None:
        for state in list(self._scenes.values()):
            state.release()
        self._scenes.clear()
        for fbo in self._targets.values():
            for a in [*fbo.color_attachments, fbo.depth_attachment]:
                if a is not None:
                    a.release()
            fbo.release()
        self._targets.clear()
        self.ctx.release()

    # ----------------------------------------------------------------------------------------
    # passes
    def _shadow_pass(self, scene: Scene, state: _SceneState, settings: RenderSettings,
                     stats: FrameStats):
        shadowed = [i for i, light in enumerate(scene.lights)
                    if settings.shadows and light.casts_shadows]
        if not shadowed:
            return {}, self._ensure_atlas(pack_atlas([], 1)[0]), ShadowFilter.HARD
        limit = self.info.max_shadow_map_size
        for i in shadowed:
            size = scene.lights[i].shadow.map_size
            if size > limit:
                raise GPUError(f"lights[{i}].shadow.map_size {size} exceeds this GPU's limit "
                               f"{limit} ({self.info.renderer}): use {limit} or less")
        filters = {scene.lights[i].shadow.filter for i in shadowed}
        if len(filters) > 1:
            raise InputError("all shadowed lights must use the same shadow filter in this "
                             f"version, got {sorted(f.name.lower() for f in filters)}")
        side, tiles = pack_atlas([scene.lights[i].shadow.map_size for i in shadowed], limit)
        atlas_fbo = self._ensure_atlas(side)
        caster_points = scene.caster_corners()
        atlas_fbo.use()
        atlas_fbo.clear(depth=1.0)  # unrendered texels are "far": lit
        prog = self.programs.get("shadow_mapping/shadow_depth.vert",
                                 "shadow_mapping/shadow_depth.frag")
        ctx = self.ctx
        ctx.enable_only(moderngl.DEPTH_TEST)
        frames: dict[int, LightShadowFrame] = {}
        for i, tile in zip(shadowed, tiles, strict=True):
            light = scene.lights[i]
            sf = frames[i] = fit_spot_frustum(light, caster_points, tile)
            x, y, s = tile
            ctx.viewport = (x, y, s, s)
            ctx.polygon_offset = (light.shadow.slope_scale, light.shadow.offset_units)
            prog["u_clip_from_world"].write(sf.clip_from_world.T.astype(np.float32).tobytes())
            for group in state.casters.values():
                vao = group.vao(prog, self.resources.mesh(group.mesh))
                vao.render(moderngl.TRIANGLES, instances=group.count)
                stats.draw_calls += 1
        ctx.polygon_offset = (0.0, 0.0)
        stats.shadow_maps = len(frames)
        return frames, side, filters.pop()

    def _forward_pass(self, fbo, scene, state, settings, shadow_frames, atlas_side,
                      shadow_filter, stats) -> None:
        ctx = self.ctx
        w, h = fbo.size
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        if settings.aov is AOV.COLOR:
            bg = np.asarray(scene.background)
            bg = np.where(bg <= 0.0031308, 12.92 * bg, 1.055 * np.power(bg, 1 / 2.4) - 0.055)
            fbo.clear(*np.clip(bg, 0, 1), 1.0, depth=1.0)
        else:
            fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)

        view = scene.camera.view_from_world()
        clip = scene.camera.clip_from_view(w / h) @ view
        self.frame_ubo.write(np.concatenate([
            clip.T.reshape(-1), view.T.reshape(-1), [*scene.camera.eye, 1.0]]).astype(
                np.float32).tobytes())
        self.light_ubo.write(pack_lights(scene.lights, shadow_frames, atlas_side))
        self.frame_ubo.bind_to_uniform_block(FRAME_BINDING)
        self.light_ubo.bind_to_uniform_block(LIGHT_BINDING)
        self._atlas.use(UNIT_SHADOW_ATLAS)

        defines = {
            "MAX_LIGHTS": MAX_LIGHTS,
            "NORMAL_MAPPING": settings.normal_mapping,
            "SHADOWS": bool(shadow_frames),
            "AOV_LIGHT": settings.aov_light,
            "SHADOW_MAX_RECEIVER_SLOPE": MAX_RECEIVER_SLOPE,
            **enum_defines(ShadowFilter, "SHADOW_FILTER", shadow_filter),
            **enum_defines(AOV, "OUTPUT", settings.aov),
            **normal_mapping.SHADER_DEFINES,
        }
        prog = self.programs.get("forward/forward.vert", "forward/forward.frag", defines)
        for name, binding in (("FrameBlock", FRAME_BINDING), ("LightBlock", LIGHT_BINDING)):
            if name in prog:
                prog[name].binding = binding
        _set(prog, "u_shadow_atlas", UNIT_SHADOW_ATLAS)
        _set(prog, "u_color_map", UNIT_COLOR_MAP)
        _set(prog, "u_normal_map", UNIT_NORMAL_MAP)
        for group in state.forward.values():
            mat = group.material
            _set(prog, "u_ambient", mat.ambient)
            _set(prog, "u_diffuse", mat.diffuse)
            _set(prog, "u_specular", mat.specular)
            _set(prog, "u_shininess", mat.shininess)
            _set(prog, "u_uv_scale", mat.uv_scale)
            _set(prog, "u_has_color_map", mat.color_map is not None)
            if mat.color_map is not None:
                self.resources.texture(mat.color_map).use(UNIT_COLOR_MAP)
            normal_mapping.bind(prog, mat, self.resources, UNIT_NORMAL_MAP,
                                settings.normal_mapping)
            vao = group.vao(prog, self.resources.mesh(group.mesh))
            vao.render(moderngl.TRIANGLES, instances=group.count)
            stats.draw_calls += 1

    # ----------------------------------------------------------------------------------------
    # targets
    def _ensure_atlas(self, side: int) -> moderngl.Framebuffer:
        if self._atlas is None or self._atlas.size != (side, side):
            if self._atlas is not None:
                self._atlas_fbo.release()
                self._atlas.release()
            self._atlas = self.ctx.depth_texture((side, side))
            self._atlas.repeat_x = self._atlas.repeat_y = False
            self._atlas.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._atlas.compare_func = "<="
            self._atlas_fbo = self.ctx.framebuffer(depth_attachment=self._atlas)
        return self._atlas_fbo

    def _target(self, w: int, h: int, color: bool) -> moderngl.Framebuffer:
        key = (w, h, color)
        fbo = self._targets.get(key)
        if fbo is None:
            max_w, max_h = self.ctx.info["GL_MAX_VIEWPORT_DIMS"]
            if w > max_w or h > max_h:
                raise GPUError(f"size {w}x{h} exceeds this GPU's limit {max_w}x{max_h}")
            attachment = (self.ctx.renderbuffer((w, h), 4) if color else
                          self.ctx.renderbuffer((w, h), 4, dtype="f4"))
            fbo = self._targets[key] = self.ctx.framebuffer(
                [attachment], self.ctx.depth_renderbuffer((w, h)))
        return fbo


def _set(prog: moderngl.Program, name: str, value) -> None:
    """Set a uniform if the program kept it (the compiler drops unused ones per variant)."""
    if name in prog:
        prog[name].value = value
