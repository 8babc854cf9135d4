"""Shared pieces of the benchmark suite: memory figures, frame timing, the benchmark scenes and
the scene export that the raw-moderngl and pyrender renderers read.

Imported by ``run.py`` (and its worker processes) and ``raw_moderngl.py``; ``pyrender_bench.py``
runs in another environment (numpy < 2, no sjena) and reads only the exported files.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import math
import os
import resource
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np

# --- memory ---------------------------------------------------------------------------------
GL_GPU_MEMORY_INFO_DEDICATED_VIDMEM_NVX = 0x9047
GL_GPU_MEMORY_INFO_TOTAL_AVAILABLE_MEMORY_NVX = 0x9048
GL_GPU_MEMORY_INFO_CURRENT_AVAILABLE_VIDMEM_NVX = 0x9049
LLVMPIPE_NO_GPU_MEMORY = ("llvmpipe renders on the CPU: it has no GPU memory of its own; its "
                          "textures and buffers are host memory, counted in RSS")


def cpu_model() -> str:
    """The CPU's model name from /proc/cpuinfo ("" where there is none), for reports."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return ""


def rss_mb() -> float:
    """Resident set size of this process now, MiB."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


def peak_rss_mb() -> float:
    """Peak resident set size of this process so far (getrusage; KiB on Linux), MiB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


_gl_get_integerv = None


def _get_integerv():
    """glGetIntegerv of whatever context is current: through eglGetProcAddress (EGL 1.5 hands
    out core functions too), else glvnd's libOpenGL / libGL, which dispatch to the current
    context."""
    global _gl_get_integerv
    if _gl_get_integerv is not None:
        return _gl_get_integerv
    proto = ctypes.CFUNCTYPE(None, ctypes.c_uint, ctypes.POINTER(ctypes.c_int))
    egl_name = ctypes.util.find_library("EGL") or "libEGL.so.1"
    try:
        egl = ctypes.CDLL(egl_name)
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        addr = egl.eglGetProcAddress(b"glGetIntegerv")
        if addr:
            _gl_get_integerv = proto(addr)
            return _gl_get_integerv
    except OSError:
        pass
    for name in ("libOpenGL.so.0", "libGL.so.1"):
        try:
            lib = ctypes.CDLL(name)
        except OSError:
            continue
        fn = lib.glGetIntegerv
        fn.argtypes = [ctypes.c_uint, ctypes.POINTER(ctypes.c_int)]
        fn.restype = None
        _gl_get_integerv = fn
        return fn
    return None


def _nvidia_smi_used_mb() -> float | None:
    exe = shutil.which("nvidia-smi")
    if exe is None:
        return None
    try:
        out = subprocess.run([exe, "--query-gpu=memory.used", "--format=csv,noheader,nounits"],
                             capture_output=True, text=True, timeout=20, check=True).stdout
        return float(out.split()[0])
    except (OSError, subprocess.SubprocessError, ValueError, IndexError):
        return None


def gpu_memory(ctx) -> dict:
    """GPU memory in use, MiB, with where the figure came from (or why there is none).

    NVIDIA: GL_NVX_gpu_memory_info on the current context (total available minus currently
    available: what every process holds on this GPU) and ``nvidia-smi``'s memory.used, both.
    ``ctx`` must be current (a Renderer makes its context current on every call)."""
    out = {"used_mb": None, "source": None, "reason": None}
    renderer = ctx.info.get("GL_RENDERER", "")
    if "GL_NVX_gpu_memory_info" in ctx.extensions:
        fn = _get_integerv()
        if fn is not None:
            vals = {}
            for key, enum in (("dedicated", GL_GPU_MEMORY_INFO_DEDICATED_VIDMEM_NVX),
                              ("total", GL_GPU_MEMORY_INFO_TOTAL_AVAILABLE_MEMORY_NVX),
                              ("available", GL_GPU_MEMORY_INFO_CURRENT_AVAILABLE_VIDMEM_NVX)):
                v = ctypes.c_int(-1)
                fn(enum, ctypes.byref(v))
                vals[key] = v.value
            if vals["total"] > 0 and vals["available"] >= 0:
                out.update(used_mb=(vals["total"] - vals["available"]) / 1024,
                           total_mb=vals["dedicated"] / 1024, source="GL_NVX_gpu_memory_info")
    smi = _nvidia_smi_used_mb()
    if smi is not None:
        out["nvidia_smi_used_mb"] = smi
        if out["used_mb"] is None:
            out.update(used_mb=smi, source="nvidia-smi memory.used")
    if out["used_mb"] is None:
        out["reason"] = (LLVMPIPE_NO_GPU_MEMORY if "llvmpipe" in renderer.lower() else
                         f"{renderer}: neither GL_NVX_gpu_memory_info nor nvidia-smi answered")
    return out


