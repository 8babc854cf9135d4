"""The worker side of ``peers.py``: one renderer per process, driven over stdin/stdout.

Every peer (sjena, the raw floor, Panda3D, pyrender, pygfx) runs in a process of its own, in its
own environment, and stays up for the whole comparison, so that start-up, shader compiles and
first-frame uploads happen once and are never timed, and so that the rounds can interleave the
renderers without restarting any. This module is what each worker script calls: stdlib and
numpy only (it is imported by Python environments that have neither sjena nor moderngl).

Requests are JSON lines on stdin; each reply is one JSON line on stdout after the marker
``REPLY_MARK`` (the renderers print their own chatter on stdout: Panda3D lists its display
pipes there). Requests:

    {"op": "measure", "mode": M, "size": [W, H], "budget_s": S, "min_frames": N}
        frames of mode M at W x H (the renderer built on first use and warmed up by
        ``WARMUP_FRAMES`` untimed frames), the camera moving along the exported orbit, until
        S seconds and at least N frames have passed. Reply: fps, frames, seconds, median ms.
    {"op": "png", "mode": M, "size": [W, H], "path": P}
        the frame of the first camera after the warm-up, saved as a PNG at P.
    {"op": "info"}  versions and the GL/Vulkan renderer.
    {"op": "quit"}
"""

from __future__ import annotations

import json
import sys
import time
import traceback
from collections.abc import Callable, Iterator
from typing import Protocol

import numpy as np

REPLY_MARK = "@@peer-reply "
#: Untimed frames before a renderer's first measurement: shader compiles, uploads, and Panda3D's
#: shadow buffer, which it creates during the first frame that asks for it (so that frame has
#: no shadow).
WARMUP_FRAMES = 3


class Peer(Protocol):
    """One renderer at one size. ``frames(mode)`` yields one (H, W, 3 or 4) uint8 array per
    frame, each rendered and read back into numpy, the k-th from camera k (cycled)."""

    def frames(self, mode: str) -> Iterator[np.ndarray]: ...


def measure(peer: Peer, mode: str, budget_s: float, min_frames: int) -> dict:
    """Frames of ``mode`` until ``budget_s`` seconds and ``min_frames`` frames have passed,
    after one untimed frame: whatever the previous measurement left to redo (sjena, say, keeps
    one shadow atlas per renderer, so after another size's scene or the nudged light of
    ``map_every_frame`` its first frame redraws the map) is done before the clock starts."""
    it = peer.frames(mode)
    next(it)
    times = []
    t0 = last = time.perf_counter()
    for _img in it:
        now = time.perf_counter()
        times.append(now - last)
        last = now
        if len(times) >= min_frames and now - t0 >= budget_s:
            break
    it.close()
    elapsed = time.perf_counter() - t0
    return {"fps": len(times) / elapsed, "frames": len(times), "seconds": elapsed,
            "frame_ms_median": float(np.median(times) * 1e3)}


def warm_up(peer: Peer, mode: str) -> None:
    """``WARMUP_FRAMES`` untimed frames of ``mode``."""
    it = peer.frames(mode)
    for _ in range(WARMUP_FRAMES):
        next(it)
    it.close()


def first_frame(peer: Peer, mode: str) -> np.ndarray:
    """The frame of the first camera (a fresh ``frames`` iterator starts there)."""
    it = peer.frames(mode)
    img = next(it)
    it.close()
    return img


def save_png(img: np.ndarray, path: str) -> None:
    from PIL import Image

    Image.fromarray(np.ascontiguousarray(img[..., :3])).save(path)


def serve(make: Callable[[tuple[int, int]], Peer], info: Callable[[], dict]) -> int:
    """Answer requests until ``quit`` or the end of stdin. ``make(size)`` builds the renderer
    for one size (kept for the later requests); ``info()`` describes the renderer."""
    peers: dict[tuple[int, int], Peer] = {}
    warm: set[tuple[tuple[int, int], str]] = set()

    def get(req: dict) -> Peer:
        size = (int(req["size"][0]), int(req["size"][1]))
        mode = req.get("mode", "default")
        if size not in peers:
            peers[size] = make(size)
        if (size, mode) not in warm:  # each mode's first frames (its buffers, its programs)
            warm_up(peers[size], mode)
            warm.add((size, mode))
        return peers[size]

    for line in sys.stdin:
        if not line.strip():
            continue
        req = json.loads(line)
        try:
            op = req["op"]
            if op == "quit":
                reply = {"ok": True}
            elif op == "info":
                reply = {"ok": True, **info()}
            elif op == "measure":
                peer = get(req)
                reply = {"ok": True, **measure(peer, req.get("mode", "default"),
                                               float(req["budget_s"]), int(req["min_frames"]))}
                if hasattr(peer, "extra"):  # what the frames did (sjena: maps re-rendered)
                    reply.update(peer.extra())
            elif op == "png":
                img = first_frame(get(req), req.get("mode", "default"))
                save_png(img, req["path"])
                reply = {"ok": True, "shape": list(img.shape)}
            else:
                reply = {"ok": False, "error": f"unknown op {op!r}"}
        except Exception:  # the orchestrator prints it; the worker stays up for the next
            reply = {"ok": False, "error": traceback.format_exc()[-3000:]}
        sys.stdout.write(REPLY_MARK + json.dumps(reply) + "\n")
        sys.stdout.flush()
        if req.get("op") == "quit":
            break
    return 0


def main(description: str, make: Callable[[dict, dict, tuple[int, int]], Peer],
         info: Callable[[], dict], argv=None) -> int:
    """A peer's command line: ``--serve`` answers peers.py; otherwise one measurement at
    ``--size`` printed as a JSON line (``--png``: its first frame too). ``make(meta, arrays,
    size)`` builds the renderer from common.export_scene's files."""
    import argparse

    from common import load_export

    p = argparse.ArgumentParser(description=description)
    p.add_argument("scene", help="scene.json written by common.export_scene")
    p.add_argument("--size", default="640x480")
    p.add_argument("--budget-s", type=float, default=3.0)
    p.add_argument("--png", default=None, help="write the first camera's frame here")
    p.add_argument("--serve", action="store_true", help="answer peers.py's requests")
    a = p.parse_args(argv)
    meta, arrays = load_export(a.scene)
    if a.serve:
        return serve(lambda size: make(meta, arrays, size), info)
    size = tuple(int(v) for v in a.size.lower().split("x"))
    peer = make(meta, arrays, size)
    warm_up(peer, "default")
    if a.png:
        save_png(first_frame(peer, "default"), a.png)
    print(json.dumps({**info(), **measure(peer, "default", a.budget_s, 3)}))
    return 0
