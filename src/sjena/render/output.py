"""Writing frames and AOVs to files: atomically, in the formats the docs promise.

PNG: colour as 8-bit sRGB RGB; visibility and shadow depths as 16-bit grey (65535 = 1); normals
and tangents as 16-bit RGB of (n + 1) / 2; depth as 16-bit grey of depth / far (65535 = the
camera's far plane); cascade indices as 8-bit colours (:data:`CASCADE_COLORS`). NPY: the
float32 array itself, unquantised. Every file is written to a temporary name in the target folder
and renamed, so no reader ever sees half a file and a failure leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path

import numpy as np
import png
from PIL import Image

from ..errors import InputError, OutputError

FORMATS = (".png", ".npy")
#: Cascade debug colours: none (black), then cascades 0..3 (red, green, blue, yellow).
CASCADE_COLORS = np.array([(0, 0, 0), (230, 60, 50), (60, 190, 70), (60, 110, 230),
                           (235, 200, 40)], dtype=np.uint8)


def check_output_path(path: str | os.PathLike) -> Path:
    """Fail early, before rendering, if ``path`` cannot be written as an image."""
    p = Path(path)
    if p.suffix.lower() not in FORMATS:
        raise InputError(f"{p}: unsupported output format {p.suffix or '(none)'!r}; "
                         f"use one of {', '.join(FORMATS)}")
    return check_writable(p, "a file name ending in .png or .npy")


def check_writable(path: str | os.PathLike, want: str = "a file name") -> Path:
    """Fail early, before any long work, if the file ``path`` cannot be written."""
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise OutputError(f"{p}: is a directory; give {want}")
    if not folder.is_dir():
        raise OutputError(f"{p}: folder {folder} does not exist; create it first")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{p}: folder {folder} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise OutputError(f"{p}: exists and is not writable")
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def write_atomic(path: str | os.PathLike, data: bytes) -> None:
    p = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    except OSError as e:
        raise OutputError(f"{p}: cannot write ({e.strerror})") from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual file mode
        os.replace(tmp, p)
    except OSError as e:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise OutputError(f"{p}: cannot write ({e.strerror})") from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def encode(array: np.ndarray, aov: str, suffix: str, far: float = 100.0) -> bytes:
    """File bytes of a rendered ``aov`` for the format of ``suffix``."""
    a = np.asarray(array)
    if suffix == ".npy":
        buf = io.BytesIO()
        np.save(buf, a.astype(np.float32) if aov != "color" else a)
        return buf.getvalue()
    buf = io.BytesIO()
    if aov == "color":
        Image.fromarray(np.ascontiguousarray(a, dtype=np.uint8)).save(buf, format="PNG")
        return buf.getvalue()
    if aov == "cascade":  # index -> a colour per cascade, black where none
        idx = np.round(a).astype(int)
        rgb = CASCADE_COLORS[np.clip(idx, -1, len(CASCADE_COLORS) - 2) + 1]
        Image.fromarray(rgb.astype(np.uint8)).save(buf, format="PNG")
        return buf.getvalue()
    if aov in ("normal", "tangent"):
        q = np.round((np.clip(a, -1, 1) + 1) * 0.5 * 65535).astype(np.uint16)
        planes = 3
    elif aov == "depth":
        q = np.round(np.clip(a / far, 0, 1) * 65535).astype(np.uint16)
        planes = 1
    else:  # visibility and other [0, 1] scalars
        q = np.round(np.clip(a, 0, 1) * 65535).astype(np.uint16)
        planes = 1
    h, w = q.shape[:2]
    # Pillow cannot write 16-bit RGB PNGs; pypng can, for grey and RGB alike.
    png.Writer(w, h, greyscale=planes == 1, bitdepth=16).write(buf, q.reshape(h, w * planes))
    return buf.getvalue()


def save(path: str | os.PathLike, array: np.ndarray, aov: str = "color", far: float = 100.0
         ) -> Path:
    p = check_output_path(path)
    write_atomic(p, encode(array, aov, p.suffix.lower(), far))
    return p
