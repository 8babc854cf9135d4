"""A short GPU smoke benchmark: `shadows` at 640x480 and 1920x1080 (render() and render_many),
the 1080p frame with its shadow map re-rendered, and N instanced brick cubes under a spot light
(N = 1k .. 1M, map re-rendered every frame). The README's first H100 figures were measured with
it; benchmarks/run.py is the full suite. Run: PYTHONPATH=src python benchmarks/gpu_smoke.py
"""

import dataclasses
import time

import numpy as np

import sjena
from sjena.geometry.primitives import cube, plane
from sjena.scene.model import Camera, Material, Node, Scene, SpotLight
from sjena.scenes.builtin import shadows
from sjena.textures.procedural import brick_textures


def say(*args):
    print(*args, flush=True)


def shadows_rows(r: sjena.Renderer) -> None:
    sc = shadows()
    for size in [(640, 480), (1920, 1080)]:
        for _ in range(5):
            r.render(sc, size)
        gpu, n = [], 100
        t = time.perf_counter()
        for _ in range(n):
            r.render(sc, size)
            gpu.append(r.last_stats.gpu_ms)
        dt = (time.perf_counter() - t) / n
        say(size, "render()+readback fps", round(1 / dt, 1), "gpu ms median",
            round(float(np.median(gpu)), 4), "cpu ms", round(r.last_stats.cpu_ms, 3))
        cams = [dataclasses.replace(sc.camera, eye=(10 * np.cos(a), 7, 10 * np.sin(a)))
                for a in np.linspace(0, 6, 2000)]
        t = time.perf_counter()
        frames = sum(1 for _ in r.render_many(sc, cams, size))
        say(size, "render_many fps", round(frames / (time.perf_counter() - t), 1))
    gpu = []
    for k in range(70):  # the light nudged every frame: the depth pass runs every frame
        sc.lights[0].position = (-6.0, 6.0 + 0.001 * k, 4.0)
        r.render(sc, (1920, 1080))
        gpu.append(r.last_stats.gpu_ms)
    say("1080p, shadow map re-rendered each frame: gpu ms median",
        round(float(np.median(gpu[20:])), 4))


def many_rows(r: sjena.Renderer) -> None:
    color, normal = brick_textures(512)
    rng = np.random.default_rng(0)
    for n in [1000, 10000, 100000, 1000000]:
        m = np.tile(np.eye(4), (n, 1, 1))
        side = np.sqrt(n) * 1.5
        m[:, 0, 3] = rng.uniform(-side / 2, side / 2, n)
        m[:, 2, 3] = rng.uniform(-side / 2, side / 2, n)
        m[:, 1, 3] = 0.5
        ground = Node(plane((side * 1.2, side * 1.2)), Material(), casts_shadows=False)
        cubes = Node(cube(1.0), Material(color_map=color, normal_map=normal), instances=m)
        light = SpotLight.aimed((side * 0.3, side * 0.6, side * 0.2), (0, 0, 0),
                                outer_cone_deg=60)
        cam = Camera(eye=(side * 0.5, side * 0.3, side * 0.5), target=(0, 0, 0), far=side * 4)
        scene = Scene([ground, cubes], [light], cam)
        fbo = r.ctx.simple_framebuffer((1920, 1080))
        for _ in range(3):
            r.render_to(fbo, scene)
        r.ctx.finish()
        frames, stats = 30, []
        t = time.perf_counter()
        for k in range(frames):
            scene.lights[0].position = (side * 0.3, side * 0.6 + 1e-3 * k, side * 0.2)
            stats.append(r.render_to(fbo, scene))
        r.ctx.finish()
        dt = (time.perf_counter() - t) / frames
        say("many", n, "fps (shadow re-rendered each frame)", round(1 / dt, 1), "gpu ms",
            round(float(np.median([s.gpu_ms for s in stats])), 3))
        fbo.release()


if __name__ == "__main__":
    renderer = sjena.Renderer()
    say(renderer.info.renderer)
    shadows_rows(renderer)
    many_rows(renderer)
