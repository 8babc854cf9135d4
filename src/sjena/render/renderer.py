"""The one renderer under the library, the CLI and the viewer.

:class:`Renderer` owns a moderngl context, compiled programs and GPU copies of scene data, and
renders a :class:`~sjena.scene.Scene` into any framebuffer (:meth:`Renderer.render_to`) or into a
numpy array (:meth:`Renderer.render`). Per frame it runs one depth pass per shadowed light into a
shared depth atlas, then one forward pass drawing every (mesh, material) group with a single
instanced draw call, or (:class:`Pipeline` ``COMPUTE``) the same groups through the visibility
buffer of render/visibility_buffer.py.
"""

from __future__ import annotations

import collections
import contextlib
import dataclasses
import functools
import time
import weakref
from dataclasses import dataclass, field

import moderngl
import numpy as np

from .. import checks
from ..errors import GPUError, InputError
from ..gpu.context import create_context, gpu_info
from ..gpu.resources import (
    VERTEX_ATTRIBUTES,
    VERTEX_FORMAT,
    ReleaseQueue,
    ResourceCache,
    check_max_anisotropy,
    is_software,
)
from ..gpu.shaders import ProgramCache, enum_defines
from ..limits import MAX_LIGHTS, MAX_SHADOW_VIEWS
from ..scene.model import (
    Camera,
    Light,
    Material,
    Mesh,
    Node,
    Scene,
    box_corners,
    geometry_version,
    instance_matrices,
    item_corners,
    moves_since,
    world_boxes,
)
from ..scene.settings import AOV, Pipeline, RenderSettings
from ..scene.shadow_settings import ShadowFilter
from . import normal_mapping, visibility_buffer
from .cascades import cascade_views
from .culling import boxes_outside, frustum_planes
from .lights import (
    LIGHT_BLOCK_BYTES,
    SHADOW_BLOCK_BYTES,
    LightType,
    light_type,
    pack_lights,
    pack_views,
    static_defines,
    static_info,
)
from .shadow_mapping import (
    MAX_RECEIVER_SLOPE,
    ShadowView,
    pack_atlas,
    point_views,
    spot_views,
    tiles_needed,
)

_DEFAULT_SETTINGS = RenderSettings()
FRAME_BINDING = 0
LIGHT_BINDING = 1
SHADOW_BINDING = 2
UNIT_SHADOW_ATLAS = 0
UNIT_COLOR_MAP = 1
UNIT_NORMAL_MAP = 2
UNIT_SHADOW_DEPTH = 3
UNIT_MOMENT_ATLAS = 4
QUERIES_IN_FLIGHT = 4
#: Forward-program variants kept compiled (least recently used beyond this are released).
#: A frame needs one per kind of material (few: kinds differ by map flags, not by textures), so
#: 32 leaves room for several settings; the soak benchmark (hundreds of variants) measured RSS
#: flat after its first 1,000 frames with 32 (-0.7 %) and still growing with 64 (+10.6 % by
#: frame 10,000, the cache not yet full): llvmpipe keeps each program's machine code in host
#: memory.
DEFAULT_PROGRAM_CACHE_SIZE = 32
GL_DEPTH_CLAMP = 0x864F

#: Constants of the shadow shaders, kept here so that no number hides in GLSL.
SHADER_CONSTANTS = {
    # Interleaved gradient noise (Jimenez 2014): the two dot weights and the outer scale.
    "IGN_MAGIC": "vec3(0.06711056, 0.00583715, 52.9829189)",
    "GOLDEN_ANGLE": 2.399963229728653,  # pi (3 - sqrt 5): Vogel's spiral step, radians
    "TWO_PI": 6.283185307179586,
    # EVSM variance floor in linear-depth units (squared): keeps the Chebyshev bound from
    # flickering on flat receivers where the filtered variance rounds to 0.
    "EVSM_MIN_VARIANCE": 1e-7,
}
#: ``Pipeline.AUTO`` picks the compute pipeline on a hardware GPU with OpenGL 4.5, for the
#: renderer's own targets (render, render_many), when the scene draws at least this many
#: instances; else the raster one.
#: Measured on the H100 at 1920x1080 (2026-12-15, docs/performance.md): 1k, 10k, 100k and 1M
#: instanced cubes under a spot light ran at 1662 / 1804 / 1588 / 943 fps with the compute
#: pipeline against 623 / 539 / 110 / 12.5 with the raster one. With a few objects the raster
#: one read back more images a second (`shadows` 2279 against 1532 at 640x480, 424 against 377
#: at 1920x1080: the compute pass's dispatches cost about 0.2 ms more CPU a frame), though the
#: compute camera pass took less GPU time (0.24 against 0.99 ms at 1920x1080). On llvmpipe the
#: raster pipeline is faster everywhere (7.5x on `shadows` at 640x480).
AUTO_COMPUTE_INSTANCES = 1000


@dataclass
class FrameStats:
    """One frame's figures. ``cpu_ms``: time spent in Python and GL calls; ``gpu_ms``: GPU time
    by timer query, read when first asked for (asking waits for that frame's GPU work, so
    pipelined rendering reads it a few frames late); ``shadow_maps``: maps in use, of which
    ``shadow_maps_rendered`` were re-rendered this frame (the rest were unchanged), over
    ``shadow_texels_rendered`` texels (a map that only a moved caster changed is redrawn within
    the caster's footprint, before and after the move);
    ``culled``: instanced draws skipped because the group's world box lies outside the camera's
    frustum (forward pass) or a shadow view's (depth pass); ``pipeline``: the camera pass's
    pipeline (what Pipeline.AUTO chose)."""

    cpu_ms: float = 0.0
    draw_calls: int = 0
    culled: int = 0
    shadow_maps: int = 0
    shadow_maps_rendered: int = 0
    shadow_texels_rendered: int = 0
    pipeline: Pipeline = Pipeline.RASTER
    extra: dict = field(default_factory=dict)
    _query: object = field(default=None, repr=False)
    _gpu_ms: float | None = field(default=None, repr=False)

    @property
    def gpu_ms(self) -> float:
        if self._gpu_ms is None:
            self._gpu_ms = self._query.elapsed / 1e6 if self._query is not None else float("nan")
            self._query = None
        return self._gpu_ms

    def resolve(self) -> None:
        """Read the GPU time now (before its query object is reused)."""
        _ = self.gpu_ms


#: Per-instance attributes: transforms, and for the forward pass the material's values (so that
#: objects differing only in colour share one draw). Formats and names, in buffer order.
_INSTANCE_FORMAT = (("16f", "a_world_from_object"),)
_MATERIAL_FORMAT = (("4f", "a_ambient_shininess"), ("3f", "a_diffuse"), ("3f", "a_specular"),
                    ("2f", "a_uv_scale"))


def material_row(material: Material) -> np.ndarray:
    """A material's per-instance values in _MATERIAL_FORMAT order (12 floats)."""
    return np.array([*material.ambient, material.shininess, *material.diffuse,
                     *material.specular, *material.uv_scale], dtype=np.float32)


def batch_key(material: Material) -> tuple:
    """What of a material one instanced draw must share: its maps and their settings. The rest
    (colours, shininess, uv scale) travels per instance."""
    m = material
    return (m.color_map, m.normal_map, m.normal_map_strength, m.normal_map_convention,
            m.normal_map_space, m.normal_map_encoding, m.specular_aa, m.parallax,
            _hashable(m.color_map_transform), _hashable(m.normal_map_transform))


