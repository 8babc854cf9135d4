"""Render a fixed set of frames and check that a change left every byte of them as it was.

    python scripts/render_identity.py --out /tmp/before          # render and store
    python scripts/render_identity.py --against /tmp/before      # render and compare

The set: the built-in scenes ``shadows``, ``cubes``, ``sun`` and ``lamp`` at 640x480 with a
default :class:`sjena.Renderer`, every AOV, both pipelines (``raster`` and ``compute``, where
the context has OpenGL 4.5) and on ``shadows`` all five shadow filters; then the frames of
``render_many`` over a short orbit and the maps of ``shadow_maps``. The frames are rendered in
one fixed order by one renderer, so that its caches (shadow maps, programs, incremental scene
sync) are exercised the same way on both sides of a change. Each frame is stored as ``.npy``;
``--against`` renders the set again and lists every frame whose bytes differ (exit 1) or
that is missing (exit 1). Meant for refactors that must not change output; a change that
means to change pixels regenerates the stored set.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np

SIZE = (640, 480)
SCENES = ("shadows", "cubes", "sun", "lamp")
FILTERS = ("hard", "pcf", "poisson", "pcss", "evsm")


def _with_filter(scene, name: str):
    for light in scene.lights:
        light.shadow = dataclasses.replace(light.shadow, filter=name)
    return scene


def frames() -> Iterator[tuple[str, np.ndarray]]:
    """(name, array) of every frame of the set, in order."""
    import sjena
    from sjena.render import visibility_buffer

    r = sjena.Renderer()
    pipelines = ["raster"]
    if r.ctx.version_code >= visibility_buffer.MIN_GL_VERSION:
        pipelines.append("compute")
    aovs = [a.name.lower() for a in sjena.AOV]
    for scene_name in SCENES:
        filters = FILTERS if scene_name == "shadows" else (None,)
        for f in filters:
            scene = sjena.load_scene(scene_name)
            if f is not None:
                _with_filter(scene, f)
            for pipeline in pipelines:
                for aov in aovs:
                    name = f"{scene_name}_{f or 'default'}_{pipeline}_{aov}"
                    yield name, r.render(scene, SIZE, aov=aov, pipeline=pipeline)
    for scene_name in ("shadows", "cubes"):
        scene = sjena.load_scene(scene_name)
        cam = scene.camera
        cams = [dataclasses.replace(cam, eye=tuple(np.asarray(cam.eye) + (0.3 * k, 0.0, 0.0)))
                for k in range(4)]
        for pipeline in pipelines:
            for aov in ("color", "depth"):
                for k, img in enumerate(r.render_many(scene, cams, SIZE, aov=aov,
                                                      pipeline=pipeline)):
                    yield f"many_{scene_name}_{pipeline}_{aov}_{k}", img
    for scene_name in SCENES:
        scene = sjena.load_scene(scene_name)
        for i in range(len(scene.lights)):
            try:
                maps = r.shadow_maps(scene, i)
            except sjena.InputError:
                continue  # a light without maps
            for k, m in enumerate(maps):
                yield f"maps_{scene_name}_{i}_{k}", m
    r.release()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--out", type=Path, help="folder to store the frames in")
    g.add_argument("--against", type=Path, help="folder of stored frames to compare with")
    args = p.parse_args(argv)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        n = 0
        for name, img in frames():
            np.save(args.out / f"{name}.npy", img)
            n += 1
        print(f"stored {n} frames in {args.out}")
        return 0
    stored = {p.stem for p in args.against.glob("*.npy")}
    differ, seen = [], set()
    for name, img in frames():
        seen.add(name)
        path = args.against / f"{name}.npy"
        if not path.exists():
            differ.append(f"{name}: not stored")
            continue
        ref = np.load(path)
        if ref.dtype != img.dtype or ref.shape != img.shape or ref.tobytes() != img.tobytes():
            bad = -1 if ref.shape != img.shape else int(np.count_nonzero(
                (ref != img).reshape(ref.shape[0], ref.shape[1], -1).any(axis=-1)))
            differ.append(f"{name}: differs ({bad} pixels)")
    differ += [f"{name}: stored, not rendered" for name in sorted(stored - seen)]
    for line in differ:
        print(line)
    print(f"{len(seen)} frames rendered, {len(differ)} differ from {args.against}")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