# --- timing ---------------------------------------------------------------------------------
def frame_budget(seconds_per_frame: float, budget_s: float, lo: int, hi: int) -> int:
    """How many frames fit ``budget_s`` at ``seconds_per_frame``, within [lo, hi]."""
    if seconds_per_frame <= 0:
        return hi
    return int(min(hi, max(lo, budget_s / seconds_per_frame)))


def summary(values) -> dict:
    """Median, mean, min and max of a list of numbers (NaNs dropped), or all None."""
    a = np.asarray([v for v in values if v is not None and math.isfinite(v)], dtype=np.float64)
    if not a.size:
        return {"median": None, "mean": None, "min": None, "max": None, "n": 0}
    return {"median": float(np.median(a)), "mean": float(a.mean()), "min": float(a.min()),
            "max": float(a.max()), "n": int(a.size)}


class Clock:
    """perf_counter stopwatch."""

    def __init__(self):
        self.t0 = time.perf_counter()

    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


# --- scenes ---------------------------------------------------------------------------------
def orbit(camera, count: int, turns: float = 1.0):
    """``count`` cameras on the horizontal circle through ``camera.eye`` around its target,
    starting at the camera itself (same height, radius, fov and planes)."""
    from sjena import Camera

    eye, target = np.asarray(camera.eye), np.asarray(camera.target)
    dx, dz = eye[0] - target[0], eye[2] - target[2]
    radius, start = math.hypot(dx, dz), math.atan2(dz, dx)
    out = []
    for k in range(count):
        a = start + 2 * math.pi * turns * k / max(count, 1)
        out.append(Camera(eye=(target[0] + radius * math.cos(a), eye[1],
                               target[2] + radius * math.sin(a)), target=camera.target,
                          up=camera.up, fov_y_deg=camera.fov_y_deg, near=camera.near,
                          far=camera.far))
    return out


def job_arguments(parser, views: int) -> None:
    """The options saying which batch job to render, shared by batch_bench.py and
    batch_determinism.py: --views, --size, --scene."""
    parser.add_argument("--views", type=int, default=views,
                        help=f"views in the job (default {views})")
    parser.add_argument("--size", default="640x480", help="WIDTHxHEIGHT (default 640x480)")
    parser.add_argument("--scene", default="shadows", help="scene (default shadows)")


def brick_material():
    """The brick material of the built-in scenes (sjena.textures.procedural.brick_textures)."""
    from sjena import Material

    color, normal = _bricks()
    return Material(ambient=(1, 1, 1), diffuse=(0.9, 0.9, 0.9), specular=(0.35, 0.35, 0.35),
                    shininess=48.0, color_map=color, normal_map=normal, name="brick")


_BRICKS = None


def _bricks():
    global _BRICKS
    if _BRICKS is None:
        from sjena.textures.procedural import brick_textures

        _BRICKS = brick_textures(size=512, seed=7, depth=0.03)
    return _BRICKS


def cube_instances(n: int, half: float, seed: int = 1) -> np.ndarray:
    """(n, 4, 4) transforms of unit cubes with random sizes (0.4..1.2 m a side, per axis),
    random rotations and positions uniform over the square [-half, half]^2 of y = 0, each lifted
    so that its lowest corner touches the ground."""
    rng = np.random.default_rng(seed)
    # Random rotations: unit quaternions of normal deviates (uniform over SO(3)).
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    rot = np.empty((n, 3, 3))
    rot[:, 0] = np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], 1)
    rot[:, 1] = np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], 1)
    rot[:, 2] = np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], 1)
    scale = rng.uniform(0.4, 1.2, size=(n, 3))
    m = np.zeros((n, 4, 4))
    m[:, :3, :3] = rot * scale[:, None, :]
    # Lowest point of the box above its centre: half the sum of |row 1| of R S.
    lift = 0.5 * np.abs(m[:, 1, :3]).sum(axis=1)
    m[:, 0, 3] = rng.uniform(-half, half, n)
    m[:, 1, 3] = lift
    m[:, 2, 3] = rng.uniform(-half, half, n)
    m[:, 3, 3] = 1.0
    return m