class _Group:
    """One instanced draw: a mesh, a kind of material (``material``: the first of the group's
    materials, whose maps and map settings every one shares) and the instances' transforms and
    material values on the GPU. Caster groups (``material`` None) hold transforms only."""

    def __init__(self, ctx: moderngl.Context, mesh: Mesh, material: Material | None,
                 mirrored: bool = False):
        self.ctx = ctx
        self.mesh = mesh
        self.material = material
        self.mirrored = mirrored
        self.matrices = np.zeros((0, 4, 4))
        self.materials = np.zeros((0, 12), dtype=np.float32)
        # World boxes of each instance and their union: frustum culling is per group (one draw).
        self.lo_ws = self.hi_ws = np.zeros((0, 3))
        self.bounds_lo_ws = self.bounds_hi_ws = np.zeros(3)
        self.slot = 0  # the group's row in its _SceneState's bounds arrays
        self.buffer: moderngl.Buffer | None = None
        self.vaos: dict[int, moderngl.VertexArray] = {}
        self._defines: dict[bool, tuple] = {}
        #: (frame variant) -> (program, the renderer's program-cache key): the per-frame lookup
        #: without rebuilding or hashing the whole variant key per draw.
        self.programs: dict[tuple, tuple] = {}
        self.kind: tuple | None = None  # batch_key of the materials drawn (forward groups)

    def defines(self, maps_on: bool) -> tuple:
        """The group's MATERIAL_* defines (its program variant), computed once per setting of
        RenderSettings.normal_mapping."""
        d = self._defines.get(maps_on)
        if d is None:
            d = self._defines[maps_on] = normal_mapping.material_defines(self.material, maps_on)
        return d

    def _rows(self, matrices: np.ndarray, materials: np.ndarray) -> bytes:
        """The buffer bytes of instances: a column-major mat4 each, then (forward groups) the
        material's values. The vertex stage derives the normal matrix from the mat4."""
        columns = [matrices.astype(np.float32).transpose(0, 2, 1).reshape(-1, 16)]
        if self.material is not None:
            columns.append(materials)
        return np.hstack(columns).astype(np.float32).tobytes()

    @property
    def row_bytes(self) -> int:
        return 4 * (16 + (12 if self.material is not None else 0))

    def set_instances(self, matrices: np.ndarray, materials: np.ndarray | None = None) -> None:
        materials = self.materials if materials is None else materials
        if self.buffer is not None and matrices.shape == self.matrices.shape and np.array_equal(
                matrices, self.matrices) and np.array_equal(materials, self.materials):
            return
        data = self._rows(matrices, materials)
        if self.buffer is not None and self.buffer.size == len(data):
            self.buffer.write(data)
        else:
            self.release_buffers()
            self.buffer = self.ctx.buffer(data)
        self.matrices = matrices.copy()
        self.materials = materials.copy()
        self.lo_ws, self.hi_ws = world_boxes(self.mesh, self.matrices)
        self.update_bounds()

    def write_rows(self, start: int, matrices: np.ndarray) -> None:
        """New transforms for instances ``start ..`` (their material values unchanged): only
        their bytes are sent, by a partial buffer write. Call :meth:`update_bounds` after."""
        end = start + len(matrices)
        self.matrices[start:end] = matrices
        self.buffer.write(self._rows(matrices, self.materials[start:end]),
                          offset=start * self.row_bytes)
        self.lo_ws[start:end], self.hi_ws[start:end] = world_boxes(self.mesh, matrices)

    def update_bounds(self) -> None:
        self.bounds_lo_ws = self.lo_ws.min(axis=0)
        self.bounds_hi_ws = self.hi_ws.max(axis=0)

    def vao(self, prog: moderngl.Program, mesh_gpu) -> moderngl.VertexArray:
        vao = self.vaos.get(prog.glo)
        if vao is None:
            layout = _INSTANCE_FORMAT + (_MATERIAL_FORMAT if self.material is not None else ())
            content = [_content(prog, mesh_gpu.vbo, VERTEX_FORMAT.split(), VERTEX_ATTRIBUTES, ""),
                       _content(prog, self.buffer, [f for f, _ in layout],
                                tuple(n for _, n in layout), "/i")]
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


class _ItemSlots:
    """Where one draw item's instances live after a full resync: its rows in forward groups
    (one part per winding, with the instance indices that went there), its rows in its caster
    group, and its points in the state's caster corners."""

    __slots__ = ("caster", "corners", "count", "forward", "mesh", "mirrored")

    def __init__(self, mesh: Mesh, count: int, mirrored: np.ndarray):
        self.mesh = mesh
        self.count = count
        self.mirrored = mirrored
        self.forward: list[tuple[_Group, int, np.ndarray]] = []  # (group, first row, indices)
        self.caster: tuple[_Group, int] | None = None  # (group, first row)
        self.corners: tuple[int, int] | None = None  # rows of caster_corners


#: Incremental caster moves a state remembers for its shadow maps; a light whose maps are older
#: than the oldest re-renders them all.
CASTER_MOVES_KEPT = 64


