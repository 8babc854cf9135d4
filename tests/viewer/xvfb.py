"""Test helpers for the viewer: a private Xvfb display, xdotool input and xwd screen grabs."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
from contextlib import contextmanager

import numpy as np

#: Debian packages these helpers run (scripts/setup.sh installs them).
PACKAGES = "xvfb xdotool x11-apps"


@contextmanager
def display():
    """A display to open windows on: $DISPLAY if set, else a fresh Xvfb (killed afterwards).

    Yields the display name, or None when there is none and Xvfb is unavailable (or
    SJENA_NO_XVFB=1 says to act as if it were).
    """
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    if os.environ.get("SJENA_NO_XVFB") == "1" or shutil.which("Xvfb") is None:
        yield None
        return
    # -displayfd: Xvfb picks a free display number itself and writes it once it accepts
    # connections, so there is no race for a number and no polling for the socket.
    read_end, write_end = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(write_end), "-screen", "0", "1280x800x24",
                             "-nolisten", "tcp"], pass_fds=(write_end,),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write_end)
    try:
        with os.fdopen(read_end) as f:
            number = f.readline().strip()
        if not number:
            raise RuntimeError(f"Xvfb exited ({proc.wait(5)}) without opening a display")
        yield f":{number}"
    finally:
        proc.terminate()
        proc.wait(10)


def xdotool(disp: str, *args) -> str:
    out = subprocess.run(["xdotool", *map(str, args)], env={**os.environ, "DISPLAY": disp},
                         capture_output=True, text=True, timeout=30, check=True)
    return out.stdout


def grab_window(disp: str, window_id: str) -> np.ndarray:
    """The window's pixels as the X server holds them, (H, W, 3) uint8, via xwd."""
    data = subprocess.run(["xwd", "-id", window_id, "-silent"], env={**os.environ,
                          "DISPLAY": disp}, capture_output=True, timeout=30, check=True).stdout
    return parse_xwd(data)


def parse_xwd(data: bytes) -> np.ndarray:
    """Decode a 24/32-bit TrueColor XWD image (what xwd writes for Xvfb's 24-bit screen)."""
    fields = struct.unpack(">25I", data[:100])
    header_size, width, height = fields[0], fields[4], fields[5]
    byte_order, bits_per_pixel, bytes_per_line = fields[7], fields[11], fields[12]
    red_mask, green_mask, blue_mask, ncolors = fields[14], fields[15], fields[16], fields[19]
    if bits_per_pixel != 32:
        raise ValueError(f"xwd: expected 32 bits per pixel, got {bits_per_pixel}")
    start = header_size + 12 * ncolors  # the colour map follows the header
    rows = np.frombuffer(data, dtype="<u4" if byte_order == 0 else ">u4", count=height *
                         bytes_per_line // 4, offset=start).reshape(height, bytes_per_line // 4)
    px = rows[:, :width]
    out = np.empty((height, width, 3), dtype=np.uint8)
    for i, mask in enumerate((red_mask, green_mask, blue_mask)):
        shift = (mask & -mask).bit_length() - 1
        out[:, :, i] = (px & mask) >> shift
    return out
