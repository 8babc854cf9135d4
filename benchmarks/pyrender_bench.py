"""pyrender 0.1.45 on the scene that ``common.export_scene`` wrote: headless frames per second
with readback, for comparison with sjena.

Runs in pyrender's own environment (numpy < 2, PyOpenGL, PYOPENGL_PLATFORM=egl; ``run.py``
makes it), never in sjena's: it imports only numpy, pyrender and ``common`` (stdlib + numpy).
The scene is the same meshes (world transforms, uvs already scaled as sjena scales them, sjena's
tangents), colour and normal maps as base-colour and normal textures of metallic-roughness
materials, the spot light (cones, pose) with pyrender's spot shadows (a 2048 map, re-rendered
every frame, as pyrender does) and the same cameras. ``OffscreenRenderer.render`` reads colour
and depth back into numpy each frame. Prints one JSON line::

    python pyrender_bench.py SCENE.json --size 640x480 --frames 100 [--png out.png]
    python pyrender_bench.py SCENE.json --serve    # benchmarks/peers.py's worker protocol
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
# pyrender imports pyglet for its Viewer class; pyglet's default platform loads X11 libraries
# (libXrender), which a GPU server need not have: its EGL "headless" platform needs none.
os.environ.setdefault("PYGLET_HEADLESS", "true")

import numpy as np  # noqa: E402

from common import load_export, look_at  # noqa: E402


def build(meta: dict, arrays: dict, size: tuple[int, int]):
    import pyrender

    light = meta["light"]
    # pyrender gamma-encodes what it shades (mesh.frag) but clears to bg_color as given: the
    # background's sRGB value, as the other renderers write it.
    bg = [12.92 * c if c <= 0.0031308 else 1.055 * c ** (1 / 2.4) - 0.055
          for c in meta["background"]]
    scene = pyrender.Scene(bg_color=[*bg, 1.0], ambient_light=np.asarray(light["ambient"]))
    for obj in meta["objects"]:
        k = obj["key"]
        textures = {}
        for slot, gl_name in (("color_map", "baseColorTexture"), ("normal_map", "normalTexture")):
            if obj[slot]:
                data = arrays[obj[slot]]
                channels = {1: "R", 2: "RG", 3: "RGB", 4: "RGBA"}[data.shape[2]]
                textures[gl_name] = pyrender.Texture(source=data, source_channels=channels)
        material = pyrender.MetallicRoughnessMaterial(
            baseColorFactor=[*obj["diffuse"], 1.0], metallicFactor=0.0,
            roughnessFactor=float(np.clip(1.0 - obj["shininess"] / 128.0, 0.2, 1.0)),
            **textures)
        prim = pyrender.Primitive(positions=arrays[f"{k}_positions"],
                                  normals=arrays[f"{k}_normals"],
                                  tangents=arrays[f"{k}_tangents"],
                                  texcoord_0=arrays[f"{k}_uvs"],
                                  indices=arrays[f"{k}_indices"], material=material)
        mesh = pyrender.Mesh([prim])
        for world in arrays[f"{k}_world"]:
            scene.add(mesh, pose=world)
    p, d = np.asarray(light["position"]), np.asarray(light["direction"])
    up = (0.0, 1.0, 0.0) if abs(d[1]) < 0.99 else (1.0, 0.0, 0.0)
    distance = float(np.linalg.norm(p))
    # pyrender's lights fall off with distance squared and its diffuse term carries 1/pi:
    # this intensity makes the lit ground about as bright as sjena's (no falloff).
    spot = pyrender.SpotLight(color=np.asarray(light["diffuse"]),
                              intensity=math.pi * distance**2,
                              innerConeAngle=math.radians(light["inner_cone_deg"]),
                              outerConeAngle=math.radians(light["outer_cone_deg"]))
    scene.add(spot, pose=np.linalg.inv(look_at(p, p + d, up)))
    w, h = size
    c0 = meta["cameras"][0]
    cam = pyrender.PerspectiveCamera(yfov=math.radians(c0["fov_y_deg"]), aspectRatio=w / h,
                                     znear=c0["near"], zfar=c0["far"])
    cam_node = scene.add(cam, pose=np.eye(4))
    poses = [np.linalg.inv(look_at(c["eye"], c["target"], c["up"])) for c in meta["cameras"]]
    return scene, cam_node, poses


class PyrenderPeer:
    """The exported scene in an OffscreenRenderer of ``size`` (``peers.py``'s protocol)."""

    def __init__(self, meta: dict, arrays: dict, size: tuple[int, int]):
        import pyrender

        self.scene, self.cam_node, self.poses = build(meta, arrays, size)
        self.r = pyrender.OffscreenRenderer(*size)
        self.flags = pyrender.RenderFlags.SHADOWS_SPOT

    def frames(self, mode: str = "default"):
        k = 0
        while True:
            self.scene.set_pose(self.cam_node, self.poses[k % len(self.poses)])
            color, _depth = self.r.render(self.scene, flags=self.flags)
            yield color
            k += 1


def info() -> dict:
    import OpenGL
    import pyrender
    from OpenGL import GL

    return {"renderer": "pyrender", "version": pyrender.__version__,
            "pyopengl": OpenGL.__version__, "numpy": np.__version__,
            "python": sys.version.split()[0],
            # None before the first OffscreenRenderer has made a context
            "gl_renderer": (GL.glGetString(GL.GL_RENDERER) or b"").decode() or None,
            "readback": "colour (H, W, 3) uint8 and depth (H, W) float32, every frame",
            "shadow_map": "pyrender's own 2048 spot map, re-rendered every frame"}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("scene", help="scene.json written by common.export_scene")
    p.add_argument("--size", default="640x480")
    p.add_argument("--frames", type=int, default=100)
    p.add_argument("--budget-s", type=float, default=None,
                   help="stop after this many seconds (at least 3 frames)")
    p.add_argument("--png", default=None, help="write the first frame here")
    p.add_argument("--serve", action="store_true",
                   help="answer peers.py's requests (peer_worker.py) instead")
    a = p.parse_args(argv)
    if a.serve:
        import peer_worker

        meta, arrays = load_export(a.scene)
        return peer_worker.serve(lambda size: PyrenderPeer(meta, arrays, size), info)
    size = tuple(int(v) for v in a.size.lower().split("x"))
    import OpenGL
    import pyrender

    meta, arrays = load_export(a.scene)
    scene, cam_node, poses = build(meta, arrays, size)
    t = time.perf_counter()
    r = pyrender.OffscreenRenderer(*size)
    flags = pyrender.RenderFlags.SHADOWS_SPOT
    scene.set_pose(cam_node, poses[0])
    color, _ = r.render(scene, flags=flags)
    first_s = time.perf_counter() - t
    if a.png:
        from PIL import Image

        Image.fromarray(color).save(a.png)
    for k in range(2):  # warm-up
        scene.set_pose(cam_node, poses[k % len(poses)])
        r.render(scene, flags=flags)
    times = []
    t0 = time.perf_counter()
    for k in range(a.frames):
        t = time.perf_counter()
        scene.set_pose(cam_node, poses[k % len(poses)])
        color, depth = r.render(scene, flags=flags)
        times.append(time.perf_counter() - t)
        if a.budget_s is not None and k >= 2 and time.perf_counter() - t0 > a.budget_s:
            break
    total = time.perf_counter() - t0
    from OpenGL import GL

    out = {"fps": len(times) / total, "frames": len(times),
           "frame_ms_median": float(np.median(times) * 1e3), "first_frame_s": first_s,
           "pyrender": pyrender.__version__, "pyopengl": OpenGL.__version__,
           "numpy": np.__version__, "python": sys.version.split()[0],
           "gl_renderer": GL.glGetString(GL.GL_RENDERER).decode(),
           "readback": "colour (H, W, 3) uint8 and depth (H, W) float32, every frame",
           "shadow_map": "pyrender's own 2048 spot map, re-rendered every frame"}
    r.delete()
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
