"""Small glTF files built as JSON for the compression tests, and an EXT_meshopt_compression
encoder written from the extension's bitstream specification (README, Appendix A) to make
them: the decoder under test is sjena's, the encoder only has to produce valid streams."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np

FLOAT, BYTE, UBYTE, SHORT, USHORT, UINT = 5126, 5120, 5121, 5122, 5123, 5125
_TYPES = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}
_COMPONENTS = {np.dtype(np.float32): FLOAT, np.dtype(np.int8): BYTE, np.dtype(np.uint8): UBYTE,
               np.dtype(np.int16): SHORT, np.dtype(np.uint16): USHORT,
               np.dtype(np.uint32): UINT}


def grid_mesh(n: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A bumpy n x n quad grid: float32 positions, unit normals, uvs in [0, 1], uint32
    triangle indices."""
    u, v = np.meshgrid(np.linspace(0, 1, n), np.linspace(0, 1, n))
    h = 0.2 * np.sin(3 * u) * np.cos(2 * v)
    pos = np.stack([u * 2 - 1, h, v * 2 - 1], axis=-1).reshape(-1, 3).astype(np.float32)
    dhdu, dhdv = 0.6 * np.cos(3 * u) * np.cos(2 * v) / 2, -0.4 * np.sin(3 * u) * np.sin(2 * v) / 2
    nrm = np.stack([-dhdu, np.ones_like(h), -dhdv], axis=-1).reshape(-1, 3)
    nrm = (nrm / np.linalg.norm(nrm, axis=1, keepdims=True)).astype(np.float32)
    uv = np.stack([u, v], axis=-1).reshape(-1, 2).astype(np.float32)
    q = np.arange(n * n).reshape(n, n)[:-1, :-1].reshape(-1)
    tris = np.stack([np.stack([q, q + n, q + 1], 1), np.stack([q + 1, q + n, q + n + 1], 1)],
                    1).reshape(-1, 3).astype(np.uint32)
    return pos, nrm, uv, tris


class Doc:
    """One mesh node of one primitive; accessors and views added by the test."""

    def __init__(self):
        self.doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": [0]}],
                    "nodes": [{"mesh": 0}], "meshes": [{"primitives": [{"attributes": {}}]}],
                    "accessors": [], "bufferViews": [], "buffers": []}
        self.blob = bytearray()
        self.prim = self.doc["meshes"][0]["primitives"][0]

    def require(self, *names: str) -> None:
        for key in ("extensionsUsed", "extensionsRequired"):
            self.doc.setdefault(key, []).extend(n for n in names if n not in self.doc.get(key, []))

    def view(self, data: bytes, buffer: int = 0, **fields) -> int:
        while len(self.blob) % 4:
            self.blob.append(0)
        self.doc["bufferViews"].append({"buffer": buffer, "byteOffset": len(self.blob),
                                        "byteLength": len(data), **fields})
        self.blob.extend(data)
        return len(self.doc["bufferViews"]) - 1

    def accessor(self, array: np.ndarray, view: int | None = None, normalized: bool = False,
                 bounds: bool = False, count: int | None = None) -> int:
        """An accessor of ``array``'s layout; stored in a (4-byte aligned, strided where
        needed) view unless ``view`` is given, or none for view=-1 (Draco)."""
        a = np.ascontiguousarray(array)
        a2 = a.reshape(len(a), -1)
        acc = {"componentType": _COMPONENTS[a.dtype], "count": count or len(a),
               "type": _TYPES[a2.shape[1]]}
        if normalized:
            acc["normalized"] = True
        if bounds:
            acc["min"], acc["max"] = a2.min(axis=0).tolist(), a2.max(axis=0).tolist()
        if view is None:
            elem = a2.shape[1] * a.itemsize
            if elem % 4 and a2.shape[1] > 1:  # glTF 2.0 "Data Alignment": vertex elements
                stride = elem + (-elem % 4)
                padded = np.zeros((len(a), stride), np.uint8)
                padded[:, :elem] = a2.view(np.uint8).reshape(len(a), elem)
                view = self.view(padded.tobytes(), byteStride=stride)
            else:
                view = self.view(a.tobytes())
        if view != -1:
            acc["bufferView"] = view
        self.doc["accessors"].append(acc)
        return len(self.doc["accessors"]) - 1

    def write(self, path: Path, extra_buffers: list[dict] = ()) -> Path:
        uri = "data:application/octet-stream;base64," + base64.b64encode(self.blob).decode()
        self.doc["buffers"] = [{"byteLength": len(self.blob), "uri": uri}, *extra_buffers]
        doc = {k: v for k, v in self.doc.items() if v != []}
        path.write_text(json.dumps(doc))
        return path


# ----------------------------------------------------------------------------------------------
# EXT_meshopt_compression encoder (README, Appendix A)

