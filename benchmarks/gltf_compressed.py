"""Compressed glTF against the uncompressed model: file size, load time, load memory, and the
render difference.

For each source model, variants are written to a scratch folder (never into the repository):
``plain`` (float attributes and PNG images, the reference), ``draco`` (KHR_draco_mesh_compression
by DracoPy, 14-bit positions, 10-bit normals, 12-bit uvs), ``quantized`` (KHR_mesh_quantization:
snorm16 positions dequantized by the node transform, snorm8 normals and tangents, unorm16
uvs), ``meshopt`` (the quantized data through EXT_meshopt_compression, encoded
by tests/assets/gltf_build.py), ``ktx2`` (KHR_texture_basisu UASTC textures, alktx2) and ``webp``
(EXT_texture_webp, lossless). Each is loaded (median of interleaved runs; Python-side peak
memory by tracemalloc) and rendered with the reference's camera and lights; the difference is
the mean absolute difference of the 8-bit sRGB images, in 1/255.

    python benchmarks/gltf_compressed.py [MODEL.glb ...] [--runs 5] [--size 256]

Without models it takes the Khronos sample models in ../shared/assets/khronos (or
$SJENA_SHARED_ASSETS/khronos): Duck,
NormalTangentTest, TextureCoordinateTest, and Box-Draco against its decoded self.
"""

from __future__ import annotations

import argparse
import io
import json
import statistics
import sys
import tempfile
import time
import tracemalloc
import warnings
from pathlib import Path

import numpy as np
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # tests/assets/gltf_build: the meshopt encoder and the writer
SHARED = Path(__import__("os").environ.get("SJENA_SHARED_ASSETS", ROOT / ".." / "shared" /
                                           "assets")) / "khronos"
DEFAULT = ["Duck/Duck.glb", "NormalTangentTest/NormalTangentTest.glb",
           "TextureCoordinateTest/TextureCoordinateTest.glb"]
VARIANTS = ("plain", "draco", "quantized", "meshopt", "ktx2", "webp")


def _read(path: Path):
    """The model's JSON, and a reader of its accessors and images (sjena's importer file)."""
    from sjena.assets import gltf
    f = gltf._File(path)
    return f.json, f


def _accessor(f, index: int) -> np.ndarray:
    a = f.accessor(index, "benchmark", ("SCALAR", "VEC2", "VEC3", "VEC4"),
                   (5120, 5121, 5122, 5123, 5125, 5126), normalized_ints=None)
    return a.data


def _image_bytes(f, doc: dict, index: int) -> bytes:
    img = doc["images"][index]
    if "uri" in img:
        return f.uri_bytes(img["uri"], f"images[{index}].uri", "image")
    buf, start, length, _ = f.view_bytes(img["bufferView"], f"images[{index}]")
    return bytes(buf[start:start + length])