class _SceneState:
    """GPU-side state of one scene: instanced groups for the forward and shadow passes, kept in
    step with the scene graph (:func:`sjena.scene.model.geometry_version`). When every change
    since the last sync was a node moved (:func:`sjena.scene.model.moves_since`), only the moved
    subtrees' rows are rewritten; anything else rebuilds all of it."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self.forward: dict[tuple, _Group] = {}
        self.casters: dict[tuple, _Group] = {}
        self.version = -1
        self.caster_corners = np.zeros((0, 3))
        #: light index -> (what its maps were made from, its views, caster_epoch when drawn)
        self.shadow_keys: dict[int, tuple] = {}
        self.caster_epoch = 0  # moves on every change of a caster's transforms
        #: (epoch, lo, hi): world boxes, before and after, of the casters moved at that epoch
        self.caster_moves: collections.deque = collections.deque()
        self.moves_from = 0  # every caster change after this epoch is in caster_moves
        self.bounds_epoch = 0  # moves whenever a group's world box may have changed
        self.full_resyncs = 0  # how often update() rebuilt everything (the tests count them)
        self.rows_rewritten = 0  # instance rows rewritten by incremental updates, in all
        # The pre-order node tree of the last full resync, each position's world_from_local,
        # where each node appears, and the item slots by position.
        self._nodes: list[Node] = []
        self._parents: list[int] = []
        self._ends: list[int] = []
        self._worlds: list[np.ndarray] = []
        self._positions: dict[Node, list[int]] = {}
        self._items: dict[int, _ItemSlots] = {}
        self._forward_bounds = self._caster_bounds = (np.zeros((0, 3)), np.zeros((0, 3)))
        self._visible: tuple | None = None  # (camera key, bounds epoch, groups drawn)

    def update(self, scene: Scene) -> bool:
        """Bring the state up to date with the scene graph; True if anything changed."""
        version = geometry_version()
        if version == self.version:
            return False
        moved = moves_since(self.version) if self.version >= 0 else None
        if moved is None or not self._move(moved):
            self._resync(scene)
        self.version = version
        return True

    def _move(self, moved: list[Node]) -> bool:
        """Rewrite the rows of the moved nodes' subtrees. False, with nothing changed, when that
        cannot do: an item's instance count or a winding (mirrored or not) changed."""
        positions = sorted({p for node in moved for p in self._positions.get(node, ())})
        # Phase 1: every new world matrix and item transform, checked before anything changes.
        worlds: dict[int, np.ndarray] = {}
        changes: list[tuple[_ItemSlots, np.ndarray]] = []
        done_to = -1
        for p in positions:
            if p < done_to:
                continue  # inside a subtree already redone
            done_to = self._ends[p]
            for q in range(p, done_to):
                parent = self._parents[q]
                # A subtree's root keeps its parent's old world; the rest take the new ones.
                parent_world = (worlds[parent] if parent >= p else
                                self._worlds[parent] if parent >= 0 else np.eye(4))
                node = self._nodes[q]
                worlds[q] = parent_world @ node.transform
                slots = self._items.get(q)
                if slots is None:
                    continue
                m = instance_matrices(node, worlds[q])
                if len(m) != slots.count or not np.array_equal(
                        np.linalg.det(m[:, :3, :3]) < 0, slots.mirrored):
                    return False  # other group sizes or another winding: regroup
                changes.append((slots, m))
        # Phase 2: write them.
        for q, w in worlds.items():
            self._worlds[q] = w
        touched: dict[_Group, None] = {}
        moved_lo, moved_hi = [], []
        for slots, m in changes:
            for group, start, sel in slots.forward:
                group.write_rows(start, m[sel])
                touched[group] = None
            if slots.caster is not None:
                group, start = slots.caster
                end = start + slots.count
                moved_lo.append(group.lo_ws[start:end].min(axis=0))  # where it was
                moved_hi.append(group.hi_ws[start:end].max(axis=0))
                group.write_rows(start, m)
                moved_lo.append(group.lo_ws[start:end].min(axis=0))  # where it is
                moved_hi.append(group.hi_ws[start:end].max(axis=0))
                touched[group] = None
                c0, c1 = slots.corners
                self.caster_corners[c0:c1] = item_corners(slots.mesh, m)
            self.rows_rewritten += slots.count * (1 + (slots.caster is not None))
        for group in touched:
            group.update_bounds()
            lo, hi = self._caster_bounds if group.material is None else self._forward_bounds
            lo[group.slot], hi[group.slot] = group.bounds_lo_ws, group.bounds_hi_ws
        if touched:
            self.bounds_epoch += 1
        if moved_lo:
            self.caster_epoch += 1
            self.caster_moves.append((self.caster_epoch, np.array(moved_lo), np.array(moved_hi)))
            if len(self.caster_moves) > CASTER_MOVES_KEPT:
                self.moves_from = self.caster_moves.popleft()[0]
        return True

    def _resync(self, scene: Scene) -> None:
        """Rebuild everything from the scene graph: items, groups, slots, caster bounds."""
        self.full_resyncs += 1
        nodes, parents, ends, worlds = scene.preorder()
        fwd: dict[tuple, list] = {}
        cast: dict[tuple, list] = {}
        first_material: dict[tuple, Material] = {}
        kinds: dict[tuple, tuple] = {}
        mesh_rank: dict[int, int] = {}  # meshes in order of first appearance
        items: dict[int, _ItemSlots] = {}
        corners = [np.zeros((0, 3))]
        n_corners = 0
        for q, node in enumerate(nodes):
            if node.mesh is None:
                continue
            m = instance_matrices(node, worlds[q])
            # Mirroring transforms reverse the winding: they are drawn as their own group with
            # clockwise front faces, so that culling keeps their outside.
            mirrored = np.linalg.det(m[:, :3, :3]) < 0
            slots = items[q] = _ItemSlots(node.mesh, len(m), mirrored)
            mesh_rank.setdefault(id(node.mesh), len(mesh_rank))
            kind = batch_key(node.material)
            kind = kinds.setdefault(kind, kind)  # one object per kind: groups compare by `is`
            first_material.setdefault(kind, node.material)
            row = material_row(node.material)
            for flag in (False, True):
                sel = np.flatnonzero(mirrored == flag)
                if len(sel):
                    fwd.setdefault((node.mesh, kind, flag), []).append(
                        (m[sel], np.broadcast_to(row, (len(sel), len(row))), slots, sel))
            if node.casts_shadows:
                cast.setdefault((node.mesh, None, False), []).append((m, None, slots, None))
                c = item_corners(node.mesh, m)
                slots.corners = (n_corners, n_corners + len(c))
                corners.append(c)
                n_corners += len(c)
        # Draws sorted by program variant, then kind of material (consecutive draws share
        # textures), then mesh; ties in the order of first appearance in the scene, never by
        # object address: coplanar surfaces (a box standing on the ground) resolve their equal
        # depths by draw order, so an order that changed from process to process changed
        # pixels (batch jobs split over workers must render byte-identical files).
        order = {kind: (normal_mapping.material_defines(mat, True), k)
                 for k, (kind, mat) in enumerate(first_material.items())}
        self._sync(self.forward, dict(sorted(fwd.items(), key=lambda kv: (
            order[kv[0][1]], kv[0][2], mesh_rank[id(kv[0][0])]))), first_material)
        self._sync(self.casters, cast, {})
        self.caster_corners = np.concatenate(corners)
        self._nodes, self._parents, self._ends, self._worlds = nodes, parents, ends, worlds
        self._positions = {}
        for q, node in enumerate(nodes):
            self._positions.setdefault(node, []).append(q)
        self._items = items
        self._forward_bounds = _stacked_bounds(self.forward)
        self._caster_bounds = _stacked_bounds(self.casters)
        self.bounds_epoch += 1
        self.shadow_keys.clear()
        self.caster_epoch += 1
        self.caster_moves.clear()
        self.moves_from = self.caster_epoch

    def _sync(self, groups: dict, wanted: dict, materials: dict) -> None:
        for key in [k for k in groups if k not in wanted]:
            groups.pop(key).release_buffers()
        for slot, (key, parts) in enumerate(wanted.items()):
            g = groups.get(key)
            if g is None:
                g = groups[key] = _Group(self.ctx, key[0], materials.get(key[1]), key[2])
                g.kind = key[1]
            g.slot = slot
            matrices = np.concatenate([p[0] for p in parts], axis=0)
            rows = None if g.material is None else np.concatenate([p[1] for p in parts], axis=0)
            g.set_instances(matrices, rows)
            start = 0
            for part_matrices, _, slots, sel in parts:
                if sel is None:
                    slots.caster = (g, start)
                else:
                    slots.forward.append((g, start, sel))
                start += len(part_matrices)
        ordered = {k: groups[k] for k in wanted}
        groups.clear()
        groups.update(ordered)

    def visible_forward(self, camera_key: tuple, clip_from_world) -> list[_Group]:
        """The forward groups whose world box meets the camera's frustum (``clip_from_world``:
        a function giving its matrix, called only when the answer is not cached)."""
        cached = self._visible
        if cached is not None and cached[0] == camera_key and cached[1] == self.bounds_epoch:
            return cached[2]
        outside = boxes_outside(frustum_planes(clip_from_world()), *self._forward_bounds)
        drawn = [g for g, out in zip(self.forward.values(), outside, strict=True) if not out]
        self._visible = (camera_key, self.bounds_epoch, drawn)
        return drawn

    def visible_casters(self, view: ShadowView) -> list[_Group]:
        """The caster groups whose world box meets a shadow view's frustum; for orthographic
        (cascade) views, which draw with depth clamping, the near plane is not a bound."""
        planes = frustum_planes(view.clip_from_world, near=not view.ortho)
        outside = boxes_outside(planes, *self._caster_bounds)
        return [g for g, out in zip(self.casters.values(), outside, strict=True) if not out]

    def stale_views(self, light: int, key: tuple, views: list[ShadowView]
                    ) -> list[tuple[int, tuple[int, int, int, int] | None]]:
        """Which of a light's views must be redrawn, and where: all of them, whole, unless its
        stored maps were made from the same key; then those whose view changed (spot and point
        views are fitted to the casters' bounds), whole, and those whose frustum holds the box
        of a caster that moved since (before or after the move), within the texels those boxes
        cover (:func:`_moved_texels`; None: the whole tile)."""
        cached = self.shadow_keys.get(light)
        if cached is None or cached[0] != key or cached[2] < self.moves_from:
            return [(k, None) for k in range(len(views))]
        _, old_views, epoch = cached
        moves = [mv for mv in self.caster_moves if mv[0] > epoch]
        if not moves:
            return []
        lo = np.concatenate([mv[1] for mv in moves])
        hi = np.concatenate([mv[2] for mv in moves])
        redraw = []
        for k, (v, old) in enumerate(zip(views, old_views, strict=True)):
            if not _same_view(v, old):
                redraw.append((k, None))
                continue
            inside = ~boxes_outside(frustum_planes(v.clip_from_world, near=not v.ortho), lo, hi)
            if inside.any():
                redraw.append((k, _moved_texels(v, lo[inside], hi[inside])))
        return redraw

    def release(self) -> None:
        for g in [*self.forward.values(), *self.casters.values()]:
            g.release_buffers()
        self.forward.clear()
        self.casters.clear()


def _stacked_bounds(groups: dict) -> tuple[np.ndarray, np.ndarray]:
    """The groups' world boxes as two (G, 3) arrays in draw order (one culling test per frame)."""
    gs = list(groups.values())
    return (np.array([g.bounds_lo_ws for g in gs]).reshape(-1, 3),
            np.array([g.bounds_hi_ws for g in gs]).reshape(-1, 3))


