"""The file access policy (sjena.assets.access): what a glTF, OBJ/MTL or scene file may make
sjena read. Referenced files stay inside the naming file's folder unless allowed; only regular
files are opened, never blocking on a FIFO; reads are bounded; messages leak no content or size;
every file opened is recorded."""

import base64
import os
import re
import signal
from contextlib import contextmanager

import numpy as np
import pytest
from PIL import Image

import sjena
from sjena.assets import gltf, obj
from sjena.assets.access import FileAccess
from sjena.errors import InputError
from sjena.limits import MAX_FILE_BYTES

from ..helpers import fails_cleanly as _fails_cleanly
from ..helpers import sjena as run_cli
from .gltf_files import png_bytes, triangle_doc, write_doc

TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nvn 0 0 1\n"
FACE = "f 1/1/1 2/2/1 3/3/1\n"
SECRET = "SECRET-LINE-7f3a"


@contextmanager
def deadline(seconds=20):
    """Fail (rather than hang the suite) if the block takes longer than ``seconds``: SIGALRM
    interrupts a blocking open() of a FIFO with the handler's exception."""
    def expired(signum, frame):
        raise TimeoutError(f"still running after {seconds} s (blocked?)")

    old = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


#: The key a refusal of buffers[0].uri names: the JSON pointer when the whole-document check
#: (gltf_check) refuses the file, the loader's key path when the loader does (an absolute path
#: or a URI scheme is legal glTF, which the check only warns about; sjena's loader refuses it).
BUFFER_URI = r"(?:/buffers/0/uri|buffers\[0\]\.uri)"


def _fails(load, message, *absent):
    """``load()`` raises one InputError matching ``message`` (a regex) and holding none of
    ``absent``."""
    with deadline(), pytest.raises(InputError) as e:
        load()
    text = str(e.value)
    assert re.search(message, text), text
    assert "\n" not in text
    for a in absent:
        assert a not in text, text
    return text


# ---------------------------------------------------------------------------------------------
# glTF buffers and images


TRIANGLE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()


def _external(folder, uri, byte_length=36, write_bin=True):
    """m.gltf in ``folder`` whose buffer 0 (36 bytes: the triangle) is the file ``uri``."""
    doc = triangle_doc()
    doc["buffers"][0] = {"byteLength": byte_length, "uri": uri}
    if write_bin:
        (folder / "m.bin").write_bytes(TRIANGLE)
    return write_doc(folder / "m.gltf", doc)


