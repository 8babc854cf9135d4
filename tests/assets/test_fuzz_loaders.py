"""Fuzzing every loader of user files, byte- and structure-aware: glTF (JSON and GLB), OBJ + MTL,
TOML scene files and batch job files. Whatever the input, the loader returns or raises sjena's own
error (a SjenaError), never another exception, and never hangs (a per-case alarm).

A few hundred cases run by default (CI); ``SJENA_FUZZ_EXAMPLES=5000`` runs that many per target.
"""

import base64
import json
import os
import signal
import struct
from contextlib import contextmanager

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sjena.assets import gltf, obj
from sjena.batch.job import load_job
from sjena.batch.views import generate_views
from sjena.errors import SjenaError
from sjena.scenes import scenefile
from sjena.scenes.builtin import load as load_builtin

from .gltf_files import png_bytes, triangle_doc

EXAMPLES = int(os.environ.get("SJENA_FUZZ_EXAMPLES", "60"))
#: Seconds one case may take before it counts as a hang.
CASE_TIMEOUT_S = 20
FUZZ = settings(max_examples=EXAMPLES, deadline=None, derandomize="SJENA_FUZZ_EXAMPLES" not in
                os.environ, suppress_health_check=[HealthCheck.too_slow,
                                                   HealthCheck.function_scoped_fixture,
                                                   HealthCheck.data_too_large])


@contextmanager
def _alarm():
    def expired(signum, frame):
        raise TimeoutError(f"a case ran past {CASE_TIMEOUT_S} s (a hang?)")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(CASE_TIMEOUT_S)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _only_sjena_errors(fn):
    with _alarm():
        try:
            fn()
        except SjenaError as e:
            assert "\n" not in str(e), str(e)


# ---------------------------------------------------------------------------------------------
# mutations


def _mutated_bytes(data: bytes, ops) -> bytes:
    b = bytearray(data)
    for kind, pos, value in ops:
        i = pos % (len(b) + 1)
        if kind == "flip" and b:
            b[i % len(b)] ^= 1 << (value % 8)
        elif kind == "set" and b:
            b[i % len(b)] = value % 256
        elif kind == "insert":
            b[i:i] = bytes([value % 256]) * (1 + value % 7)
        elif kind == "delete":
            del b[i:i + 1 + value % 16]
        elif kind == "truncate":
            del b[i:]
    return bytes(b)


_byte_ops = st.lists(st.tuples(st.sampled_from(["flip", "set", "insert", "delete", "truncate"]),
                               st.integers(0, 10**6), st.integers(0, 255)), max_size=6)
_json_scalars = st.one_of(st.none(), st.booleans(), st.integers(-2**40, 2**40),
                          st.floats(allow_nan=False, allow_infinity=False), st.text(max_size=8),
                          st.sampled_from([0, 1, 2, 3, 4, 5, 6, 5120, 5121, 5123, 5125, 5126,
                                           "VEC2", "VEC3", "VEC4", "SCALAR", "MAT4",
                                           "data:x;base64,AAAA", "m.bin", "../x", "/etc/x",
                                           "http://x", -1, 2**31, 1e300]))
_json_values = st.recursive(_json_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4), st.dictionaries(st.text(max_size=6), inner, max_size=4)),
    max_leaves=10)


def _paths(doc, prefix=()):
    """Every (container, key) of a JSON document."""
    out = []
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.append((doc, k))
            out += _paths(v)
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out.append((doc, i))
            out += _paths(v)
    return out


_GLTF_KEYS = ["accessors", "bufferViews", "buffers", "meshes", "nodes", "scenes", "scene",
              "materials", "textures", "images", "samplers", "asset", "extensionsRequired",
              "primitives", "attributes", "POSITION", "NORMAL", "TEXCOORD_0", "TANGENT",
              "indices", "mode", "count", "componentType", "type", "bufferView", "byteOffset",
              "byteLength", "byteStride", "uri", "sparse", "values", "children", "matrix",
              "translation", "rotation", "scale", "mesh", "material", "normalTexture",
              "pbrMetallicRoughness", "baseColorTexture", "index", "texCoord", "source",
              "sampler", "extensions", "KHR_texture_transform", "normalized", "wrapS"]


