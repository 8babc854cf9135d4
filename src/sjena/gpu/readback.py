"""Pixel-pack buffers for asynchronous readback (``Renderer.render_many``).

moderngl creates every buffer with ``GL_STATIC_DRAW`` or ``GL_DYNAMIC_DRAW`` usage. Those hints
say the GPU reads the data, so a driver may keep such a buffer in video memory, and mapping it
for the CPU then costs a synchronous transfer. For a buffer the CPU maps after every frame, the
OpenGL spec's usage is ``GL_STREAM_READ``: "specified once by reading data from the GL, and
queried at most a few times by the application" (OpenGL 4.6 core profile, section 6.2,
``BufferData``). moderngl has no way to ask for it, so where sjena owns an EGL context the
buffer is allocated here, through ``eglGetProcAddress``'s ``glBufferData``, and wrapped as a
moderngl Buffer (``Context.external_buffer``); anywhere else (a window's context, whose loader
need not be EGL's) it is moderngl's own ``dynamic`` buffer. benchmarks/gpu_probe.py's readback
rows time both kinds.
"""

from __future__ import annotations

import ctypes
import ctypes.util
from functools import cache

import moderngl

GL_PIXEL_PACK_BUFFER = 0x88EB
GL_STREAM_READ = 0x88E1


@cache
def _gl() -> tuple | None:
    """glGenBuffers, glBindBuffer, glBufferData, glDeleteBuffers from EGL, or None."""
    try:
        egl = ctypes.CDLL(ctypes.util.find_library("EGL") or "libEGL.so.1")
    except OSError:
        return None
    get = egl.eglGetProcAddress
    get.restype = ctypes.c_void_p
    get.argtypes = [ctypes.c_char_p]
    uint, names = ctypes.c_uint, ctypes.POINTER(ctypes.c_uint)
    signatures = {b"glGenBuffers": (ctypes.c_int, names), b"glBindBuffer": (uint, uint),
                  b"glBufferData": (uint, ctypes.c_ssize_t, ctypes.c_void_p, uint),
                  b"glDeleteBuffers": (ctypes.c_int, names)}
    out = []
    for name, args in signatures.items():
        addr = get(name)
        if not addr:
            return None
        out.append(ctypes.CFUNCTYPE(None, *args)(addr))
    return tuple(out)


class ReadbackBuffer:
    """A buffer to ``Framebuffer.read_into`` and then ``read_into`` numpy from: ``GL_STREAM_READ``
    on an EGL context sjena created (``stream_read=True``), else moderngl's dynamic buffer."""

    def __init__(self, ctx: moderngl.Context, nbytes: int, stream_read: bool):
        self._name = None
        fns = _gl() if stream_read else None
        if fns is None:
            self.buffer = ctx.buffer(reserve=nbytes, dynamic=True)
            return
        gen, bind, data, self._delete = fns
        name = ctypes.c_uint(0)
        gen(1, ctypes.byref(name))
        bind(GL_PIXEL_PACK_BUFFER, name.value)
        data(GL_PIXEL_PACK_BUFFER, nbytes, None, GL_STREAM_READ)
        bind(GL_PIXEL_PACK_BUFFER, 0)  # moderngl binds what it reads into itself
        self._name = name
        self.buffer = ctx.external_buffer(name.value, nbytes)

    def release(self) -> None:
        """Free it (an external buffer's GL name is not moderngl's to delete)."""
        self.buffer.release()
        if self._name is not None:
            self._delete(1, ctypes.byref(self._name))
            self._name = None