def _zigzag8(d: np.ndarray) -> np.ndarray:
    d = d.astype(np.int16)
    d = np.where(d > 127, d - 256, d)
    return np.where(d < 0, (~d << 1) | 1, d << 1).astype(np.uint8)


def encode_attributes(data: bytes, count: int, stride: int) -> bytes:
    """Mode 0, each group in its smallest header mode (0, 2-bit, 4-bit or raw)."""
    values = np.frombuffer(data, np.uint8).reshape(count, stride)
    baseline = values[0]
    prev = np.vstack([baseline[None], values[:-1]])
    deltas = _zigzag8((values.astype(np.int16) - prev) % 256)
    out = bytearray([0xA0])
    block = min((8192 // stride) & ~15, 256)
    for start in range(0, count, block):
        n = min(block, count - start)
        groups = (n + 15) // 16
        for k in range(stride):
            col = np.zeros(groups * 16, np.uint8)
            col[:n] = deltas[start:start + n, k]
            header = bytearray((groups + 3) // 4)
            body = bytearray()
            for g in range(groups):
                d = col[g * 16:g * 16 + 16]
                options = [(0, b"")] if not d.any() else []
                for bits, width in ((1, 2), (2, 4)):
                    options.append((bits, _sentinel(d, width)))
                options.append((3, bytes(d)))
                bits, enc = min(options, key=lambda o: len(o[1]))
                header[g // 4] |= bits << ((g % 4) * 2)
                body += enc
            out += header + body
    out += bytes(max(stride, 32) - stride) + bytes(baseline)
    return bytes(out)


def _sentinel(d: np.ndarray, width: int) -> bytes:
    top = (1 << width) - 1
    codes = [min(int(v), top) for v in d]
    packed = bytearray()
    per = 8 // width
    for i in range(0, 16, per):
        byte = 0
        for j in range(per):
            byte |= codes[i + j] << (8 - width * (j + 1))
        packed.append(byte)
    return bytes(packed) + bytes(int(v) for v in d if v >= top)


def _leb(v: int) -> bytes:
    out = bytearray()
    while True:
        byte = v & 0x7F
        v >>= 7
        out.append(byte | (0x80 if v else 0))
        if not v:
            return bytes(out)


def _zz32(d: int) -> int:
    return ((d << 1) ^ (d >> 31)) & 0xFFFFFFFF


def encode_triangles(indices: np.ndarray) -> bytes:
    """Mode 1 with the edge FIFO codes (0xX0, 0xXY, 0xXd/e, 0xXf) where an edge of the
    triangle was seen, and 0xfe/0xff with next, FIFO or explicit vertices otherwise."""
    edges, verts, nxt, last = [], [], 0, 0
    codes, data = bytearray(), bytearray()

    def explicit(v: int) -> bytes:
        nonlocal last
        out = _leb(_zz32(v - last))
        last = v
        return out

    for tri in indices.reshape(-1, 3).tolist():
        hit = None
        for r in range(3):
            a, b, c = tri[r:] + tri[:r]
            for fe, e in enumerate(reversed(edges[-15:])):
                if e == (a, b):
                    hit = (fe, a, b, c)
                    break
            if hit:
                break
        if hit:
            fe, a, b, c = hit
            recent = list(reversed(verts[-16:]))
            if c == nxt:
                code, nxt = 0, nxt + 1
                verts.append(c)
            elif c in recent[1:13]:
                code = recent.index(c, 1)
            elif c == last - 1 or c == last + 1:
                code = 0xD if c == last - 1 else 0xE
                last = c
                verts.append(c)
            else:
                code = 0xF
                data += explicit(c)
                verts.append(c)
            codes.append((fe << 4) | code)
            edges += [(c, b), (a, c)]
            continue
        a, b, c = tri
        recent = list(reversed(verts[-16:]))
        if a == nxt:
            codes.append(0xFE)
            nxt += 1
            tail = b""
        else:
            codes.append(0xFF)
            tail = explicit(a)
        sels, push = [], [a]
        for i, v in enumerate((b, c)):
            # zw = 0x00 would reset next (README, 0xfe/0xff): c goes explicit then
            fresh = v == nxt and not (i == 1 and sels[0] == 0)
            if fresh:
                sels.append(0)
                nxt += 1
                push.append(v)
            elif v in recent[:14]:
                sels.append(recent.index(v) + 1)
            else:
                sels.append(0xF)
                tail += explicit(v)
                push.append(v)
        data += bytes([(sels[0] << 4) | sels[1]]) + tail
        verts += push
        edges += [(b, a), (c, b), (a, c)]
    return bytes([0xE1]) + bytes(codes) + bytes(data) + bytes(16)


def encode_indices(indices: np.ndarray) -> bytes:
    """Mode 2 against baseline 0 only."""
    out, last = bytearray([0xD1]), 0
    for v in indices.reshape(-1).tolist():
        out += _leb(_zz32(v - last) << 1)
        last = v
    return bytes(out) + bytes(4)