def many_scene(n: int, light: str, seed: int = 1):
    """``n`` instanced, normal-mapped (brick), shadow-casting cubes on a ground plane: one Node
    with ``instances=(n, 4, 4)``. The field grows with n (a cube per 6.25 m^2 on average) and the
    camera frames all of it, so the pixel count stays that of the image while the geometry grows.
    ``light``: "spot" (one perspective map) or "sun" (a DirectionalLight with 4 cascades)."""
    from sjena import (
        CascadeSettings,
        DirectionalLight,
        Material,
        Node,
        Scene,
        ShadowSettings,
        SpotLight,
    )
    from sjena.geometry.primitives import cube, plane
    from sjena.textures.procedural import checker

    half = max(5.0, 1.25 * math.sqrt(n))
    ground = Node(plane((2.4 * half, 2.4 * half)),
                  Material(diffuse=(0.7, 0.7, 0.7), specular=(0.05,) * 3,
                           color_map=checker(size=256, squares=8),
                           uv_scale=(half / 4, half / 4), name="ground"),
                  casts_shadows=False, name="ground")
    cubes = Node(cube(1.0), brick_material(), instances=cube_instances(n, half, seed),
                 name="cubes")
    shadow = ShadowSettings(map_size=2048)
    if light == "spot":
        lights = [SpotLight.aimed((-1.1 * half, 1.6 * half, 0.9 * half), (0, 0, 0),
                                  inner_cone_deg=38.0, outer_cone_deg=44.0,
                                  ambient=(0.08,) * 3, shadow=shadow, name="spot")]
    elif light == "sun":
        lights = [DirectionalLight(direction=(-0.5, -0.8, -0.35), ambient=(0.08,) * 3,
                                   shadow=shadow, cascades=CascadeSettings(count=4),
                                   name="sun")]
    else:
        raise ValueError(f"light: expected spot or sun, got {light!r}")
    from sjena import Camera

    camera = Camera(eye=(1.35 * half, 1.05 * half, 1.35 * half), target=(0, 0, 0),
                    fov_y_deg=45.0, near=0.05 * half, far=6.0 * half)
    return Scene([ground, cubes], lights, camera, name=f"many_{n}_{light}")