def _textured_doc() -> dict:
    doc = triangle_doc(NORMAL=np.tile(np.float32([0, 0, 1]), (3, 1)),
                       TEXCOORD_0=np.array([[0, 0], [1, 0], [0, 1]], np.float32))
    png = png_bytes(np.full((2, 2, 3), 128, np.uint8))
    doc.update(images=[{"uri": "data:image/png;base64," + base64.b64encode(png).decode()}],
               textures=[{"source": 0, "sampler": 0}], samplers=[{}],
               materials=[{"normalTexture": {"index": 0},
                           "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    doc["meshes"][0]["primitives"][0]["material"] = 0
    doc["meshes"][0]["primitives"][0]["indices"] = len(doc["accessors"])
    from .gltf_files import add_view

    view = add_view(doc, np.array([0, 1, 2], np.uint16).tobytes())
    doc["accessors"].append({"bufferView": view, "componentType": 5123, "count": 3,
                             "type": "SCALAR"})
    return doc


def _glb(doc: dict) -> bytes:
    """``doc`` as a GLB, its buffer 0 moved into the BIN chunk."""
    doc = json.loads(json.dumps(doc))
    blob = base64.b64decode(doc["buffers"][0].pop("uri").partition(",")[2])
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = (struct.pack("<II", len(text), 0x4E4F534A) + text
            + struct.pack("<II", len(blob), 0x004E4942) + blob)
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


# ---------------------------------------------------------------------------------------------
# glTF


@FUZZ
@given(st.lists(st.tuples(st.integers(0, 10**6), st.sampled_from(_GLTF_KEYS), _json_values),
                min_size=1, max_size=4))
def test_gltf_structure(tmp_path_factory, edits):
    doc = _textured_doc()
    for pick, key, value in edits:
        paths = _paths(doc)
        container, k = paths[pick % len(paths)]
        if isinstance(container, dict) and pick % 3 == 0:
            container[key] = value  # a known key, set anywhere
        else:
            container[k] = value
    path = tmp_path_factory.mktemp("g") / "m.gltf"
    path.write_text(json.dumps(doc))
    _only_sjena_errors(lambda: gltf.load(path))


@FUZZ
@given(_byte_ops, st.booleans())
def test_gltf_bytes(tmp_path_factory, ops, binary):
    doc = _textured_doc()
    data = _glb(doc) if binary else json.dumps(doc).encode()
    path = tmp_path_factory.mktemp("g") / ("m.glb" if binary else "m.gltf")
    path.write_bytes(_mutated_bytes(data, ops))
    _only_sjena_errors(lambda: gltf.load(path))


# ---------------------------------------------------------------------------------------------
# OBJ + MTL

_OBJ = ("mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
        "usemtl a\nf 1/1/1 2/2/1 3/3/1\nf 2/2/1 4/1/1 3/3/1\n")
_MTL = "newmtl a\nKd 0.5 0.5 0.5\nmap_Kd -s 2 2 t.png\nnorm -bm 0.5 n.png\n"
_obj_words = st.sampled_from(["v", "vt", "vn", "f", "usemtl", "mtllib", "o", "g", "s", "#",
                              "\\", "1", "-1", "0", "1/1/1", "2//1", "3/3", "-2/-1", "nan",
                              "1e300", "a", "a.mtl", "../x", "/etc/x", "\t", "a\0b"])


def _obj_folder(tmp_path):
    from PIL import Image

    Image.fromarray(np.full((2, 2, 3), 90, np.uint8)).save(tmp_path / "t.png")
    Image.fromarray(np.full((2, 2, 3), (128, 128, 255), np.uint8)).save(tmp_path / "n.png")
    (tmp_path / "a.mtl").write_text(_MTL)


@FUZZ
@given(st.lists(st.lists(_obj_words, min_size=1, max_size=6), max_size=12), _byte_ops,
       _byte_ops)
def test_obj_lines_and_bytes(tmp_path_factory, lines, obj_ops, mtl_ops):
    d = tmp_path_factory.mktemp("o")
    _obj_folder(d)
    text = _OBJ + "".join(" ".join(words) + "\n" for words in lines)
    (d / "m.obj").write_bytes(_mutated_bytes(text.encode(), obj_ops))
    (d / "a.mtl").write_bytes(_mutated_bytes(_MTL.encode(), mtl_ops))
    _only_sjena_errors(lambda: obj.load(d / "m.obj"))


# ---------------------------------------------------------------------------------------------
# scene files and job files

_SCENE = """\
[camera]
eye = [3.0, 2.0, 4.0]
target = [0.0, 0.0, 0.0]
[textures.t]
type = "file"
path = "t.png"
[textures.b]
type = "brick_normal"
size = 16
[materials.m]
color_map = "t"
normal_map = "b"
[[objects]]
mesh = { type = "cube", size = 1.0 }
material = "m"
instances = [{ translation = [0.0, 0.0, 0.0] }, { translation = [2.0, 0.0, 0.0] }]
[[objects]]
model = "m.obj"
[[lights]]
type = "spot"
position = [0.0, 4.0, 0.0]
target = [0.0, 0.0, 0.0]
"""
_JOB = """\
scene = "shadows"
size = [8, 6]
aovs = ["color", "depth"]
[output]
folder = "out"
[[views]]
type = "orbit"
count = 2
[[views]]
type = "random"
count = 2
seed = 3
region = "sphere"
radius = [5, 9]
[[views]]
type = "list"
cameras = [{ eye = [1.0, 2.0, 3.0] }]
"""


@FUZZ
@given(_byte_ops)
def test_scene_file_bytes(tmp_path_factory, ops):
    d = tmp_path_factory.mktemp("s")
    _obj_folder(d)
    (d / "m.obj").write_text(_OBJ)
    (d / "s.toml").write_bytes(_mutated_bytes(_SCENE.encode(), ops))
    _only_sjena_errors(lambda: scenefile.load(d / "s.toml"))


@pytest.fixture(scope="module")
def shadows_scene():
    return load_builtin("shadows")


@FUZZ
@given(_byte_ops)
def test_job_file_bytes(tmp_path_factory, shadows_scene, ops):
    d = tmp_path_factory.mktemp("j")
    (d / "job.toml").write_bytes(_mutated_bytes(_JOB.encode(), ops))

    def load():
        job = load_job(d / "job.toml")
        if job.view_count <= 1000:
            generate_views(job, shadows_scene)

    _only_sjena_errors(load)