def _moved_texels(view: ShadowView, lo: np.ndarray, hi: np.ndarray
                  ) -> tuple[int, int, int, int] | None:
    """The atlas rectangle (x, y, width, height) of ``view``'s tile that world boxes ``lo``/``hi``
    can cover, or None for the whole tile. A texel's stored depth changes only where a moved
    caster covers it, before or after the move, and a box projects inside the hull of its
    projected corners while every corner lies in front of the light (w > 0: perspective keeps
    segments straight there); one texel of margin on each side covers the rasteriser's
    texel-centre rule. Orthographic (cascade) views clamp depth, not xy: the same holds."""
    corners = box_corners(lo, hi)
    clip = corners @ view.clip_from_world[:, :3].T + view.clip_from_world[:, 3]
    w = clip[:, 3]
    if (w <= 1e-9).any():
        return None  # a box reaches behind the light: its projection is unbounded
    x, y, size = view.tile
    uv = (clip[:, :2] / w[:, None] * 0.5 + 0.5) * size
    u0, v0 = np.clip(np.floor(uv.min(axis=0)) - 1, 0, size).astype(int)
    u1, v1 = np.clip(np.ceil(uv.max(axis=0)) + 1, 0, size).astype(int)
    if u0 == 0 and v0 == 0 and u1 == size and v1 == size:
        return None
    return int(x + u0), int(y + v0), int(u1 - u0), int(v1 - v0)


def _same_view(a: ShadowView, b: ShadowView) -> bool:
    return (a.tile == b.tile and a.ortho == b.ortho and a.near == b.near and a.far == b.far
            and np.array_equal(a.view_from_world, b.view_from_world)
            and np.array_equal(a.clip_from_view, b.clip_from_view))