def write_variant(src: Path, variant: str, out: Path) -> Path:
    """The model ``src`` rewritten as ``variant``: its materials, textures, samplers, nodes and
    scenes kept; its meshes' data and images re-stored."""
    from tests.assets.gltf_build import Doc, encode_attributes, encode_indices, encode_triangles
    doc, f = _read(src)
    d = Doc()
    new = d.doc
    for key in ("materials", "textures", "samplers", "nodes", "scenes", "scene", "cameras"):
        if key in doc:
            new[key] = json.loads(json.dumps(doc[key]))
    new["meshes"] = []
    used: list[str] = []
    quantize = variant in ("quantized", "meshopt")
    mesh_scale: dict[int, tuple[np.ndarray, float]] = {}
    for mi, mesh in enumerate(doc.get("meshes", [])):
        prims = []
        if quantize and any("KHR_draco_mesh_compression" in p.get("extensions", {})
                            for p in mesh["primitives"]):
            raise SystemExit(f"{src}: quantizing a Draco source is not done here")
        if quantize:  # one dequantization transform per mesh (it goes on the nodes)
            lo = np.min([_accessor(f, p["attributes"]["POSITION"]).min(0)
                         for p in mesh["primitives"]], axis=0)
            hi = np.max([_accessor(f, p["attributes"]["POSITION"]).max(0)
                         for p in mesh["primitives"]], axis=0)
            # normalized int16 positions in [-1, 1] around the centre, the half extent on
            # the node: sjena refuses node matrices of |det| < 1e-12, which a scale of one
            # int16 step (extent / 65535) would be for models under about 1.5 m
            mesh_scale[mi] = ((lo + hi) / 2, float((hi - lo).max()) / 2 or 1.0)
        for pj, p in enumerate(mesh["primitives"]):
            draco = p.get("extensions", {}).get("KHR_draco_mesh_compression")
            if draco is not None:  # a Draco source: its accessors read the decoded data
                from sjena.assets.gltf_ext.draco import decode_primitive
                f.overrides.update(decode_primitive(f, f.gltf.meshes[mi].primitives[pj], draco,
                                                    f"meshes[{mi}].primitives[{pj}]"))
            attrs = {k: _accessor(f, v) for k, v in p["attributes"].items()
                     if k in ("POSITION", "NORMAL", "TANGENT", "TEXCOORD_0", "TEXCOORD_1")}
            indices = _accessor(f, p["indices"]).reshape(-1) if "indices" in p else \
                np.arange(len(attrs["POSITION"]))
            q = {"mode": p.get("mode", 4)}
            if "material" in p:
                q["material"] = p["material"]
            d.prim = q
            if variant == "draco":
                _draco(d, q, attrs, indices)
                used.append("KHR_draco_mesh_compression")
            else:
                if quantize:
                    centre, half = mesh_scale[mi]
                    attrs = _quantized(attrs, centre, half)
                    used.append("KHR_mesh_quantization")
                q["attributes"] = {}
                for k, a in attrs.items():
                    norm = a.dtype != np.float32
                    q["attributes"][k] = d.accessor(a, normalized=norm, bounds=k == "POSITION")
                q["indices"] = d.accessor(indices.astype(np.uint32).reshape(-1, 1))
                if variant == "meshopt":
                    _meshopt(d, q, encode_attributes, encode_triangles, encode_indices)
                    used.append("EXT_meshopt_compression")
            prims.append(q)
        new["meshes"].append({"primitives": prims})
    if quantize:
        for node in new.get("nodes", []):
            if "mesh" in node and node["mesh"] in mesh_scale:
                centre, half = mesh_scale[node["mesh"]]
                deq = np.diag([half, half, half, 1.0])
                deq[:3, 3] = centre
                m = _node_matrix(node) @ deq
                for k in ("translation", "rotation", "scale"):
                    node.pop(k, None)
                node["matrix"] = m.T.reshape(-1).tolist()
    new["images"] = []
    for i in range(len(doc.get("images", []))):
        data = _image_bytes(f, doc, i)
        img = np.asarray(Image.open(io.BytesIO(data)).convert("RGBA"))
        if variant == "ktx2":
            import alktx2
            data = alktx2.encode_raw_rgba_to_ktx2(img.tobytes(), img.shape[1], img.shape[0],
                                                  codec="uastc", quality=90, linear=True,
                                                  srgb=False)
            mime = "image/ktx2"
        elif variant == "webp":
            buf = io.BytesIO()
            Image.fromarray(img).save(buf, format="WEBP", lossless=True, exact=True)
            data, mime = buf.getvalue(), "image/webp"
        else:
            data, mime = _png(img), "image/png"
        new["images"].append({"bufferView": d.view(data), "mimeType": mime})
    if variant in ("ktx2", "webp"):
        ext = "KHR_texture_basisu" if variant == "ktx2" else "EXT_texture_webp"
        for t in new.get("textures", []):
            t["extensions"] = {ext: {"source": t.pop("source")}}
        used.append(ext)
    if used:
        new["extensionsUsed"] = new["extensionsRequired"] = sorted(set(used))
    fallback = [{"byteLength": d.fallback_length}] if getattr(d, "fallback_length", 0) else []
    return d.write(out / f"{src.stem}-{variant}.gltf", extra_buffers=fallback)


def _png(img: np.ndarray) -> bytes:
    buf = io.BytesIO()
    Image.fromarray(img).save(buf, format="PNG")
    return buf.getvalue()


def _node_matrix(node: dict) -> np.ndarray:
    if "matrix" in node:
        return np.array(node["matrix"], float).reshape(4, 4).T
    m = np.eye(4)
    x, y, z, w = node.get("rotation", [0, 0, 0, 1])
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m[:3, :3] = r * np.array(node.get("scale", [1, 1, 1]))[None, :]
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def _quantized(attrs: dict, centre: np.ndarray, half: float) -> dict:
    out = {"POSITION": np.rint((attrs["POSITION"] - centre) / half * 32767).clip(-32767, 32767)
           .astype(np.int16)}
    if "NORMAL" in attrs:
        out["NORMAL"] = np.rint(attrs["NORMAL"] * 127).astype(np.int8)
    if "TANGENT" in attrs:
        out["TANGENT"] = np.rint(attrs["TANGENT"] * 127).astype(np.int8)
    for k in ("TEXCOORD_0", "TEXCOORD_1"):
        if k in attrs:
            uv = attrs[k].astype(np.float64)
            ok = (uv >= 0).all() and (uv <= 1).all()
            out[k] = np.rint(uv * 65535).astype(np.uint16) if ok else attrs[k]
    return out


