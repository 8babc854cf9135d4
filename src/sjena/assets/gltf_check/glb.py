"""The GLB container's framing (glTF 2.0 specification, chapter 4 "GLB File Format
Specification"): the 12-byte header, then chunks of (length, type, data), the JSON chunk first,
an optional BIN chunk second, each 4-byte aligned. Problems are placed by byte offset."""

from __future__ import annotations

import struct
from dataclasses import dataclass

from .issues import Findings

MAGIC = b"glTF"  # 0x46546C67 read as little-endian uint32 (section 4.4.2 "Header")
VERSION = 2
HEADER = 12
CHUNK_HEADER = 8
CHUNK_JSON = 0x4E4F534A  # "JSON"
CHUNK_BIN = 0x004E4942  # "BIN\0"


@dataclass(frozen=True)
class Container:
    json: bytes | None  # the JSON chunk's data (None: the file has none)
    bin: bytes | None  # the BIN chunk's data (None: no BIN chunk)


def is_glb(raw: bytes) -> bool:
    """Whether ``raw`` is meant as a GLB container: it starts like one, or is too short to be
    anything else and was named .glb (the caller decides that part)."""
    return raw[:4] == MAGIC


def read(raw: bytes, out: Findings) -> Container | None:
    """The chunks of the GLB file ``raw``; None when the header itself is unusable."""
    if len(raw) < HEADER:
        out.byte_error("glb-header-truncated", len(raw), f"the file ends after {len(raw)} "
                       f"byte(s), inside the {HEADER}-byte GLB header")
        return None
    if raw[:4] != MAGIC:
        out.byte_error("glb-magic", 0, f"a GLB file starts with the bytes 'glTF', this one "
                       f"with {raw[:4]!r}")
        return None
    version, length = struct.unpack_from("<II", raw, 4)
    if version != VERSION:
        out.byte_error("glb-version", 4, f"GLB container version {version}; this "
                       f"specification defines version {VERSION}")
        return None
    if length <= HEADER:
        out.byte_error("glb-length-too-small", 8, f"the header declares a total length of "
                       f"{length} bytes, which leaves no room for the JSON chunk")
    json_data = bin_data = None
    pos, index, truncated = HEADER, 0, False
    while pos < length and pos < len(raw):
        if pos + CHUNK_HEADER > len(raw):
            out.byte_error("glb-chunk-header-truncated", len(raw), f"the file ends inside the "
                           f"8-byte header of the chunk that starts at byte {pos}")
            truncated = True
            break
        size, kind = struct.unpack_from("<II", raw, pos)
        start = pos + CHUNK_HEADER
        if start + size > len(raw):
            out.byte_error("glb-chunk-truncated", len(raw), f"the chunk at byte {pos} "
                           f"declares {size} bytes of data, but the file ends after "
                           f"{len(raw) - start}")
            truncated = True
            break
        if start + size > length:
            out.byte_error("glb-chunk-past-length", pos, f"the chunk at byte {pos} ends at "
                           f"byte {start + size}, past the total length of {length} that the "
                           "header declares")
        if size % 4:
            out.byte_error("glb-chunk-unaligned", pos, f"the chunk at byte {pos} is {size} "
                           "bytes long; chunks must end on a 4-byte boundary (pad JSON with "
                           "spaces, BIN with zeros)")
        data = raw[start:start + size]
        if index == 0 and kind != CHUNK_JSON:
            out.byte_error("glb-first-chunk-not-json", pos, f"the first chunk must be the "
                           f"JSON chunk; this one has type {_kind_name(kind)}")
        if kind == CHUNK_JSON:
            if json_data is not None or index > 0:
                out.byte_error("glb-duplicate-chunk", pos, "a second JSON chunk; a GLB file "
                               "has exactly one, and it comes first")
            elif size == 0:
                out.byte_error("glb-empty-chunk", pos, "the JSON chunk is empty")
            if json_data is None:
                json_data = data
        elif kind == CHUNK_BIN:
            if bin_data is not None:
                out.byte_error("glb-duplicate-chunk", pos, "a second BIN chunk; a GLB file "
                               "has at most one")
            elif index != 1 and index != 0:
                out.byte_error("glb-bin-not-second", pos, f"the BIN chunk is chunk number "
                               f"{index + 1}; it must directly follow the JSON chunk")
            if size == 0:
                out.byte_note("glb-empty-bin", pos, "the BIN chunk is empty; an empty "
                              "binary buffer should be left out")
            if bin_data is None:
                bin_data = data
        else:
            out.byte_note("glb-unknown-chunk", pos, f"chunk of unknown type "
                          f"{_kind_name(kind)} ignored")
        pos = start + size
        index += 1
    if not truncated:
        if pos != length:
            out.byte_error("glb-length-mismatch", pos, f"the chunks end at byte {pos}, but "
                           f"the header declares a total length of {length}")
        elif len(raw) > length:
            out.byte_warning("glb-trailing-data", length, f"{len(raw) - length} byte(s) past "
                             "the length the GLB header declares are ignored")
    return Container(json_data, bin_data)


def _kind_name(kind: int) -> str:
    text = struct.pack("<I", kind)
    if all(32 <= b < 127 or b == 0 for b in text):
        return f"0x{kind:08X} ({text.rstrip(bytes(1)).decode('ascii')!r})"
    return f"0x{kind:08X}"