class Renderer:
    """Renders scenes with normal mapping and shadow mapping on one OpenGL context.

    Args:
        ctx: an existing moderngl context (a window's, say); by default a headless EGL one.
        device_index: EGL device for the headless context (see :func:`sjena.gpu.create_context`).
        max_anisotropy: cap on textures' anisotropic filtering, 1..16; default the driver's
            limit on a GPU and 1 on a software rasteriser (llvmpipe), where it is very slow.
        program_cache_size: forward-program variants kept compiled, >= 1. A variant is built
            per kind of material, set of light types/filters/tap counts and AOV (so that the
            shader runs no code a surface does not need); beyond this many, the least recently
            used is released and rebuilt when needed again, so memory stays bounded however
            many settings are tried (the viewer's panel, the soak benchmark).
    """

    def __init__(self, ctx: moderngl.Context | None = None, device_index: int | None = None,
                 max_anisotropy: float | None = None,
                 program_cache_size: int = DEFAULT_PROGRAM_CACHE_SIZE):
        # Every argument is checked before the context exists: a bad one creates nothing.
        if ctx is not None and not isinstance(ctx, moderngl.Context):
            raise InputError(f"ctx: expected a moderngl.Context or None, got "
                             f"{type(ctx).__name__}")
        self._program_cache_size = checks.integer("program_cache_size", program_cache_size, lo=1)
        self._max_anisotropy = check_max_anisotropy(max_anisotropy)
        # A context it created is made current around every call, so that several renderers
        # (several contexts) in one process never draw with each other's objects; a context
        # handed in (a window's) is the caller's to make current.
        self._owns_ctx = ctx is None
        self._released = False
        self._graveyard = ReleaseQueue()
        self.ctx = ctx if ctx is not None else create_context(device_index)
        with self._current():
            self._setup()

    def _current(self):
        """Make this renderer's own context current (for a ``with`` block) and free what died
        since the last call. Only made current, never released after: glcontext's exit does not
        restore an outer block's context, so nested blocks would leave none current."""
        if self._released:
            raise GPUError("this Renderer was released; create a new one")
        if self._owns_ctx:
            self.ctx.mglo.__enter__()
        self._graveyard.flush()
        return contextlib.nullcontext()

    def _setup(self) -> None:
        self.info = gpu_info(self.ctx)
        self.programs = ProgramCache(self.ctx)
        self.resources = ResourceCache(self.ctx, self._graveyard, self._max_anisotropy)
        self.frame_ubo = self.ctx.buffer(reserve=4 * 16 * 2 + 16 * 2)
        self.light_ubo = self.ctx.buffer(reserve=LIGHT_BLOCK_BYTES)
        self.shadow_ubo = self.ctx.buffer(reserve=SHADOW_BLOCK_BYTES)
        self._scenes: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
        self._atlas: moderngl.Texture | None = None
        self._atlas_fbo: moderngl.Framebuffer | None = None
        self._depth_sampler: moderngl.Sampler | None = None
        self._moments: tuple | None = None  # (atlas, scratch, fbo, scratch fbo, sampler)
        self._targets: dict[tuple, moderngl.Framebuffer] = {}
        self._compute_capable = (self.ctx.version_code >= visibility_buffer.MIN_GL_VERSION
                                 and not is_software(self.ctx))
        self._auto_settings: dict[tuple, RenderSettings] = {}
        self._own_targets: weakref.WeakSet = weakref.WeakSet()  # what _target made
        # A ring of timer queries: a frame's GPU time is read a few frames later, when it is
        # ready, so that timing does not stall the pipeline.
        self._queries = [self.ctx.query(time=True) for _ in range(QUERIES_IN_FLIGHT)]
        self._query_owner: list[FrameStats | None] = [None] * QUERIES_IN_FLIGHT
        self._frame = 0
        # The first non-empty measurement of a time query reads 2^32 - 1 ns (seen with moderngl
        # 5.13 on Mesa 22.3 llvmpipe); one throw-away round on a 1x1 target primes each.
        prime = self.ctx.simple_framebuffer((1, 1))
        for q in self._queries:
            with q:
                prime.use()
                prime.clear()
            _ = q.elapsed
        prime.release()
        self._forward_programs: collections.OrderedDict[tuple, moderngl.Program] = \
            collections.OrderedDict()
        self._bound_kind: dict[int, tuple] = {}  # program glo -> kind of material last bound
        self._frame_key: tuple | None = None  # what the frame block holds
        self._frame_clip: np.ndarray | None = None  # its clip_from_world (culling reuses it)
        self._plan: tuple | None = None  # (state, key, result) of the last shadow-view plan
        self._fullscreen_vaos: dict[int, moderngl.VertexArray] = {}
        self._vis: visibility_buffer.VisibilityBuffer | None = None  # made on first use
        self.last_stats = FrameStats()
        self.last_views: list[ShadowView] = []
        self._light_views: dict[int, list[ShadowView]] = {}
        self._atlas_owner: _SceneState | None = None

    # ----------------------------------------------------------------------------------------
    # public API
    def render(self, scene: Scene, size=(640, 480), aov: str | AOV = "color",
               normal_mapping: bool = True, shadows: bool = True, aov_light: int = 0,
               pipeline: str | Pipeline = Pipeline.AUTO) -> np.ndarray:
        """Render ``scene`` and read it back.

        Returns (H, W, 3) uint8 sRGB for ``color``; float32 (H, W) for ``visibility``,
        ``depth`` and ``cascade``, (H, W, 3) for ``normal``. Row 0 is the top of the image;
        pixel (r, c) samples the camera ray through its centre (no multisampling).
        ``pipeline``: see :class:`Pipeline`.
        """
        settings = RenderSettings(normal_mapping, shadows, aov, aov_light, pipeline)
        w, h = checks.image_size(size)
        with self._current():
            fbo = self._target(w, h, settings.aov is AOV.COLOR)
            self.render_to(fbo, scene, settings)
            return self._read(fbo, settings.aov)

    def _read(self, fbo: moderngl.Framebuffer, aov: AOV) -> np.ndarray:
        w, h = fbo.size
        if aov is AOV.COLOR:
            raw = fbo.read(components=3, dtype="f1", alignment=1)
            img = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 3)
        else:
            comps = 3 if aov in (AOV.NORMAL, AOV.TANGENT) else 1
            raw = fbo.read(components=comps, dtype="f4")
            img = np.frombuffer(raw, dtype=np.float32).reshape(h, w, comps)
            if comps == 1:
                img = img[:, :, 0]
        return np.ascontiguousarray(img[::-1])  # GL's first row is the bottom

    def shadow_maps(self, scene: Scene, light: int = 0) -> list[np.ndarray]:
        """The depth maps of light ``light`` as the last frame of ``scene`` rendered them, one per
        view (1 spot, 6 cube faces, 1 per cascade), as float32 linear depth normalised to [0, 1]
        over each view's depth range (1 = nothing). Row 0 is the top of each map."""
        _check_scene(scene)
        # Checked here, not by render below: its error would name render's aov_light.
        if isinstance(light, (bool, np.bool_)) or not isinstance(light, (int, np.integer)):
            raise InputError(f"light: expected a light index (an integer), got {light!r}")
        if not 0 <= light < len(scene.lights):
            raise InputError(f"light: scene {scene.name!r} has {len(scene.lights)} light(s), "
                             f"got index {light}")
        light = int(light)
        # The smallest frame (its cascades are fitted to its aspect); K's own size for a
        # camera with intrinsics, which takes no other aspect.
        size = getattr(scene.camera, "intrinsics_size", None) or (1, 1)
        self.render(scene, size, aov="depth", aov_light=light)
        views = self._light_views.get(light, [])
        if not views:
            raise InputError(f"light {light} of scene {scene.name!r} has no shadow map (it casts "
                             "no shadows, or shadows are off)")
        with self._current():
            depth = np.frombuffer(self._atlas.read(), dtype=np.float32).reshape(
                self._atlas.height, self._atlas.width)
        out = []
        for v in views:
            x, y, s = v.tile
            z = depth[y:y + s, x:x + s].astype(np.float64)
            lin = z if v.ortho else (v.near * v.far / (v.far - z * (v.far - v.near)) - v.near) / (
                v.far - v.near)
            out.append(np.ascontiguousarray(np.clip(lin, 0, 1)[::-1], dtype=np.float32))
        return out

    def render_to(self, fbo: moderngl.Framebuffer, scene: Scene,
                  settings: RenderSettings = _DEFAULT_SETTINGS) -> FrameStats:
        """Render into ``fbo`` (any framebuffer: offscreen, or a window's). Returns the stats.

        An offscreen framebuffer needs a depth attachment (the raster pipeline depth-tests)."""
        _check_settings(settings)
        if not isinstance(fbo, moderngl.Framebuffer):
            raise InputError(f"fbo: expected a moderngl.Framebuffer, got {type(fbo).__name__}")
        # Framebuffers made by ctx.framebuffer list their attachments; a window's, found by
        # ctx.screen or detect_framebuffer, lists none (None) and brings its own depth buffer.
        # Without one every surface would be drawn, the last in draw order on top.
        if fbo.depth_attachment is None and fbo.color_attachments is not None and \
                settings.pipeline is not Pipeline.COMPUTE and settings.aov is not AOV.SHADOW_MAP:
            raise InputError("fbo: has no depth attachment; the forward pass depth-tests (add "
                             "ctx.depth_renderbuffer(size))")
        w, h = fbo.size
        if w < 1 or h < 1:  # a headless context's framebuffer 0, say: no pixels to draw
            raise InputError(f"fbo: expected a framebuffer of at least 1x1 pixels, got {w}x{h}")
        with self._current():
            return self._render_to(fbo, scene, settings)

    def _render_to(self, fbo: moderngl.Framebuffer, scene: Scene, settings: RenderSettings
                   ) -> FrameStats:
        t0 = time.perf_counter()
        _check_scene(scene, settings)
        if not isinstance(scene.camera, Camera):
            raise InputError(f"{scene.name}.camera: expected a sjena Camera, got "
                             f"{type(scene.camera).__name__}")
        scene.camera.check_size(fbo.size)  # a camera with intrinsics: frames of K's aspect
        state = self._scenes.get(scene)
        if state is None:
            state = self._scenes[scene] = _SceneState(self.ctx)
            weakref.finalize(scene, self._graveyard.put, state)
        state.update(scene)
        if settings.pipeline is Pipeline.AUTO:
            settings = self._auto(settings, fbo, state)
        slot = self._frame % QUERIES_IN_FLIGHT
        self._frame += 1
        if self._query_owner[slot] is not None:
            self._query_owner[slot].resolve()  # read before the query is reused
        stats = FrameStats(pipeline=settings.pipeline, _query=self._queries[slot])
        self._query_owner[slot] = stats
        w, h = fbo.size
        # The camera's field values, once per frame: the cascades' plan, the frame block and the
        # culling result are each reused while they stay the same.
        camera_key = _value_key(scene.camera)
        with self._queries[slot]:
            static = self._shadow_pass(scene, state, settings, w / h, camera_key, stats)
            if settings.aov is AOV.SHADOW_MAP:
                self._show_maps(fbo, settings.aov_light)
            else:
                self._forward_pass(fbo, scene, state, settings, static, camera_key, stats)
        stats.cpu_ms = (time.perf_counter() - t0) * 1e3
        self.last_stats = stats
        return stats

    def render_many(self, scene: Scene, cameras, size=(640, 480), aov: str | AOV = "color",
                    normal_mapping: bool = True, shadows: bool = True, aov_light: int = 0,
                    pipeline: str | Pipeline = Pipeline.AUTO):
        """Render ``scene`` from each camera in turn, yielding arrays as :meth:`render` returns
        them, in order. Frames are pipelined: frame n is read back (asynchronously, into one of
        two pixel buffers) while frame n + 1 renders, so the GPU never waits for Python. Shadow
        maps of lights that did not change are rendered once.

        The arguments are checked here, when called; each camera when its turn comes (they
        may come from a generator). The scene's own camera is put back after the last frame,
        or when the frames are abandoned early."""
        settings = RenderSettings(normal_mapping, shadows, aov, aov_light, pipeline)
        w, h = checks.image_size(size)
        _check_scene(scene, settings)
        try:
            cameras = iter(cameras)
        except TypeError:
            raise InputError(f"cameras: expected an iterable of sjena Cameras, got "
                             f"{type(cameras).__name__}") from None
        with self._current():
            fbo = self._target(w, h, settings.aov is AOV.COLOR)
        return self._frames(scene, cameras, fbo, settings)

    def _frames(self, scene: Scene, cameras, fbo: moderngl.Framebuffer,
                settings: RenderSettings):
        """render_many's frames, as a generator: nothing is made on the GPU before the first
        one is asked for, so a generator never started leaves nothing behind."""
        w, h = fbo.size
        color = settings.aov is AOV.COLOR
        comps = 3 if color or settings.aov in (AOV.NORMAL, AOV.TANGENT) else 1
        dtype, itemsize = ("f1", 1) if color else ("f4", 4)
        nbytes = w * h * comps * itemsize
        with self._current():
            # moderngl's DYNAMIC_DRAW usage: GL_STREAM_READ buffers (made through EGL) measured
            # no faster on the H100 (benchmarks/gpu_probe.py, docs/performance.md).
            pbos = [self.ctx.buffer(reserve=nbytes, dynamic=True) for _ in range(2)]
        original = scene.camera
        pending: list[int] = []

        def take(k: int) -> np.ndarray:
            img = np.empty((h, w, comps), dtype=np.uint8 if color else np.float32)
            with self._current():
                pbos[k].read_into(img)
            img = img[::-1]
            return np.ascontiguousarray(img if comps == 3 else img[:, :, 0])

        try:
            for n, cam in enumerate(cameras):
                if not isinstance(cam, Camera):
                    raise InputError(f"cameras[{n}]: expected a sjena Camera, got "
                                     f"{type(cam).__name__}")
                scene.camera = cam
                with self._current():
                    self._render_to(fbo, scene, settings)
                    fbo.read_into(pbos[n % 2], components=comps, dtype=dtype, alignment=1)
                pending.append(n % 2)
                if len(pending) == 2:
                    yield take(pending.pop(0))
            while pending:
                yield take(pending.pop(0))
        finally:
            scene.camera = original
            with self._current():
                for b in pbos:
                    b.release()

    def release(self) -> None:
        """Free every GPU object, and the context if this renderer created it."""
        if self._released:
            return
        with self._current():
            self._graveyard.flush()
            self._release()
        self._graveyard.closed = True
        self._released = True

    def _release(self) -> None:
        for state in list(self._scenes.values()):
            state.release()
        self._scenes.clear()
        for prog in self._forward_programs.values():
            prog.release()
        self._forward_programs.clear()
        if self._vis is not None:
            self._vis.release()
        for fbo in self._targets.values():
            for a in [*fbo.color_attachments, fbo.depth_attachment]:
                if a is not None:
                    a.release()
            fbo.release()
        self._targets.clear()
        if self._owns_ctx:
            self.ctx.release()

    # ----------------------------------------------------------------------------------------
    # passes
    def _plan_views(self, scene: Scene, state: _SceneState, settings: RenderSettings,
                    aspect: float, camera_key: tuple):
        """Shadow views of every shadowed light, packed into one atlas."""
        shadowed = [i for i, light in enumerate(scene.lights)
                    if settings.shadows and light.casts_shadows]
        limit = self.info.max_shadow_map_size
        sizes, owners = [], []
        for i in shadowed:
            light = scene.lights[i]
            size = light.shadow.map_size
            if size > limit:
                raise GPUError(f"lights[{i}].shadow.map_size {size} exceeds this GPU's limit "
                               f"{limit} ({self.info.renderer}): use {limit} or less")
            n = tiles_needed(light)
            sizes += [size] * n
            owners += [i] * n
        if sizes:
            side, tiles = pack_atlas(sizes, limit)
        else:  # nothing to shadow: keep the atlas as it is, for the next scene that needs it
            side, tiles = (self._atlas.width if self._atlas is not None else
                           pack_atlas([], limit)[0]), []
        casters = state.caster_corners
        views: dict[int, list[ShadowView]] = {}
        keys: dict[int, tuple] = {}
        for i in shadowed:
            light = scene.lights[i]
            own = [t for t, o in zip(tiles, owners, strict=True) if o == i]
            kind = light_type(light)
            # What this light's maps depend on besides the casters (state.stale_views checks
            # those): the light itself, its tiles, and for cascades the camera.
            key = (kind, _value_key(light), tuple(own), side)
            if kind is LightType.DIRECTIONAL:
                key += (camera_key, round(aspect, 9))
            keys[i] = key
            cached = state.shadow_keys.get(i)
            # Spot and point views are fitted to the casters' bounds: stored ones do only while
            # no caster moved. Cascades are fitted to the camera alone.
            if cached is not None and cached[0] == key and (
                    cached[2] == state.caster_epoch or kind is LightType.DIRECTIONAL):
                views[i] = cached[1]
            elif kind is LightType.SPOT:
                views[i] = spot_views(light, casters, own)
            elif kind is LightType.POINT:
                views[i] = point_views(light, casters, own)
            else:
                views[i] = cascade_views(light, scene.camera, aspect, own)
        return side, views, keys

    def _shadow_pass(self, scene: Scene, state: _SceneState, settings: RenderSettings,
                     aspect: float, camera_key: tuple, stats: FrameStats) -> tuple:
        """Render the shadow maps that changed; returns the lights' static_info (which also
        says which filters the frame uses)."""
        # Nothing the maps and the light/shadow blocks are made of changed since this scene's
        # last frame (lights by value, the casters' transforms, for cascades the camera): reuse
        # all of it, with no Python work per light or view. Moving a non-caster keeps it.
        plan_key = (tuple(_value_key(light) for light in scene.lights), settings.shadows,
                    state.caster_epoch, round(aspect, 9),
                    camera_key if any(
                        light_type(light) is LightType.DIRECTIONAL for light in scene.lights)
                    else None)
        plan = self._plan
        if plan is not None and plan[0] is state and self._atlas_owner is state and \
                plan[1] == plan_key:
            stats.shadow_maps = plan[3]
            return plan[2]
        static, stats.shadow_maps = self._update_shadows(scene, state, settings, aspect,
                                                         camera_key, stats)
        self._plan = (state, plan_key, static, stats.shadow_maps)
        return static

    def _update_shadows(self, scene, state, settings, aspect, camera_key, stats
                        ) -> tuple[tuple, int]:
        side, views, keys = self._plan_views(scene, state, settings, aspect, camera_key)
        flat = [v for i in sorted(views) for v in views[i]]
        assigned, k = {}, 0
        for i in sorted(views):
            assigned[i] = (k, len(views[i]))
            k += len(views[i])
        static = static_info(scene.lights, assigned)
        # Both blocks are packed (which checks their limits) before anything of the frame is
        # kept: a frame needing too many shadow views fails whole.
        view_block = pack_views(flat, side)
        light_block = pack_lights(scene.lights, static, MAX_RECEIVER_SLOPE)
        self._light_views, self.last_views = views, flat
        self.shadow_ubo.write(view_block)
        self.light_ubo.write(light_block)
        filters = {scene.lights[i].shadow.filter for i in views}
        moments = ShadowFilter.EVSM in filters
        reallocated = self._atlas is None or self._atlas.size != (side, side) or (
            moments and self._moments is None)
        atlas_fbo = self._ensure_atlas(side, moments)
        stats.shadow_maps = len(flat)
        if reallocated or self._atlas_owner is not state:
            state.shadow_keys.clear()  # the atlas holds nothing of this scene's
        # light -> its views to redraw: (index, the atlas rectangle to redraw or None: all)
        stale: dict[int, list[tuple[int, tuple | None]]] = {}
        for i in sorted(views):
            redraw = state.stale_views(i, keys[i], views[i])
            if redraw:
                stale[i] = redraw
            else:  # its maps are as they were, up to the casters' latest moves
                state.shadow_keys[i] = (keys[i], views[i], state.caster_epoch)
        if not stale:
            self._atlas_owner = state
            return static, len(flat)  # every map is as the last frame left it
        ctx = self.ctx
        atlas_fbo.use()
        prog = self.programs.get("shadow_mapping/shadow_depth.vert",
                                 "shadow_mapping/shadow_depth.frag", {"SHADOW_MOMENTS": moments})
        ctx.enable_only(moderngl.DEPTH_TEST)
        for i, redraw in stale.items():
            light = scene.lights[i]
            ctx.polygon_offset = (light.shadow.slope_scale, light.shadow.offset_units)
            # EVSM tiles are blurred and mipmapped as a whole after drawing: redrawn whole.
            evsm = light.shadow.filter is ShadowFilter.EVSM
            for k, rect in redraw:
                view = views[i][k]
                x, y, s = view.tile
                rect = (x, y, s, s) if rect is None or evsm else rect
                # Orthographic (cascade) views pancake casters in front of their near plane.
                if view.ortho:
                    ctx.enable_direct(GL_DEPTH_CLAMP)
                else:
                    ctx.disable_direct(GL_DEPTH_CLAMP)
                # Unrendered texels are "far": lit; likewise the moments of the far plane, d = 1.
                if moments:
                    pos, neg = (float(np.exp(c)) for c in light.shadow.evsm_exponents)
                    atlas_fbo.clear(pos, pos * pos, -1.0 / neg, 1.0 / (neg * neg), depth=1.0,
                                    viewport=rect)
                else:
                    atlas_fbo.clear(depth=1.0, viewport=rect)
                ctx.viewport = (x, y, s, s)
                # Only the texels the moved casters cover change; the rest stay as drawn.
                atlas_fbo.scissor = rect
                prog["u_clip_from_world"].write(
                    view.clip_from_world.T.astype(np.float32).tobytes())
                if moments:
                    _set(prog, "u_depth_range", (view.near, view.far))
                    _set(prog, "u_ortho", view.ortho)
                    _set(prog, "u_exponents", light.shadow.evsm_exponents)
                drawn = state.visible_casters(view)
                for group in drawn:
                    vao = group.vao(prog, self.resources.mesh(group.mesh))
                    vao.render(moderngl.TRIANGLES, instances=group.count)
                    stats.draw_calls += 1
                stats.culled += len(state.casters) - len(drawn)
                stats.shadow_maps_rendered += 1
                stats.shadow_texels_rendered += rect[2] * rect[3]
            atlas_fbo.scissor = None
            state.shadow_keys[i] = (keys[i], views[i], state.caster_epoch)
        ctx.polygon_offset = (0.0, 0.0)
        ctx.disable_direct(GL_DEPTH_CLAMP)
        self._atlas_owner = state
        if moments:
            self._blur_moments(scene, {i: [views[i][k] for k, _ in redraw]
                                       for i, redraw in stale.items()})
        return static, len(flat)

    def _auto(self, settings: RenderSettings, fbo: moderngl.Framebuffer, state: _SceneState
              ) -> RenderSettings:
        """``settings`` with Pipeline.AUTO resolved (see :data:`AUTO_COMPUTE_INSTANCES`). Only
        the renderer's own targets (render, render_many) may get the compute pipeline: it
        leaves the depth buffer unwritten, which a caller's framebuffer (a window's, or one it
        draws into afterwards) may need; and only for frames its 32-bit triangle ids can
        number."""
        groups = state.forward.values()
        compute = self._compute_capable and fbo in self._own_targets and (
            sum(g.count for g in groups) >= AUTO_COMPUTE_INSTANCES) and (
            sum(g.mesh.triangle_count * g.count for g in groups)
            < visibility_buffer.MAX_FRAME_TRIANGLES)
        key = (settings, compute)
        resolved = self._auto_settings.get(key)
        if resolved is None:  # a frozen dataclass per combination, not one per frame
            resolved = self._auto_settings[key] = dataclasses.replace(
                settings, pipeline=Pipeline.COMPUTE if compute else Pipeline.RASTER)
        return resolved

    def _blur_moments(self, scene: Scene, views: dict[int, list[ShadowView]]) -> None:
        """Separable Gaussian over each EVSM tile (atlas -> scratch -> atlas), then mipmaps."""
        atlas, scratch, fbo, scratch_fbo, _ = self._moments
        prog = self.programs.get("common/fullscreen.vert", "shadow_mapping/moment_blur.frag")
        _set(prog, "u_source", 0)
        self.ctx.disable(moderngl.DEPTH_TEST)
        for i, vs in views.items():
            radius = scene.lights[i].shadow.evsm_blur_texels
            if scene.lights[i].shadow.filter is not ShadowFilter.EVSM or radius == 0:
                continue
            for v in vs:
                x, y, s = v.tile
                for src, dst, direction in ((atlas, scratch_fbo, (1, 0)), (scratch, fbo, (0, 1))):
                    dst.use()
                    self.ctx.viewport = (x, y, s, s)
                    src.use(0)
                    prog["u_tile"].value = (x, y, s, radius)
                    prog["u_direction"].value = direction
                    self._fullscreen_vao(prog).render(moderngl.TRIANGLES, vertices=3)
        atlas.build_mipmaps()

    def _forward_pass(self, fbo, scene, state, settings, static, camera_key, stats) -> None:
        ctx = self.ctx
        w, h = fbo.size
        compute = settings.pipeline is Pipeline.COMPUTE
        if settings.aov is AOV.COLOR:
            background = (*_srgb_background(tuple(scene.background)), 1.0)
        else:
            value = -1.0 if settings.aov is AOV.CASCADE else 0.0
            background = (value, value, value, 0.0)
        if not compute:
            fbo.use()
            ctx.viewport = (0, 0, w, h)
            fbo.clear(*background, depth=1.0)
            ctx.enable_only(moderngl.DEPTH_TEST | moderngl.CULL_FACE)

        # The frame block changes only with the camera and the aspect ratio.
        frame_key = (camera_key, w, h)
        if frame_key != self._frame_key:
            view = scene.camera.view_from_world()
            clip = scene.camera.clip_from_view(w / h) @ view
            ortho = scene.camera.is_orthographic
            self.frame_ubo.write(np.concatenate([
                clip.T.reshape(-1), view.T.reshape(-1), [*scene.camera.eye, 1.0],
                [*view[2, :3], 1.0 if ortho else 0.0]]).astype(np.float32).tobytes())
            self._frame_key, self._frame_clip = frame_key, clip
        self.frame_ubo.bind_to_uniform_block(FRAME_BINDING)
        self.light_ubo.bind_to_uniform_block(LIGHT_BINDING)
        self.shadow_ubo.bind_to_uniform_block(SHADOW_BINDING)
        self._atlas.use(UNIT_SHADOW_ATLAS)
        self._depth_sampler.use(UNIT_SHADOW_DEPTH)
        if self._moments is not None:
            sampler = self._moments[4]
            sampler.anisotropy = min(self.resources.max_anisotropy, max(
                [light.shadow.evsm_anisotropy for light in scene.lights
                 if light.shadow.filter is ShadowFilter.EVSM] or [1.0]))
            sampler.use(UNIT_MOMENT_ATLAS)

        variant = (settings.aov, settings.aov_light, static, settings.normal_mapping,
                   settings.pipeline)
        programs = self._forward_programs
        # Frustum culling per group (one instanced draw), not per instance: see culling.py.
        drawn = state.visible_forward(frame_key, lambda: self._frame_clip)
        stats.culled += len(state.forward) - len(drawn)
        if compute:
            if self._vis is None:
                self._vis = visibility_buffer.VisibilityBuffer(
                    ctx, self.programs, _INSTANCE_FORMAT + _MATERIAL_FORMAT)
            image = self._vis.output(fbo, settings.aov is not AOV.COLOR)
            self._vis.rasterize(drawn, [self.resources.mesh(g.mesh) for g in drawn], (w, h),
                                image, background)
        for k, group in enumerate(drawn):
            cached = group.programs.get(variant)
            if cached is None:
                cached = group.programs[variant] = self._forward_program(
                    settings, static, group.defines(settings.normal_mapping))
            else:
                programs.move_to_end(cached[1])  # keep the LRU order true
            prog = cached[0]
            mat = group.material
            if mat.color_map is not None:
                self.resources.texture(mat.color_map).use(UNIT_COLOR_MAP)
            # A program keeps its uniforms: set them only when another kind of material (other
            # maps, map settings) was drawn with it last.
            if self._bound_kind.get(prog.glo) is not group.kind:
                normal_mapping.bind(prog, mat, self.resources, UNIT_NORMAL_MAP,
                                    settings.normal_mapping)
                self._bound_kind[prog.glo] = group.kind
            else:
                normal_mapping.bind_textures(prog, mat, self.resources, UNIT_NORMAL_MAP,
                                             settings.normal_mapping)
            if compute:
                self._vis.shade(prog, k, image)
            else:
                if group.mirrored:
                    ctx.front_face = "cw"
                vao = group.vao(prog, self.resources.mesh(group.mesh))
                vao.render(moderngl.TRIANGLES, instances=group.count)
                if group.mirrored:
                    ctx.front_face = "ccw"
            stats.draw_calls += 1
        if compute:
            self._vis.finish()
            self._vis.present(fbo, image)

    def _show_maps(self, fbo: moderngl.Framebuffer, light: int) -> None:
        """The shadow-map debug view (shaders/shadow_mapping/show_map.frag) into ``fbo``."""
        prog = self.programs.get("common/fullscreen.vert", "shadow_mapping/show_map.frag",
                                 {"MAX_LIGHTS": MAX_LIGHTS, "MAX_SHADOW_VIEWS": MAX_SHADOW_VIEWS})
        fbo.use()
        self.ctx.viewport = (0, 0, *fbo.size)
        fbo.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        self.ctx.enable_only(moderngl.NOTHING)
        for name, binding in (("LightBlock", LIGHT_BINDING), ("ShadowBlock", SHADOW_BINDING)):
            if prog.get(name, None) is not None:
                prog[name].binding = binding
        self.light_ubo.bind_to_uniform_block(LIGHT_BINDING)
        self.shadow_ubo.bind_to_uniform_block(SHADOW_BINDING)
        self._depth_sampler.use(UNIT_SHADOW_DEPTH)
        _set(prog, "u_shadow_depth", UNIT_SHADOW_DEPTH)
        _set(prog, "u_light", light)
        self._fullscreen_vao(prog).render(moderngl.TRIANGLES, vertices=3)

    def _fullscreen_vao(self, prog: moderngl.Program) -> moderngl.VertexArray:
        """An attribute-less vertex array for a full-screen pass with ``prog``."""
        vao = self._fullscreen_vaos.get(prog.glo)
        if vao is None:
            vao = self._fullscreen_vaos[prog.glo] = self.ctx.vertex_array(prog, [])
        return vao

    def _forward_program(self, settings: RenderSettings, static: tuple, material: tuple
                         ) -> tuple[moderngl.Program, tuple]:
        """The forward program of a frame's variant and its key in the program cache, compiled
        once (groups keep both, so the per-frame cost does not include building define dicts).
        ``static``: the lights' :func:`~sjena.render.lights.static_info`; ``material``: the
        kind of material's :func:`~sjena.render.normal_mapping.material_defines`."""
        key = (settings.aov, settings.aov_light, static, material, settings.pipeline)
        prog = self._forward_programs.get(key)
        if prog is not None:
            self._forward_programs.move_to_end(key)
            return prog, key
        # Filters of the lights that have maps (a view count > 0).
        mask = 0
        for (_, filter_id, _, count), _ in static:
            if count:
                mask |= 1 << filter_id
        light_count = len(static)
        defines = {
            "MAX_LIGHTS": MAX_LIGHTS,
            "MAX_SHADOW_VIEWS": MAX_SHADOW_VIEWS,
            "LIGHT_COUNT": light_count,
            "SHADOWS": mask != 0,
            "SHADOW_FILTERS": mask,
            "AOV_LIGHT": settings.aov_light,
            **SHADER_CONSTANTS,
            **{f"SHADOW_FILTER_{f.name}": int(f) for f in ShadowFilter},
            **{f"LIGHT_{t.name}": int(t) for t in LightType},
            **enum_defines(AOV, "OUTPUT", settings.aov),
            **normal_mapping.SHADER_DEFINES,
            **static_defines(static),
            **dict(material),
        }
        if settings.pipeline is Pipeline.COMPUTE:  # self._vis exists: the pass made it first
            prog = self.programs.build_compute("visibility_buffer/shade.comp", {
                **defines, **self._vis.defines,
                "VB_OUT_FORMAT": visibility_buffer.out_format(settings.aov is not AOV.COLOR)})
        else:
            prog = self.programs.build("forward/forward.vert", "forward/forward.frag", defines)
        for name, binding in (("FrameBlock", FRAME_BINDING), ("LightBlock", LIGHT_BINDING),
                              ("ShadowBlock", SHADOW_BINDING)):
            if prog.get(name, None) is not None:
                prog[name].binding = binding
        for name, unit in (("u_shadow_atlas", UNIT_SHADOW_ATLAS), ("u_color_map", UNIT_COLOR_MAP),
                           ("u_normal_map", UNIT_NORMAL_MAP), ("u_shadow_depth", UNIT_SHADOW_DEPTH),
                           ("u_moment_atlas", UNIT_MOMENT_ATLAS)):
            _set(prog, name, unit)
        self._forward_programs[key] = prog
        while len(self._forward_programs) > self._program_cache_size:
            self._evict(self._forward_programs.popitem(last=False)[1])
        return prog, key

    def _evict(self, prog: moderngl.Program) -> None:
        """Release a forward program and the vertex arrays and lookups made for it."""
        for state in self._scenes.values():
            for group in state.forward.values():
                vao = group.vaos.pop(prog.glo, None)
                if vao is not None:
                    vao.release()
                for variant in [v for v, c in group.programs.items() if c[0] is prog]:
                    del group.programs[variant]
        self._bound_kind.pop(prog.glo, None)
        prog.release()

    # ----------------------------------------------------------------------------------------
    # targets
    def _ensure_atlas(self, side: int, moments: bool) -> moderngl.Framebuffer:
        ctx = self.ctx
        if self._atlas is None or self._atlas.size != (side, side):
            if self._atlas is not None:
                self._atlas_fbo.release()
                self._depth_sampler.release()
                self._atlas.release()
                self._release_moments()
            self._atlas = ctx.depth_texture((side, side))
            self._atlas.repeat_x = self._atlas.repeat_y = False
            self._atlas.filter = (moderngl.LINEAR, moderngl.LINEAR)
            self._atlas.compare_func = "<="
            # The same texels read raw (no comparison) for the PCSS blocker search.
            self._depth_sampler = ctx.sampler(repeat_x=False, repeat_y=False,
                                              filter=(moderngl.NEAREST, moderngl.NEAREST),
                                              compare_func="", texture=self._atlas)
            self._atlas_fbo = ctx.framebuffer(depth_attachment=self._atlas)
        if moments and self._moments is None:
            atlas = ctx.texture((side, side), 4, dtype="f4")
            scratch = ctx.texture((side, side), 4, dtype="f4")
            fbo = ctx.framebuffer([atlas], self._atlas)
            scratch_fbo = ctx.framebuffer([scratch])
            sampler = ctx.sampler(repeat_x=False, repeat_y=False,
                                  filter=(moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR),
                                  texture=atlas)
            self._moments = (atlas, scratch, fbo, scratch_fbo, sampler)
        return self._moments[2] if moments else self._atlas_fbo

    def _release_moments(self) -> None:
        if self._moments is not None:
            for obj in self._moments[::-1]:
                obj.release()
            self._moments = None

    def _target(self, w: int, h: int, color: bool) -> moderngl.Framebuffer:
        key = (w, h, color)
        fbo = self._targets.get(key)
        if fbo is None:
            max_w, max_h = self.ctx.info["GL_MAX_VIEWPORT_DIMS"]
            if w > max_w or h > max_h:
                raise GPUError(f"size {w}x{h} exceeds this GPU's limit {max_w}x{max_h}")
            # Textures, not renderbuffers: the compute pipeline writes them as images.
            attachment = self.ctx.texture((w, h), 4, dtype="f1" if color else "f4")
            fbo = self._targets[key] = self.ctx.framebuffer(
                [attachment], self.ctx.depth_renderbuffer((w, h)))
            self._own_targets.add(fbo)
        return fbo


