"""Messages for bad input name the file and the key, say what is wrong, and show no Python
internals (an object repr, a library's AttributeError): empty and mistyped glTF files, corrupt
images, folders and FIFOs given as scenes, uvs past the coordinate bound."""

import base64
import json
import os
import re

import numpy as np
import pytest

import sjena
from sjena.assets import gltf, obj
from sjena.errors import InputError
from sjena.scenes import scenefile

from .gltf_files import add_view, triangle_doc, write_doc

#: glTF 2.0's top-level arrays (glTF 2.0 schema, glTF.schema.json).
TOP_LEVEL_ARRAYS = ("accessors", "animations", "buffers", "bufferViews", "cameras", "images",
                    "materials", "meshes", "nodes", "samplers", "scenes", "skins", "textures",
                    "extensionsUsed")
WRONG = ["x", {}, 1, True, 2.5]
INTERNALS = ("object at 0x", "AttributeError", "has no attribute", "TypeError", "KeyError",
             "<_io.")


def _message(fn):
    with pytest.raises(InputError) as e:
        fn()
    text = str(e.value)
    assert "\n" not in text
    for bad in INTERNALS:
        assert bad not in text, text
    return text


def test_empty_glb_and_gltf(tmp_path):
    for name in ("m.glb", "m.gltf"):
        (tmp_path / name).write_bytes(b"")
        assert _message(lambda n=name: gltf.load(tmp_path / n)) == f"{name}: is empty: not a " \
                                                                   "glTF file"


def test_glb_without_the_magic(tmp_path):
    (tmp_path / "m.glb").write_bytes(b"not a glb at all")
    assert "not a binary glTF file" in _message(lambda: gltf.load(tmp_path / "m.glb"))


@pytest.mark.parametrize("key", TOP_LEVEL_ARRAYS)
@pytest.mark.parametrize("value", WRONG, ids=["str", "dict", "int", "bool", "float"])
def test_wrong_typed_top_level_arrays(tmp_path, key, value):
    doc = triangle_doc()
    doc[key] = value
    text = _message(lambda: gltf.load(write_doc(tmp_path / "m.gltf", doc)))
    assert text.startswith(f"m.gltf: /{key}: expected an array, got "), text


@pytest.mark.parametrize("key", ["accessors", "buffers", "bufferViews", "meshes", "nodes",
                                 "scenes"])
def test_elements_of_top_level_arrays_must_be_objects(tmp_path, key):
    doc = triangle_doc()
    doc[key] = [7] + doc[key][1:]
    text = _message(lambda: gltf.load(write_doc(tmp_path / "m.gltf", doc)))
    assert text.startswith(f"m.gltf: /{key}/0: expected an object, got the number 7"), text


@pytest.mark.parametrize(("path", "value", "message"), [
    (("meshes", 0, "primitives"), "x", "/meshes/0/primitives: expected an array"),
    (("meshes", 0, "primitives", 0), 3, "/meshes/0/primitives/0: expected an object"),
    (("meshes", 0, "primitives", 0, "attributes"), [], "/meshes/0/primitives/0/attributes: "
                                                       "expected an object"),
    (("nodes", 0, "children"), "x", "/nodes/0/children: expected an array"),
    (("scenes", 0, "nodes"), {}, "/scenes/0/nodes: expected an array"),
    (("asset",), "2.0", "/asset: expected an object"),
    (("asset", "version"), "1.0", "/asset/version: "),
], ids=["primitives", "primitive", "attributes", "children", "scene nodes", "asset",
         "version"])
def test_wrong_typed_members_name_their_key(tmp_path, path, value, message):
    doc = triangle_doc()
    target = doc
    for p in path[:-1]:
        target = target[p]
    target[path[-1]] = value
    text = _message(lambda: gltf.load(write_doc(tmp_path / "m.gltf", doc)))
    assert text.startswith(f"m.gltf: {message}"), text


def test_wrong_typed_material_members(tmp_path):
    for material, message in [
        ({"pbrMetallicRoughness": "x"}, "/materials/0/pbrMetallicRoughness: expected an object"),
        ({"normalTexture": 1}, "/materials/0/normalTexture: expected an object"),
        ({"pbrMetallicRoughness": {"baseColorTexture": []}},
         "/materials/0/pbrMetallicRoughness/baseColorTexture: expected an object"),
    ]:
        doc = triangle_doc()
        doc["materials"] = [material]
        doc["meshes"][0]["primitives"][0]["material"] = 0
        text = _message(lambda d=doc: gltf.load(write_doc(tmp_path / "m.gltf", d)))
        assert text.startswith(f"m.gltf: {message}"), text