def _with_image(folder, uri):
    doc = triangle_doc(TEXCOORD_0=np.zeros((3, 2), np.float32))
    doc.update(images=[{"uri": uri}], textures=[{"source": 0}],
               materials=[{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    doc["meshes"][0]["primitives"][0]["material"] = 0
    return write_doc(folder / "m.gltf", doc)


def test_fifo_as_buffer_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "pipe.bin")
    path = _external(tmp_path, "pipe.bin")
    _fails(lambda: gltf.load(path), r"^m\.gltf: /buffers/0/uri: buffer file 'pipe\.bin' "
           r"\(.*pipe\.bin\) is a FIFO \(named pipe\), not a file")


def test_fifo_as_image_is_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "pipe.png")
    path = _with_image(tmp_path, "pipe.png")
    _fails(lambda: gltf.load(path), r"^m\.gltf: /images/0/uri: image file 'pipe\.png' .* is "
           "a FIFO")


@pytest.mark.parametrize("uri", ["/dev/zero", "../../../../../../dev/zero"])
def test_dev_zero_is_outside_and_not_a_file(tmp_path, uri):
    path = _external(tmp_path, uri, byte_length=10**9)
    _fails(lambda: gltf.load(path), rf"^m\.gltf: {BUFFER_URI}: '.*dev/zero' is outside the "
           r"folder of m\.gltf .* allow_outside_paths=True allows it")
    _fails(lambda: gltf.load(path, allow_outside_paths=True), rf"^m\.gltf: {BUFFER_URI}: "
           "buffer file .* is a character device, not a file")


@pytest.fixture
def sparse_8gb(tmp_path):
    """An 8 GB file that takes no disk space (a hole)."""
    p = tmp_path / "big.bin"
    with open(p, "wb") as f:
        f.truncate(8 << 30)
    return p


@pytest.mark.parametrize("byte_length", [36, 8 << 30])
def test_8gb_sparse_buffer_is_refused_by_the_cap(tmp_path, sparse_8gb, byte_length):
    path = _external(tmp_path, sparse_8gb.name, byte_length=byte_length)
    _fails(lambda: gltf.load(path), rf"^m\.gltf: /buffers/0/uri: buffer file 'big\.bin' .* "
           rf"is larger than the {MAX_FILE_BYTES} bytes sjena reads from one file")


def test_8gb_sparse_image_is_refused_by_the_cap(tmp_path, sparse_8gb):
    path = _with_image(tmp_path, sparse_8gb.name)
    _fails(lambda: gltf.load(path), rf"^m\.gltf: /images/0/uri: image file 'big\.bin' .* is "
           rf"larger than the {MAX_FILE_BYTES} bytes")


def test_a_buffer_shorter_than_its_byte_length_does_not_say_its_size(tmp_path):
    (tmp_path / "m.bin").write_bytes(b"x" * 1221)
    path = _external(tmp_path, "m.bin", byte_length=10**6, write_bin=False)
    _fails(lambda: gltf.load(path), r"^m\.gltf: /buffers/0: holds fewer bytes than its "
           r"byteLength of 1000000 \[buffer-too-short\]", "1221")


@pytest.mark.parametrize("uri", ["/etc/hostname", "../outside/m.bin", "link/m.bin",
                                 "escape.bin"])
def test_buffer_outside_the_models_folder_is_refused(tmp_path, uri):
    model = tmp_path / "model"
    outside = tmp_path / "outside"
    model.mkdir()
    outside.mkdir()
    (outside / "m.bin").write_bytes(TRIANGLE)
    (model / "link").symlink_to(outside)
    (model / "escape.bin").symlink_to(outside / "m.bin")
    path = _external(model, uri, write_bin=False)
    why = {"/etc/hostname": "an absolute path", "../outside/m.bin": "'..' leads out of it"}.get(
        uri, "a symbolic link leads out of it")
    _fails(lambda: gltf.load(path), rf"^m\.gltf: {BUFFER_URI}: '{re.escape(uri)}' is "
           rf"outside the folder of m\.gltf \({why}\); .* allow_outside_paths=True allows it")
    if uri != "/etc/hostname":
        assert gltf.load(path, allow_outside_paths=True).draw_items()


def test_paths_inside_the_folder_tree_are_read(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.bin").write_bytes(TRIANGLE)
    (tmp_path / "link.bin").symlink_to(tmp_path / "sub" / "b.bin")  # a link that stays inside
    for uri in ("sub/b.bin", "sub/../sub/b.bin", "link.bin", "sub%2Fb.bin"):
        assert gltf.load(_external(tmp_path, uri, write_bin=False)).draw_items()


@pytest.mark.parametrize(("uri", "message"), [
    ("http://example.com/m.bin", "URI scheme 'http:' is not supported"),
    ("file:///etc/passwd", "URI scheme 'file:' is not supported"),
    ("a\0b.bin", "contains a NUL character, which no file name has"),
    ("a%00b.bin", "contains a NUL character, which no file name has"),
])
def test_uri_schemes_and_nul(tmp_path, uri, message):
    path = _external(tmp_path, uri)
    _fails(lambda: gltf.load(path), rf"^m\.gltf: {BUFFER_URI}: .*{re.escape(message)}")


def test_data_uris_stay_supported(tmp_path):
    png = png_bytes(np.full((2, 2, 3), 200, np.uint8))
    path = _with_image(tmp_path, "data:image/png;base64," + base64.b64encode(png).decode())
    (item,) = gltf.load(path).draw_items()
    assert item.material.color_map.data.shape == (2, 2, 3)


def test_image_outside_is_refused(tmp_path):
    (tmp_path / "model").mkdir()
    Image.fromarray(np.zeros((2, 2, 3), np.uint8)).save(tmp_path / "t.png")
    path = _with_image(tmp_path / "model", "../t.png")
    _fails(lambda: gltf.load(path), r"^m\.gltf: /images/0/uri: '\.\./t\.png' is outside")


def test_the_policy_records_every_file_it_opened(tmp_path):
    Image.fromarray(np.zeros((2, 2, 3), np.uint8)).save(tmp_path / "t.png")
    doc = triangle_doc(TEXCOORD_0=np.zeros((3, 2), np.float32))
    blob = base64.b64decode(doc["buffers"][0]["uri"].partition(",")[2])
    (tmp_path / "m.bin").write_bytes(blob)
    doc["buffers"][0]["uri"] = "m.bin"
    doc.update(images=[{"uri": "t.png"}], textures=[{"source": 0}],
               materials=[{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    doc["meshes"][0]["primitives"][0]["material"] = 0
    path = write_doc(tmp_path / "m.gltf", doc)
    access = FileAccess(hash_contents=True)
    gltf.load(path, access)
    got = sorted((f.path.name, f.what) for f in access.opened)
    assert got == [("m.bin", "buffer file"), ("m.gltf", "glTF file"), ("t.png", "image file")]
    import hashlib

    assert sorted((f.path.name, f.sha256) for f in access.opened) == [
        (n, hashlib.sha256((tmp_path / n).read_bytes()).hexdigest()) for n, _ in got]


# ---------------------------------------------------------------------------------------------
# OBJ and MTL


def _obj(folder, text):
    (folder / "m.obj").write_text(text)
    return folder / "m.obj"


def test_mtllib_outside_is_refused_and_leaks_nothing(tmp_path):
    (tmp_path / "model").mkdir()
    (tmp_path / "secret").write_text(SECRET + "\n")
    path = _obj(tmp_path / "model", "mtllib ../secret\n" + TRI + FACE)
    _fails(lambda: obj.load(path), r"^m\.obj: line 1: mtllib: '\.\./secret' is outside the "
           r"folder of m\.obj \('\.\.' leads out of it\)", SECRET)
    # allowed, a file that is no MTL is not quoted either
    _fails(lambda: obj.load(path, allow_outside_paths=True), r"^secret: line 1: not an MTL "
           "statement", SECRET)


def test_mtllib_absolute_path_is_refused(tmp_path):
    path = _obj(tmp_path, "mtllib /etc/shadow\n" + TRI + FACE)
    _fails(lambda: obj.load(path), r"^m\.obj: line 1: mtllib: '/etc/shadow' is outside the "
           r"folder of m\.obj \(an absolute path\)")


def test_mtllib_fifo_and_8gb_file(tmp_path, sparse_8gb):
    os.mkfifo(tmp_path / "pipe.mtl")
    _fails(lambda: obj.load(_obj(tmp_path, "mtllib pipe.mtl\n" + TRI + FACE)),
           r"^m\.obj: line 1: mtllib: material library 'pipe\.mtl' .* is a FIFO")
    _fails(lambda: obj.load(_obj(tmp_path, f"mtllib {sparse_8gb.name}\n" + TRI + FACE)),
           r"^m\.obj: line 1: mtllib: material library 'big\.bin' .* is larger than the ")


@pytest.mark.parametrize("key", ["map_Kd", "norm"])
def test_texture_maps_outside_are_refused(tmp_path, key):
    (tmp_path / "model").mkdir()
    Image.fromarray(np.zeros((2, 2, 3), np.uint8)).save(tmp_path / "t.png")
    (tmp_path / "model" / "a.mtl").write_text(f"newmtl a\n{key} ../t.png\n")
    path = _obj(tmp_path / "model", "mtllib a.mtl\n" + TRI + "usemtl a\n" + FACE)
    _fails(lambda: obj.load(path), rf"^a\.mtl: line 2: {key}: '\.\./t\.png' is outside the "
           r"folder of a\.mtl")


def test_texture_map_fifo(tmp_path):
    os.mkfifo(tmp_path / "t.png")
    (tmp_path / "a.mtl").write_text("newmtl a\nmap_Kd t.png\n")
    path = _obj(tmp_path, "mtllib a.mtl\n" + TRI + "usemtl a\n" + FACE)
    _fails(lambda: obj.load(path), r"^a\.mtl: line 2: map_Kd: texture file 't\.png' .* is a "
           "FIFO")


def test_nul_in_an_obj_name(tmp_path):
    _fails(lambda: obj.load(_obj(tmp_path, "mtllib a\0b.mtl\n" + TRI + FACE)),
           r"^m\.obj: line 1: mtllib: contains a NUL character")


# ---------------------------------------------------------------------------------------------
# the user's own file, and the command line


def test_the_named_file_itself_may_be_anywhere_but_must_be_a_file(tmp_path):
    os.mkfifo(tmp_path / "pipe.gltf")
    os.mkfifo(tmp_path / "pipe.toml")
    _fails(lambda: gltf.load(tmp_path / "pipe.gltf"), r"pipe\.gltf: the glTF file is a FIFO")
    _fails(lambda: sjena.load_scene(str(tmp_path / "pipe.toml")),
           r"pipe\.toml: the scene file is a FIFO")
    _fails(lambda: obj.load(tmp_path), r": the OBJ file is a folder")


def test_the_command_line_names_its_flag(tmp_path):
    (tmp_path / "model").mkdir()
    (tmp_path / "m.bin").write_bytes(TRIANGLE)
    path = _external(tmp_path / "model", "../m.bin", write_bin=False)
    _fails_cleanly(run_cli("render", path, "-o", tmp_path / "x.png", "--size", "8x8"),
                   "m.gltf: /buffers/0/uri: '../m.bin' is outside the folder of m.gltf",
                   "--allow-outside-paths allows it")
    assert not (tmp_path / "x.png").exists()
    res = run_cli("render", path, "-o", tmp_path / "x.png", "--size", "8x8",
                  "--allow-outside-paths")
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("command", ["render", "compare", "reference", "quality", "view",
                                     "batch"])
def test_every_scene_loading_command_has_the_flag(command):
    res = run_cli(command, "--help")
    assert res.returncode == 0
    assert "--allow-outside-paths" in res.stdout
