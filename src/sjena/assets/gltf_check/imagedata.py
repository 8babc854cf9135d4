"""What an image's first bytes say: its format (the signatures of glTF 2.0 "Images", and of
WebP and KTX2 for EXT_texture_webp and KHR_texture_basisu), its size, and whether its header is
whole. Only the headers are read; decoding the pixels is the importer's job."""

from __future__ import annotations

import struct
from dataclasses import dataclass

PNG = b"\x89PNG\r\n\x1a\n"
JPEG = b"\xff\xd8\xff"
KTX2 = b"\xabKTX 20\xbb\r\n\x1a\n"


@dataclass(frozen=True)
class Header:
    media_type: str | None  # None: not a format glTF knows
    width: int = 0
    height: int = 0
    problem: str = ""  # why the header is broken ("" when whole)
    truncated: bool = False


def read(data: bytes) -> Header:
    if data.startswith(PNG):
        return _png(data)
    if data.startswith(JPEG):
        return _jpeg(data)
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return _webp(data)
    if data.startswith(KTX2):
        if len(data) < 28:
            return Header("image/ktx2", problem="the KTX2 header is cut short", truncated=True)
        width, height = struct.unpack_from("<II", data, 20)
        return Header("image/ktx2", width, height)
    return Header(None)


def _png(data: bytes) -> Header:
    # PNG specification, 5.2 and 11.2.2: the signature, then the IHDR chunk (13 data bytes).
    if len(data) < 33:
        return Header("image/png", problem="the PNG data ends inside its IHDR header",
                      truncated=True)
    length, kind = struct.unpack_from(">I4s", data, 8)
    if kind != b"IHDR" or length != 13:
        return Header("image/png", problem="the PNG data does not start with an IHDR chunk")
    width, height = struct.unpack_from(">II", data, 16)
    if not width or not height:
        return Header("image/png", width, height, problem="the PNG header declares a zero "
                      "width or height")
    return Header("image/png", width, height)


def _jpeg(data: bytes) -> Header:
    """Walk the JPEG markers (ITU-T T.81, annex B) up to the frame header."""
    pos = 2
    while True:
        if pos >= len(data):
            return Header("image/jpeg", problem="the JPEG data ends before its frame header",
                          truncated=True)
        if data[pos] != 0xFF:
            return Header("image/jpeg", problem=f"byte {pos} of the JPEG data should start a "
                          "marker (0xFF)")
        while pos < len(data) and data[pos] == 0xFF:
            pos += 1  # fill bytes
        if pos >= len(data):
            continue
        marker = data[pos]
        pos += 1
        if marker == 0x00 or marker in (0xD8, 0xD9):
            return Header("image/jpeg", problem=f"marker 0x{marker:02X} cannot appear before "
                          "the JPEG frame header")
        if marker == 0x01 or 0xD0 <= marker <= 0xD7:
            continue  # markers without a length
        if pos + 2 > len(data):
            continue
        (length,) = struct.unpack_from(">H", data, pos)
        if length < 2:
            return Header("image/jpeg", problem=f"JPEG segment 0x{marker:02X} has length "
                          f"{length}")
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):
            if pos + 7 > len(data):
                return Header("image/jpeg", problem="the JPEG frame header is cut short",
                              truncated=True)
            height, width = struct.unpack_from(">HH", data, pos + 3)
            return Header("image/jpeg", width, height)
        pos += length


def _webp(data: bytes) -> Header:
    """The first chunk of a WebP file (RIFF container: VP8, VP8L or VP8X)."""
    if len(data) < 30:
        return Header("image/webp", problem="the WebP data ends inside its header",
                      truncated=True)
    chunk = data[12:16]
    if chunk == b"VP8X":
        width = 1 + int.from_bytes(data[24:27], "little")
        height = 1 + int.from_bytes(data[27:30], "little")
        return Header("image/webp", width, height)
    if chunk == b"VP8L":
        if data[20] != 0x2F:
            return Header("image/webp", problem="the WebP lossless stream lacks its signature")
        bits = int.from_bytes(data[21:25], "little")
        return Header("image/webp", 1 + (bits & 0x3FFF), 1 + ((bits >> 14) & 0x3FFF))
    if chunk == b"VP8 ":
        if data[23:26] != b"\x9d\x01\x2a":
            return Header("image/webp", problem="the WebP lossy stream lacks its start code")
        width, height = struct.unpack_from("<HH", data, 26)
        return Header("image/webp", width & 0x3FFF, height & 0x3FFF)
    return Header("image/webp", problem=f"unknown WebP chunk {chunk!r}")