def distinct_scene(count: int = 100, seed: int = 3):
    """``count`` distinct Nodes (own transform, own Material) sharing three meshes (cube, sphere,
    torus), a quarter of the materials with the brick colour and normal maps, on the
    ``shadows`` ground under its spot light: the realistic many-objects case. sjena draws them
    as one instanced draw per mesh and kind of material (6, and 1 for the ground): colours and
    shininess travel per instance."""
    from sjena import Material, Node
    from sjena.geometry.primitives import cube, torus, uv_sphere
    from sjena.scene import transforms as tf
    from sjena.scenes.builtin import load

    scene = load("shadows")
    ground = scene.nodes[0]
    meshes = [cube(1.0), uv_sphere(0.5, segments=24, rings=12), torus(0.4, 0.12, 24, 12)]
    rng = np.random.default_rng(seed)
    color, normal = _bricks()
    nodes = [ground]
    side = math.ceil(math.sqrt(count))
    for k in range(count):
        textured = k % 4 == 0
        mat = Material(diffuse=tuple(rng.uniform(0.2, 0.9, 3)), specular=(0.3,) * 3,
                       shininess=float(rng.uniform(8, 96)),
                       color_map=color if textured else None,
                       normal_map=normal if textured else None, name=f"m{k}")
        x = (k % side - (side - 1) / 2) * 1.6
        z = (k // side - (side - 1) / 2) * 1.6
        xf = tf.translation((x, 0.5, z)) @ tf.rotation((0, 1, 0), float(rng.uniform(0, 360))) @ \
            tf.scaling(0.6)
        nodes.append(Node(meshes[k % 3], mat, xf, name=f"obj{k}"))
    scene.nodes = nodes
    return scene


def soak_scene():
    """The soak's scene: ``shadows``'s layout made light (a 16x8 sphere, 64 px ground texture)
    under its spot light and a 2-cascade sun, so that 10,000 frames fit minutes on llvmpipe."""
    from sjena import CascadeSettings, DirectionalLight, Material, Node, Scene, SpotLight
    from sjena.geometry.primitives import cube, plane, uv_sphere
    from sjena.scene import transforms as tf
    from sjena.textures.procedural import checker

    ground = Node(plane((20.0, 20.0)), Material(color_map=checker(size=64, squares=8),
                                                uv_scale=(5.0, 5.0), name="ground"),
                  casts_shadows=False, name="ground")
    unit, bricks = cube(1.0), brick_material()
    nodes = [ground]
    for x, z in ((0, 0), (2.5, 0), (-2.5, 0), (0, 2.5), (0, -2.5)):
        nodes.append(Node(unit, bricks, tf.translation((x, 0.5, z)), name=f"cube_{x}_{z}"))
    stone = Material(diffuse=(0.75, 0.72, 0.68), name="stone")
    nodes.append(Node(unit, stone, tf.translation((-3.0, 1.5, -3.0)) @ tf.scaling((0.5, 3, 0.5)),
                      name="pillar"))
    nodes.append(Node(uv_sphere(0.75, segments=16, rings=8), Material(diffuse=(0.7, 0.25, 0.2)),
                      tf.translation((3.0, 0.75, -3.0)), name="sphere"))
    spot = SpotLight.aimed((-6.0, 6.0, 4.0), (0.0, 0.0, 0.0), inner_cone_deg=32.0,
                           outer_cone_deg=40.0, name="spot")
    sun = DirectionalLight(direction=(-0.4, -1.0, -0.3), ambient=(0.02,) * 3, diffuse=(0.4,) * 3,
                           cascades=CascadeSettings(count=2), name="sun")
    from sjena import Camera

    camera = Camera(eye=(10.0, 7.0, 10.0), target=(0.0, 0.5, 0.0), far=60.0)
    return Scene(nodes, [spot, sun], camera, name="soak")


# --- export for the other renderers -----------------------------------------------------------
def export_scene(scene, cameras, folder: Path) -> Path:
    """Write ``scene`` (its drawn meshes in world space, materials, first spot light) and the
    ``cameras`` into ``folder`` as ``scene.npz`` (plain arrays: readable by numpy 1 and 2) and
    ``scene.json`` (the scalars); returns the json's path."""
    from sjena import SpotLight

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    arrays, objects = {}, []
    for k, item in enumerate(scene.draw_items()):
        m = item.mesh
        mat = item.material
        key = f"o{k}"
        arrays[f"{key}_positions"] = m.positions
        arrays[f"{key}_normals"] = m.normals
        arrays[f"{key}_uvs"] = (m.uvs * np.asarray(mat.uv_scale, np.float32)).astype(np.float32)
        arrays[f"{key}_tangents"] = m.tangents
        arrays[f"{key}_indices"] = m.indices
        arrays[f"{key}_world"] = item.world_from_object
        obj = {"key": key, "name": item.node.name, "instances": len(item.world_from_object),
               "casts_shadows": bool(item.casts_shadows), "diffuse": list(mat.diffuse),
               "specular": list(mat.specular), "ambient": list(mat.ambient),
               "shininess": mat.shininess, "color_map": None, "normal_map": None}
        for slot in ("color_map", "normal_map"):
            tex = getattr(mat, slot)
            if tex is not None:
                arrays[f"{key}_{slot}"] = tex.data
                obj[slot] = f"{key}_{slot}"
        objects.append(obj)
    spots = [light for light in scene.lights if isinstance(light, SpotLight)]
    if not spots:
        raise ValueError("export_scene: the scene needs a spot light")
    s = spots[0]
    meta = {
        "name": scene.name, "objects": objects, "background": list(scene.background),
        "light": {"position": list(s.position), "direction": list(s.direction),
                  "inner_cone_deg": s.inner_cone_deg, "outer_cone_deg": s.outer_cone_deg,
                  "ambient": list(s.ambient), "diffuse": list(s.diffuse),
                  "specular": list(s.specular), "map_size": s.shadow.map_size,
                  "slope_scale": s.shadow.slope_scale, "offset_units": s.shadow.offset_units},
        "cameras": [{"eye": list(c.eye), "target": list(c.target), "up": list(c.up),
                     "fov_y_deg": c.fov_y_deg, "near": c.near, "far": c.far} for c in cameras],
    }
    np.savez(folder / "scene.npz", **arrays)
    path = folder / "scene.json"
    path.write_text(json.dumps(meta))
    return path


def load_export(path: Path) -> tuple[dict, dict]:
    """(meta, arrays) of an :func:`export_scene` folder's json path."""
    path = Path(path)
    meta = json.loads(path.read_text())
    with np.load(path.with_suffix(".npz")) as z:
        arrays = {k: z[k] for k in z.files}
    return meta, arrays


def light_frustum(meta: dict, arrays: dict) -> tuple[float, float, float, np.ndarray]:
    """The exported spot light's shadow frustum as the raw floor fits it: (vertical field of
    view in degrees: the outer cone plus a degree each side, near, far: the shadow casters'
    depth range from the light with 5 % margins, view_from_world). The peers that let their
    light's lens be set (Panda3D) get the same one."""
    light = meta["light"]
    corners = []
    for obj in meta["objects"]:
        if obj["casts_shadows"]:
            pos = arrays[f"{obj['key']}_positions"]
            for m in arrays[f"{obj['key']}_world"]:
                corners.append(pos @ m[:3, :3].T + m[:3, 3])
    p, d = np.asarray(light["position"]), np.asarray(light["direction"])
    up = (0.0, 1.0, 0.0) if abs(d[1]) < 0.99 else (1.0, 0.0, 0.0)
    view = look_at(p, p + d, up)
    depth = -(np.concatenate(corners) @ view[:3, :3].T + view[:3, 3])[:, 2]
    near, far = max(0.05, depth.min() * 0.95), depth.max() * 1.05
    return 2 * light["outer_cone_deg"] + 2, float(near), float(far), view


# look_at and perspective repeat sjena.scene.transforms on purpose: pyrender_bench.py runs in
# pyrender's own environment (numpy < 2, no moderngl), where `import sjena` fails, and the raw
# floor must not lean on sjena's code at all.
def look_at(eye, target, up) -> np.ndarray:
    """view_from_world, right-handed, looking down -z (as sjena.scene.transforms.look_at, and
    like it on plain floats: the raw floor builds one per frame, and np.cross on 3-vectors costs
    tens of microseconds a call)."""
    e, t, u = (np.asarray(v, dtype=np.float64).tolist() for v in (eye, target, up))

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    def unit(v):
        n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        return [c / n for c in v]

    f = unit([t[0] - e[0], t[1] - e[1], t[2] - e[2]])
    s = unit(cross(f, u))
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, cross(s, f), [-c for c in f]
    m[:3, 3] = -m[:3, :3] @ np.asarray(e)
    return m


def perspective(fov_y_deg: float, aspect: float, near: float, far: float) -> np.ndarray:
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = f / aspect, f
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


def peers_scene():
    """The scene every peer renderer can draw the same way (benchmarks/peers.py): a 20 x 20 m
    ground, five unit cubes, one spot light at (4, 8, 4) aimed at the origin (outer cone 35
    degrees, a 2048 map), camera (10, 7, 10) looking at (0, 0.5, 0), 45 degrees vertical field
    of view. Plain colours, no textures: every peer shades a lit, shadowed Blinn-Phong (or its
    nearest) surface, so the comparison is of the passes, not of material features. The ground
    receives shadows but casts none (it has nothing below it to shadow): sjena and the raw floor
    leave it out of the depth pass; Panda3D and pygfx, which draw their maps with front faces
    culled, leave it out too; pyrender draws every mesh into its map."""
    from sjena import Camera, Material, Node, Scene, ShadowSettings, SpotLight
    from sjena.geometry.primitives import cube, plane
    from sjena.scene import transforms as tf

    ground = Node(plane((20.0, 20.0)), Material(diffuse=(0.7, 0.7, 0.7), specular=(0.1,) * 3,
                                                 shininess=16.0, name="ground"),
                  casts_shadows=False, name="ground")
    spots = ((0.0, 0.0), (2.5, 1.0), (-2.0, 2.0), (1.0, -2.5), (-2.5, -1.5))
    cubes = [Node(cube(1.0), Material(diffuse=(0.8, 0.35, 0.2), specular=(0.4,) * 3,
                                      shininess=48.0, name=f"cube{k}"),
                  transform=tf.translation((x, 0.5, z)), name=f"cube{k}")
             for k, (x, z) in enumerate(spots)]
    light = SpotLight.aimed((4.0, 8.0, 4.0), (0.0, 0.0, 0.0), inner_cone_deg=30.0,
                            outer_cone_deg=35.0, shadow=ShadowSettings(map_size=2048),
                            name="spot")
    camera = Camera(eye=(10.0, 7.0, 10.0), target=(0.0, 0.5, 0.0), fov_y_deg=45.0, near=0.1,
                    far=60.0)
    return Scene([ground, *cubes], [light], camera, name="peers")