def _draco(d, q: dict, attrs: dict, indices: np.ndarray) -> None:
    import DracoPy
    pos = attrs["POSITION"].astype(np.float32)
    kwargs = {}
    if "NORMAL" in attrs:
        kwargs.update(normals=attrs["NORMAL"].astype(np.float64), normal_quantization_bits=10)
    if "TEXCOORD_0" in attrs:
        kwargs.update(tex_coord=attrs["TEXCOORD_0"].astype(np.float64),
                      tex_coord_quantization_bits=12)
    blob = DracoPy.encode(pos, indices.reshape(-1, 3), quantization_bits=14,
                          preserve_order=True, **kwargs)
    decoded = DracoPy.decode(blob)
    ids = {a["attribute_type"]: a["unique_id"] for a in decoded.attributes}
    view = d.view(blob)
    n = len(decoded.points)
    q["attributes"] = {"POSITION": d.accessor(pos, view=-1, bounds=True, count=n)}
    ext = {"bufferView": view, "attributes": {"POSITION": ids[0]}}
    for k, kind in (("NORMAL", 1), ("TEXCOORD_0", 3)):
        if k in attrs:
            q["attributes"][k] = d.accessor(attrs[k].astype(np.float32), view=-1, count=n)
            ext["attributes"][k] = ids[kind]
    if "TANGENT" in attrs:  # not in the Draco stream: stored as usual (the extension allows it)
        q["attributes"]["TANGENT"] = d.accessor(attrs["TANGENT"].astype(np.float32))
    q["indices"] = d.accessor(indices.astype(np.uint32).reshape(-1, 1), view=-1)
    q["extensions"] = {"KHR_draco_mesh_compression": ext}


def _meshopt(d, q: dict, enc_attr, enc_tri, enc_idx) -> None:
    """Each of the primitive's views re-stored through EXT_meshopt_compression, the original
    bytes left in a placeholder buffer without data."""
    views = d.doc["bufferViews"]
    d.fallback_length = getattr(d, "fallback_length", 0)
    for k, index in list(q["attributes"].items()) + [("indices", q["indices"])]:
        acc = d.doc["accessors"][index]
        v = views[acc["bufferView"]]
        raw = bytes(d.blob[v["byteOffset"]:v["byteOffset"] + v["byteLength"]])
        if k == "indices":
            stride, count = 4, acc["count"]
            mode = "TRIANGLES" if q["mode"] == 4 and count % 3 == 0 else "INDICES"
            values = np.frombuffer(raw, "<u4")
            stream = enc_tri(values) if mode == "TRIANGLES" else enc_idx(values)
        else:
            stride = v.get("byteStride") or len(raw) // acc["count"]
            count, mode = acc["count"], "ATTRIBUTES"
            stream = enc_attr(raw, count, stride)
        compressed = d.view(stream)
        ext = dict(views[compressed])  # the compressed bytes' range, in buffer 0
        ext.update(byteStride=stride, count=count, mode=mode)
        views[compressed] = {"buffer": 1, "byteOffset": d.fallback_length,
                             "byteLength": count * stride,
                             "extensions": {"EXT_meshopt_compression": ext}}
        if mode == "ATTRIBUTES" and "byteStride" in v:
            views[compressed]["byteStride"] = stride
        d.fallback_length += count * stride + (-(count * stride) % 4)
        acc["bufferView"] = compressed


def _decoded_box(out: Path) -> Path:
    """Box-Draco, decoded and written back without compression: its own reference."""
    src = SHARED / "Box-Draco" / "Box.gltf"
    return write_variant(src, "plain", out)


def measure(path: Path, runs: int) -> tuple[float, float]:
    """(median load seconds, tracemalloc peak MiB) of sjena's glTF import."""
    from sjena.assets import gltf
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gltf.load(path)
        times.append(time.perf_counter() - t)
    tracemalloc.start()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gltf.load(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return statistics.median(times), peak / 2**20


def render(path: Path, reference, size: int) -> np.ndarray:
    import sjena
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        model = sjena.load_scene(path)
    scene = sjena.Scene(model.nodes, reference.lights, reference.camera,
                        background=reference.background, name=path.stem)
    return sjena.default_renderer().render(scene, (size, size))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="*", type=Path)
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--size", type=int, default=256)
    parser.add_argument("--variants", default=",".join(VARIANTS))
    args = parser.parse_args(argv)
    import sjena
    models = args.models or [SHARED / m for m in DEFAULT]
    variants = args.variants.split(",")
    print("| model | variant | file KiB | load ms | vs plain | load peak MiB | mean diff "
          "(1/255) | max diff |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        jobs = [(m, {v: write_variant(m, v, out) for v in variants}) for m in models]
        box = SHARED / "Box-Draco" / "Box.gltf"
        if not args.models and box.exists():
            jobs.append((box, {"plain": _decoded_box(out), "draco": box}))
        for model, files in jobs:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                reference = sjena.load_scene(files["plain"])
            ref_img = render(files["plain"], reference, args.size).astype(np.int16)
            timing = {v: [] for v in files}
            for _ in range(args.runs):  # interleaved, so load drifts hit every variant alike
                for v, path in files.items():
                    timing[v].append(measure(path, 1)[0])
            for v, path in files.items():
                _, peak = measure(path, 1)
                img = render(path, reference, args.size).astype(np.int16)
                diff = np.abs(img - ref_img)
                t = statistics.median(timing[v])
                ratio = t / statistics.median(timing["plain"])
                size = sum(p.stat().st_size for p in path.parent.glob(path.stem + "*")) \
                    if path.parent == out else path.stat().st_size + (
                        (path.with_suffix(".bin").stat().st_size)
                        if path.with_suffix(".bin").exists() else 0)
                print(f"| {model.stem} | {v} | {size / 1024:.1f} | {1000 * t:.1f} | "
                      f"{ratio:.2f} | {peak:.1f} | {diff.mean():.3f} | {diff.max()} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