_FIELD_NAMES: dict[type, tuple[str, ...]] = {}


def _check_settings(settings) -> None:
    if not isinstance(settings, RenderSettings):
        raise InputError(f"settings: expected a sjena.RenderSettings, got "
                         f"{type(settings).__name__}")


def _check_scene(scene, settings: RenderSettings | None = None) -> None:
    """Every frame, before any GPU work (a few isinstance checks): the lights are read by value
    each frame, and a scene's fields can be reassigned at any time. The camera is checked by
    the frame (render_many puts its own in); nodes by Scene.preorder."""
    if not isinstance(scene, Scene):
        raise InputError(f"scene: expected a sjena Scene, got {type(scene).__name__}")
    lights = scene.lights
    if not isinstance(lights, (list, tuple)):
        raise InputError(f"{scene.name}.lights: expected a list of lights, got "
                         f"{type(lights).__name__}")
    for i, light in enumerate(lights):
        if not isinstance(light, Light):
            raise InputError(f"{scene.name}.lights[{i}]: expected a SpotLight, PointLight or "
                             f"DirectionalLight, got {type(light).__name__}")
    # The light block holds MAX_LIGHTS: checked before the frame's first GPU work (the scene's
    # instance upload), not where the block is packed, after the shadow views are planned.
    if len(lights) > MAX_LIGHTS:
        raise InputError(f"{scene.name}.lights: expected at most {MAX_LIGHTS} lights, got "
                         f"{len(lights)}")
    if settings is not None and not 0 <= settings.aov_light < max(len(lights), 1):
        raise InputError(f"aov_light: scene has {len(lights)} light(s), "
                         f"got index {settings.aov_light}")


def _value_key(obj) -> tuple:
    """A hashable snapshot of a light's or camera's fields, to tell whether it changed (arrays
    assigned to a field are compared by value)."""
    names = _FIELD_NAMES.get(type(obj))
    if names is None:
        names = _FIELD_NAMES[type(obj)] = tuple(f.name for f in dataclasses.fields(obj))
    return (type(obj), *(_hashable(getattr(obj, n)) for n in names))


@functools.lru_cache(maxsize=16)
def _srgb_background(bg: tuple) -> tuple:
    """A linear background colour as the sRGB clear colour of a colour target."""
    c = np.clip(np.asarray(bg, dtype=np.float64), 0.0, 1.0)
    return tuple(np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055))


def _hashable(v):
    if isinstance(v, np.ndarray):
        return (v.shape, v.tobytes())
    return v


def _set(prog: moderngl.Program, name: str, value) -> None:
    """Set a uniform if the program kept it (the compiler drops unused ones per variant).
    ``Program.get``, not ``name in prog``: moderngl's Program has no ``__contains__``, so ``in``
    walks every member name through ``__iter__`` (measured: most of a frame's CPU time)."""
    member = prog.get(name, None)
    if member is not None:
        member.value = value
