"""What a TOML scene file may make sjena read (sjena.assets.access): texture ``path`` and object
``model`` files inside the scene file's folder, regular files only."""

import os
import re

import numpy as np
import pytest
from PIL import Image

import sjena
from sjena.assets.access import FileAccess
from sjena.errors import InputError
from sjena.scenes import scenefile

from .gltf_files import triangle_doc, write_doc

OBJECT = '\n[[objects]]\nmesh = { type = "cube" }\n'


def _scene(folder, text):
    (folder / "s.toml").write_text(text)
    return folder / "s.toml"


def _fails(path, message, **kw):
    with pytest.raises(InputError) as e:
        scenefile.load(path, **kw)
    assert re.search(message, str(e.value)), str(e.value)
    return str(e.value)


def _texture(path_value):
    return f'[textures.t]\ntype = "file"\npath = "{path_value}"\n' + OBJECT


@pytest.fixture
def layout(tmp_path):
    """tmp/scene (the scene's folder) and tmp/elsewhere/t.png, linked as scene/link."""
    (tmp_path / "scene").mkdir()
    (tmp_path / "elsewhere").mkdir()
    Image.fromarray(np.zeros((2, 2, 3), np.uint8)).save(tmp_path / "elsewhere" / "t.png")
    (tmp_path / "scene" / "link").symlink_to(tmp_path / "elsewhere")
    return tmp_path


@pytest.mark.parametrize(("value", "why"), [
    ("../elsewhere/t.png", "'..' leads out of it"), ("link/t.png", "a symbolic link leads out"),
    ("ABS", "an absolute path")])
def test_texture_path_outside_is_refused(layout, value, why):
    value = str(layout / "elsewhere" / "t.png") if value == "ABS" else value
    path = _scene(layout / "scene", _texture(value))
    _fails(path, rf"^s\.toml: textures\.t\.path: '{re.escape(value)}' is outside the folder of "
           rf"s\.toml \({why}.*allow_outside_paths=True allows it$")
    sf = scenefile.load(path, allow_outside_paths=True)
    assert sf.scene.draw_items()
    assert sjena.load_scene(str(path), allow_outside_paths=True).draw_items()


def test_model_outside_is_refused(layout):
    write_doc(layout / "elsewhere" / "m.gltf", triangle_doc())
    path = _scene(layout / "scene", '[[objects]]\nmodel = "../elsewhere/m.gltf"\n')
    _fails(path, r"^s\.toml: objects\[0\]\.model: '\.\./elsewhere/m\.gltf' is outside the "
           r"folder of s\.toml")
    assert scenefile.load(path, allow_outside_paths=True).scene.draw_items()


def test_a_models_files_are_relative_to_the_model(tmp_path):
    """The model's own buffer is checked against the model's folder, not the scene's."""
    (tmp_path / "models").mkdir()
    doc = triangle_doc()
    (tmp_path / "models" / "m.bin").write_bytes(
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes())
    doc["buffers"][0] = {"byteLength": 36, "uri": "m.bin"}
    write_doc(tmp_path / "models" / "m.gltf", doc)
    access = FileAccess(hash_contents=True)
    sf = scenefile.load(_scene(tmp_path, '[[objects]]\nmodel = "models/m.gltf"\n'),
                        access=access)
    assert sf.scene.draw_items()
    assert [(f.path.name, f.what) for f in access.opened] == [
        ("s.toml", "scene file"), ("m.gltf", "glTF file"), ("m.bin", "buffer file")]
    doc["buffers"][0]["uri"] = "../m.bin"  # out of the model's folder, inside the scene's
    write_doc(tmp_path / "models" / "m.gltf", doc)
    (tmp_path / "m.bin").write_bytes((tmp_path / "models" / "m.bin").read_bytes())
    _fails(tmp_path / "s.toml", r"^s\.toml: objects\[0\]\.model: m\.gltf: /buffers/0/uri: "
           r"'\.\./m\.bin' is outside the folder of m\.gltf")


def test_fifo_texture_and_nul(tmp_path):
    os.mkfifo(tmp_path / "t.png")
    _fails(_scene(tmp_path, _texture("t.png")), r"^s\.toml: textures\.t\.path: texture file "
           r"'t\.png' \(.*\) is a FIFO \(named pipe\), not a file")
    _fails(_scene(tmp_path, _texture("a\\u0000b.png")), r"^s\.toml: textures\.t\.path: contains "
           "a NUL character")
