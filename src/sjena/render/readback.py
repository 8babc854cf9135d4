"""Readback: the renderer's own targets, and their pixels into numpy arrays.

One job: what ``Renderer.render`` and ``Renderer.render_many`` add to ``render_to``. Arrays come
out as the API documents them: row 0 at the top (GL's first row is the bottom), (H, W, 3) uint8
for colour, float32 (H, W, 3) for the vector AOVs and (H, W) for the scalar ones.

* :class:`RenderTargets`: the offscreen framebuffers the renderer draws into for its own
  callers, one per (width, height, colour or float), colour attachments as textures (the
  compute pipeline writes them as images). Only these may get the compute pipeline under
  ``Pipeline.AUTO`` (:meth:`RenderTargets.owns`).
* :func:`read_pixels`: a synchronous read of a target.
* :func:`pipelined`: ``render_many``'s frames: frame n is read into one of two pixel buffers
  (asynchronously, ``fbo.read_into``) while frame n + 1 renders, then mapped and copied.
"""

from __future__ import annotations

import contextlib
import weakref
from collections.abc import Callable, Iterator

import moderngl
import numpy as np

from ..errors import GPUError, InputError
from ..scene.model import Camera, Scene
from ..scene.settings import AOV

#: Components per pixel of the AOVs with more than one (the rest have one).
_COMPONENTS = {AOV.COLOR: 3, AOV.NORMAL: 3, AOV.TANGENT: 3, AOV.POSITION: 3, AOV.UV: 2,
               AOV.ALBEDO: 3, AOV.NORMAL_VIEW: 3}


def components(aov: AOV) -> int:
    """Components an AOV's array has per pixel."""
    return _COMPONENTS.get(aov, 1)


class RenderTargets:
    """The renderer's own offscreen targets, kept per (width, height, colour or float)."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._targets: dict[tuple, moderngl.Framebuffer] = {}
        self._own: weakref.WeakSet = weakref.WeakSet()

    def get(self, w: int, h: int, color: bool) -> moderngl.Framebuffer:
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
            self._own.add(fbo)
        return fbo

    def owns(self, fbo: moderngl.Framebuffer) -> bool:
        """Whether ``fbo`` is one of these targets (not a caller's framebuffer)."""
        return fbo in self._own

    def release(self) -> None:
        for fbo in self._targets.values():
            for a in [*fbo.color_attachments, fbo.depth_attachment]:
                if a is not None:
                    a.release()
            fbo.release()
        self._targets.clear()


def read_pixels(fbo: moderngl.Framebuffer, aov: AOV) -> np.ndarray:
    """``fbo``'s colour attachment as the array the AOV's documentation promises."""
    w, h = fbo.size
    if aov is AOV.COLOR:
        raw = fbo.read(components=3, dtype="f1", alignment=1)
        img = np.frombuffer(raw, dtype=np.uint8).reshape(h, w, 3)
    else:
        comps = components(aov)
        raw = fbo.read(components=comps, dtype="f4")
        img = np.frombuffer(raw, dtype=np.float32).reshape(h, w, comps)
        if comps == 1:
            img = img[:, :, 0]
    return np.ascontiguousarray(img[::-1])  # GL's first row is the bottom


def pipelined(ctx: moderngl.Context, current: Callable[[], contextlib.AbstractContextManager],
              render: Callable[[], object], scene: Scene, cameras: Iterator,
              fbo: moderngl.Framebuffer, aov: AOV) -> Iterator[np.ndarray]:
    """The frames of ``scene`` seen from each of ``cameras``, as arrays, in order; ``render()``
    draws one frame of ``scene`` into ``fbo`` (its camera set here), ``current()`` makes the
    renderer's context current. Nothing is made on the GPU before the first frame is asked
    for, so a generator never started leaves nothing behind. The scene's own camera is put
    back after the last frame, or when the frames are abandoned early."""
    w, h = fbo.size
    color = aov is AOV.COLOR
    comps = components(aov)
    dtype, itemsize = ("f1", 1) if color else ("f4", 4)
    nbytes = w * h * comps * itemsize
    with current():
        # moderngl's DYNAMIC_DRAW usage: GL_STREAM_READ buffers (made through EGL) measured
        # no faster on the H100 (benchmarks/gpu_probe.py, docs/performance.md).
        pbos = [ctx.buffer(reserve=nbytes, dynamic=True) for _ in range(2)]
    original = scene.camera
    pending: list[int] = []

    def take(k: int) -> np.ndarray:
        img = np.empty((h, w, comps), dtype=np.uint8 if color else np.float32)
        with current():
            pbos[k].read_into(img)
        img = img[::-1]
        return np.ascontiguousarray(img[:, :, 0] if comps == 1 else img)

    try:
        for n, cam in enumerate(cameras):
            if not isinstance(cam, Camera):
                raise InputError(f"cameras[{n}]: expected a sjena Camera, got "
                                 f"{type(cam).__name__}")
            scene.camera = cam
            with current():
                render()
                fbo.read_into(pbos[n % 2], components=comps, dtype=dtype, alignment=1)
            pending.append(n % 2)
            if len(pending) == 2:
                yield take(pending.pop(0))
        while pending:
            yield take(pending.pop(0))
    finally:
        scene.camera = original
        with current():
            for b in pbos:
                b.release()