CORRUPT_PNG = b"\x89PNG\r\n\x1a\n" + b"\0" * 40


@pytest.mark.parametrize("source", ["data", "bufferView", "file"])
def test_corrupt_image_in_gltf(tmp_path, source):
    doc = triangle_doc(TEXCOORD_0=np.zeros((3, 2), np.float32))
    if source == "data":
        image = {"uri": "data:image/png;base64," + base64.b64encode(CORRUPT_PNG).decode()}
    elif source == "bufferView":
        image = {"bufferView": add_view(doc, CORRUPT_PNG), "mimeType": "image/png"}
    else:
        (tmp_path / "bad.png").write_bytes(CORRUPT_PNG)
        image = {"uri": "bad.png"}
    doc.update(images=[image], textures=[{"source": 0}],
               materials=[{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}])
    doc["meshes"][0]["primitives"][0]["material"] = 0
    text = _message(lambda: gltf.load(write_doc(tmp_path / "m.gltf", doc)))
    # One line naming the image by its JSON pointer, saying it is corrupt, quoting none of
    # its bytes.
    assert re.match(r"m\.gltf: /images/0(/uri|/bufferView)?: .*\[image-corrupt\]$", text), text
    assert "\\x00" not in text and "\\\\x00" not in text, text


def test_corrupt_texture_in_scene_and_mtl(tmp_path):
    (tmp_path / "bad.png").write_bytes(CORRUPT_PNG)
    (tmp_path / "s.toml").write_text('[textures.t]\ntype = "file"\npath = "bad.png"\n'
                                     '[[objects]]\nmesh = { type = "cube" }\n')
    text = _message(lambda: scenefile.load(tmp_path / "s.toml"))
    assert text.startswith("s.toml: textures.t.path: ") and "cannot read texture" in text
    (tmp_path / "a.mtl").write_text("newmtl a\nmap_Kd bad.png\n")
    (tmp_path / "m.obj").write_text("mtllib a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\n"
                                    "usemtl a\nf 1/1 2/1 3/1\n")
    text = _message(lambda: obj.load(tmp_path / "m.obj"))
    assert text.startswith("a.mtl: line 2: map_Kd: ") and "cannot read texture" in text


def test_a_folder_or_fifo_given_as_a_scene(tmp_path):
    (tmp_path / "models").mkdir()
    text = _message(lambda: sjena.load_scene(str(tmp_path / "models")))
    assert text == f"{tmp_path / 'models'}: is a folder; expected a scene file (.toml), a " \
                   "model (.gltf, .glb, .obj) or a built-in scene's name (see `sjena scenes`)"
    os.mkfifo(tmp_path / "pipe")
    assert "is a FIFO (named pipe)" in _message(lambda: sjena.load_scene(str(tmp_path / "pipe")))
    assert "unknown" in _message(lambda: sjena.load_scene("no-such-scene")).lower()


def test_uvs_past_the_bound_name_the_file(tmp_path):
    """Tangents are generated for a normal-mapped mesh; its uvs' bound names the file."""
    from .gltf_files import png_bytes

    png = png_bytes(np.full((2, 2, 3), 128, np.uint8))
    uv = np.array([[0, 0], [2e9, 0], [0, 1]], np.float32)
    doc = triangle_doc(NORMAL=np.tile(np.float32([0, 0, 1]), (3, 1)), TEXCOORD_0=uv)
    doc.update(images=[{"uri": "data:image/png;base64," + base64.b64encode(png).decode()}],
               textures=[{"source": 0}], materials=[{"normalTexture": {"index": 0}}])
    doc["meshes"][0]["primitives"][0]["material"] = 0
    text = _message(lambda: gltf.load(write_doc(tmp_path / "m.gltf", doc)))
    assert text.startswith("m.gltf: meshes[0].primitives[0]: ") and "uvs" in text, text


def test_json_error_of_a_valid_looking_document(tmp_path):
    (tmp_path / "m.gltf").write_text(json.dumps(triangle_doc())[:-5])
    assert _message(lambda: gltf.load(tmp_path / "m.gltf")).startswith("m.gltf: invalid JSON")
