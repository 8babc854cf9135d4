"""glTF files that break the specification's rules (or sjena's bounds): each is one InputError
naming the file and the JSON key, never a traceback, a huge allocation or a silently wrong
scene. The documents are built as JSON dicts (tests/assets/gltf_files.triangle_doc) and edited.

Breaks of the specification are refused by sjena's whole-document validation first
(sjena.assets.gltf_check), naming the JSON pointer and sjena's identifier of the problem; the
importer's own checks (sjena's bounds, and what the specification allows but sjena cannot
draw) name the key path."""

import base64
import re
import struct
import warnings
import zlib

import numpy as np
import pytest
from PIL import Image

from sjena.assets import gltf
from sjena.errors import InputError

from ..helpers import fails_cleanly, sjena
from .gltf_files import add_view, triangle_doc, write_doc


def _fails(tmp_path, doc, message):
    """Loading ``doc`` raises an InputError whose message starts with ``message``."""
    path = write_doc(tmp_path / "m.gltf", doc)
    with pytest.raises(InputError, match="^" + re.escape(message)):
        gltf.load(path)


def _loads(tmp_path, doc):
    return gltf.load(write_doc(tmp_path / "m.gltf", doc)).draw_items()[0].mesh


def _with_material(doc, material):
    doc["materials"] = [material]
    doc["meshes"][0]["primitives"][0]["material"] = 0
    return doc


TRIANGLE = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)


# ---------------------------------------------------------------------------------------------
# accessor counts


def test_huge_count_without_a_buffer_view(tmp_path):
    doc = triangle_doc(POSITION={"componentType": 5126, "count": 10**12, "type": "VEC3",
                                 "min": [0, 0, 0], "max": [0, 0, 0]})
    _fails(tmp_path, doc, "m.gltf: accessors[0].count: 1000000000000 elements is more than the "
           "268435456 sjena reads from one accessor")


def test_count_of_unstored_zeros_is_bounded(tmp_path):
    doc = triangle_doc(POSITION={"componentType": 5126, "count": 2**24 + 3, "type": "VEC3",
                                 "min": [0, 0, 0], "max": [0, 0, 0]})
    _fails(tmp_path, doc, "m.gltf: accessors[0].count: 16777219 elements without a bufferView "
           "(zeros not stored in the file) is more than the 16777216 sjena makes up")


def test_attributes_must_agree_in_count(tmp_path):
    # An unstored NORMAL of a huge count is refused before its zeros are allocated.
    doc = triangle_doc(NORMAL={"componentType": 5126, "count": 2**27, "type": "VEC3"})
    _fails(tmp_path, doc, "m.gltf: /meshes/0/primitives/0/attributes/NORMAL: accessor 1 has "
           "134217728 elements, but the attribute POSITION has 3; all attributes of a primitive "
           "have the same count [attribute-count]")


# ---------------------------------------------------------------------------------------------
# sparse accessors


@pytest.mark.parametrize(("sparse", "message"), [
    ({"count": 1}, "/accessors/0/sparse: required property 'indices' is missing"),
    ({"count": 1, "indices": {"bufferView": 1, "componentType": 5121}},
     "/accessors/0/sparse: required property 'values' is missing"),
    ({"count": 1, "indices": {"componentType": 5121}, "values": {"bufferView": 2}},
     "/accessors/0/sparse/indices: required property 'bufferView' is missing"),
    ({"count": 0, "indices": {"bufferView": 1, "componentType": 5121},
      "values": {"bufferView": 2}},
     "/accessors/0/sparse/count: 0 is out of range (expected >= 1)"),
], ids=["no indices", "no values", "indices without bufferView", "count 0"])
def test_sparse_needs_indices_and_values(tmp_path, sparse, message):
    doc = triangle_doc()
    add_view(doc, bytes([2]))
    add_view(doc, np.array([[0, 2, 0]], np.float32).tobytes())
    doc["accessors"][0]["sparse"] = sparse
    _fails(tmp_path, doc, f"m.gltf: {message}")


def test_sparse_accessor_replaces_elements(tmp_path):
    doc = triangle_doc()
    doc["accessors"][0]["sparse"] = {
        "count": 1, "indices": {"bufferView": add_view(doc, bytes([2])), "componentType": 5121},
        "values": {"bufferView": add_view(doc, np.array([[0, 2, 0]], np.float32).tobytes())}}
    doc["accessors"][0]["max"] = [1, 2, 0]  # the bounds of the replaced elements
    mesh = _loads(tmp_path, doc)
    assert np.allclose(mesh.positions[mesh.indices[0]], [[0, 0, 0], [1, 0, 0], [0, 2, 0]])


# ---------------------------------------------------------------------------------------------
# node hierarchy


def _chain(levels):
    """A document whose mesh hangs ``levels`` nodes deep: nodes[0] -> nodes[1] -> ..."""
    doc = triangle_doc()
    doc["nodes"] = [{"children": [i + 1]} for i in range(levels - 1)] + [{"mesh": 0}]
    return doc


def test_deep_hierarchy_is_an_error_not_a_recursion_error(tmp_path):
    _fails(tmp_path, _chain(2000), "m.gltf: nodes[256]: is 257 levels deep in the node "
           "hierarchy, more than the 256 sjena reads; flatten the hierarchy")


def test_hierarchy_at_the_depth_limit_loads(tmp_path):
    scene = gltf.load(write_doc(tmp_path / "m.gltf", _chain(gltf.MAX_NODE_DEPTH)))
    assert len(scene.draw_items()) == 1


def test_cycle_in_children(tmp_path):
    doc = triangle_doc()
    doc["nodes"] = [{"children": [1]}, {"children": [0], "mesh": 0}]
    _fails(tmp_path, doc, "m.gltf: /scenes/0/nodes/0: node 0 is a child of node 1; a scene "
           "lists root nodes only [scene-node-not-root]")


def test_node_with_two_parents(tmp_path):
    # Shared children would also let 40 nodes, each listing the next twice, become 2**40.
    doc = triangle_doc()
    doc["nodes"] = [{"children": [2]}, {"children": [2]}, {"mesh": 0}]
    doc["scenes"] = [{"nodes": [0, 1]}]
    _fails(tmp_path, doc, "m.gltf: /nodes/1/children/0: node 2 is already a child of node 0; "
           "a node has at most one parent [second-parent]")


# ---------------------------------------------------------------------------------------------
# magnitudes


def test_huge_positions(tmp_path):
    doc = triangle_doc(POSITION=np.array([[0, 0, 0], [3e38, 0, 0], [0, 1, 0]], np.float32))
    _fails(tmp_path, doc, "m.gltf: accessors[0]: position 1 is (3e+38, 0, 0), beyond the "
           "+-1e+09 sjena draws (meshes[0].primitives[0].attributes.POSITION); rescale the model")


def test_huge_positions_through_the_cli(tmp_path):
    # Once a ZeroDivisionError traceback from the framing camera.
    doc = triangle_doc(POSITION=np.array([[0, 0, 0], [3e38, 0, 0], [0, 3e38, 0]], np.float32))
    path = write_doc(tmp_path / "m.gltf", doc)
    fails_cleanly(sjena("render", path, "-o", tmp_path / "x.png", "--size", "16x16"),
                  "m.gltf: accessors[0]: position 1 is (3e+38, 0, 0)")


@pytest.mark.parametrize(("field", "value", "n"), [
    ("translation", [1e300, 0, 0], 3), ("scale", [1, 1e300, 1], 3),
    ("rotation", [0, 0, 1e300, 1], 4), ("matrix", [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0,
                                                   1e300, 0, 0, 1], 16)])
def test_huge_node_transforms(tmp_path, field, value, n):
    doc = triangle_doc()
    doc["nodes"][0][field] = value
    if field == "rotation":  # a unit quaternion's components are in [-1, 1] (node schema)
        _fails(tmp_path, doc, "m.gltf: /nodes/0/rotation/2: 1e+300 is out of range (expected "
               ">= -1 and <= 1) [out-of-range]")
    else:
        _fails(tmp_path, doc, f"m.gltf: nodes[0].{field}: expected {n} numbers in "
               "[-1e+09, 1e+09]")


def test_world_transform_is_bounded(tmp_path):
    # Each scale is in bounds, their product is not.
    doc = triangle_doc()
    doc["nodes"] = [{"scale": [1e5, 1e5, 1e5], "children": [1]},
                    {"scale": [1e5, 1e5, 1e5], "mesh": 0}]
    _fails(tmp_path, doc, "m.gltf: nodes[1]: its transform and its ancestors' multiply to a "
           "matrix entry of 1e+10, beyond the +-1e+09 sjena draws")


def test_world_coordinates_are_bounded(tmp_path):
    doc = triangle_doc(POSITION=TRIANGLE * 1e5)
    doc["nodes"][0]["scale"] = [1e5, 1e5, 1e5]
    _fails(tmp_path, doc, "m.gltf: nodes[0].mesh: meshes[0].primitives[0] reaches world "
           "coordinate 1e+10 (its positions through the node transforms), beyond the +-1e+09")


# ---------------------------------------------------------------------------------------------
# byteStride


def _interleaved():
    """POSITION (12 bytes) then TEXCOORD_0 (8 bytes) in each 20-byte element of one
    bufferView."""
    uv = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    data = np.concatenate([TRIANGLE, uv], axis=1).tobytes()
    doc = triangle_doc(POSITION={"componentType": 5126, "count": 3, "type": "VEC3",
                                 "min": [0, 0, 0], "max": [1, 1, 0]},
                       TEXCOORD_0={"componentType": 5126, "count": 3, "type": "VEC2"})
    view = add_view(doc, data, byteStride=20)
    doc["accessors"][0]["bufferView"] = doc["accessors"][1]["bufferView"] = view
    doc["accessors"][1]["byteOffset"] = 12
    return doc


def test_interleaved_attributes_load(tmp_path):
    mesh = _loads(tmp_path, _interleaved())
    assert np.array_equal(mesh.positions, TRIANGLE)
    assert np.allclose(mesh.uvs, [[0, 1], [1, 1], [0, 0]])  # v flipped


def test_byte_stride_smaller_than_the_element(tmp_path):
    doc = triangle_doc()
    doc["bufferViews"][0]["byteStride"] = 4
    _fails(tmp_path, doc, "m.gltf: /accessors/0: buffer view 0 has byteStride 4, less than "
           "this accessor's 12-byte elements (VEC3 FLOAT), which would overlap "
           "[stride-too-small]")


def test_byte_stride_not_a_multiple_of_four(tmp_path):
    doc = triangle_doc()
    view = add_view(doc, np.zeros(42, np.uint8).tobytes(), byteStride=14)
    doc["accessors"][0]["bufferView"] = view
    _fails(tmp_path, doc, "m.gltf: /bufferViews/1/byteStride: 14 is not a multiple of 4 "
           "[not-multiple]")


# ---------------------------------------------------------------------------------------------
# node matrices


def test_projective_node_matrix(tmp_path):
    doc = triangle_doc()
    doc["nodes"][0]["matrix"] = [1, 0, 0, 0.5, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    _fails(tmp_path, doc, "m.gltf: /nodes/0/matrix: not a translation * rotation * scale "
           "matrix: its last row is [0.5, 0.0, 0.0, 1.0], not [0, 0, 0, 1] [matrix-not-trs]")


def test_sheared_node_matrix(tmp_path):
    # glTF 2.0 "Transformations": a matrix decomposes into T * R * S, so it cannot shear.
    doc = triangle_doc()
    doc["nodes"][0]["matrix"] = [1, 0, 0, 0, 0.5, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1]
    _fails(tmp_path, doc, "m.gltf: /nodes/0/matrix: not a translation * rotation * scale "
           "matrix: columns 0 and 1 are not perpendicular (it shears) [matrix-not-trs]")


@pytest.mark.parametrize(("field", "value"), [
    ("scale", [0, 1, 1]), ("matrix", [0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1])])
def test_singular_node_transform_names_the_file(tmp_path, field, value):
    doc = triangle_doc()
    doc["nodes"][0][field] = value
    # a zero scale is a valid T * R * S (glTF allows it), but nothing sjena can draw
    _fails(tmp_path, doc, "m.gltf: nodes[0]: nodes[0].transform: is singular (zero scale?)")


# ---------------------------------------------------------------------------------------------
# material factors


@pytest.mark.parametrize(("material", "message"), [
    ({"pbrMetallicRoughness": {"baseColorFactor": [-1, 1, 1, 1]}},
     "/materials/0/pbrMetallicRoughness/baseColorFactor/0: -1 is out of range (expected >= 0 "
     "and <= 1)"),
    ({"pbrMetallicRoughness": {"baseColorFactor": [5, 1, 1, 1]}},
     "/materials/0/pbrMetallicRoughness/baseColorFactor/0: 5 is out of range (expected >= 0 "
     "and <= 1)"),
    ({"emissiveFactor": [5, 0, 0]}, "/materials/0/emissiveFactor/0: 5 is out of range "
     "(expected >= 0 and <= 1)"),
], ids=["negative base colour", "base colour above 1", "emissive above 1"])
def test_material_factors_out_of_range(tmp_path, material, message):
    _fails(tmp_path, _with_material(triangle_doc(), material), f"m.gltf: {message}")


# ---------------------------------------------------------------------------------------------
# integer attributes


@pytest.mark.parametrize(("dtype", "name"), [(np.uint8, "UNSIGNED_BYTE"),
                                             (np.uint16, "UNSIGNED_SHORT")])
def test_integer_texcoords_must_be_normalized(tmp_path, dtype, name):
    top = np.iinfo(dtype).max
    uv = np.array([[0, 0], [top, 0], [0, top]], dtype)
    _fails(tmp_path, triangle_doc(TEXCOORD_0=uv), "m.gltf: /meshes/0/primitives/0/attributes/"
           f"TEXCOORD_0: accessor 1 is VEC2 {name}; TEXCOORD_0 takes VEC2 FLOAT, VEC2 "
           "UNSIGNED_BYTE normalized, VEC2 UNSIGNED_SHORT normalized (this integer format needs "
           "KHR_mesh_quantization) [attribute-format]")
    doc = triangle_doc(TEXCOORD_0=uv)
    doc["accessors"][1]["normalized"] = True
    if uv.itemsize * 2 % 4:  # glTF 2.0 "Data Alignment": vertex elements start 4-byte aligned
        padded = np.zeros((3, 4 // uv.itemsize), dtype)
        padded[:, :2] = uv
        doc["accessors"][1]["bufferView"] = add_view(doc, padded.tobytes(), byteStride=4)
    assert np.allclose(_loads(tmp_path, doc).uvs, [[0, 1], [1, 1], [0, 0]])  # v flipped


@pytest.mark.parametrize("attribute", ["TEXCOORD_0", "NORMAL"])
def test_float_attributes_are_never_normalized(tmp_path, attribute):
    values = {"TEXCOORD_0": np.zeros((3, 2), np.float32),
              "NORMAL": np.tile(np.float32([0, 0, 1]), (3, 1))}[attribute]
    doc = triangle_doc(**{attribute: values})
    doc["accessors"][1]["normalized"] = True
    _fails(tmp_path, doc, "m.gltf: /accessors/1/normalized: only BYTE, UNSIGNED_BYTE, SHORT "
           "and UNSIGNED_SHORT components can be normalized [normalized-not-allowed]")


def test_integer_normals_are_refused(tmp_path):
    doc = triangle_doc(NORMAL=np.tile(np.uint8([0, 0, 255]), (3, 1)))
    doc["accessors"][1]["normalized"] = True
    _fails(tmp_path, doc, "m.gltf: /meshes/0/primitives/0/attributes/NORMAL: accessor 1 is "
           "VEC3 UNSIGNED_BYTE normalized; NORMAL takes VEC3 FLOAT [attribute-format]")


# ---------------------------------------------------------------------------------------------
# images


def _png_header_only(width, height):
    """A PNG whose header claims ``width`` x ``height`` RGB pixels over a few bytes of data."""
    def chunk(kind, body):
        return (struct.pack(">I", len(body)) + kind + body
                + struct.pack(">I", zlib.crc32(kind + body) & 0xFFFFFFFF))

    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 2,
                                                              0, 0, 0))
            + chunk(b"IDAT", zlib.compress(b"\0" * 10)) + chunk(b"IEND", b""))


def _textured(png, source):
    """The triangle with a base colour texture of ``png``, by data URI or by bufferView."""
    doc = triangle_doc(TEXCOORD_0=np.zeros((3, 2), np.float32))
    if source == "uri":
        image = {"uri": "data:image/png;base64," + base64.b64encode(png).decode()}
    else:
        image = {"bufferView": add_view(doc, png), "mimeType": "image/png"}
    doc.update(images=[image], textures=[{"source": 0}])
    return _with_material(doc, {"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}})


@pytest.mark.parametrize(("size", "message"), [
    ((20000, 20000), "is larger than 16384 x 16384 texels (or its header is corrupt); "
                     "downscale it"),
    ((17000, 2), "is 17000 x 2 texels, more than 16384 on a side; downscale it"),
], ids=["past PIL's limit", "past the texture side limit"])
@pytest.mark.parametrize("source", ["uri", "bufferView"])
def test_image_header_claiming_a_huge_size(tmp_path, size, message, source):
    _fails(tmp_path, _textured(_png_header_only(*size), source), f"m.gltf: images[0]: {message}")


def test_image_header_past_pils_warning_is_a_decoding_error(tmp_path):
    # 9000 x 10000 is within the side limit but past PIL's warning (89478485 pixels), which
    # must not escape as a warning turned error; the missing pixel data is the error.
    with warnings.catch_warnings():
        warnings.simplefilter("error", Image.DecompressionBombWarning)
        _fails(tmp_path, _textured(_png_header_only(9000, 10000), "uri"),
               "m.gltf: images[0].uri: cannot decode the image")


# ---------------------------------------------------------------------------------------------
# normals and tangents


def test_normals_of_other_lengths_are_refused(tmp_path):
    # glTF 2.0 "Meshes": NORMAL is unit length; a float32 norm of 3e38 once overflowed and the
    # normal became (0, 0, 0).
    _fails(tmp_path, triangle_doc(NORMAL=np.tile(np.float32([0, 0, 3e38]), (3, 1))),
           "m.gltf: /meshes/0/primitives/0/attributes/NORMAL: normal 0 has length 3e+38; "
           "normals are unit vectors [normal-not-unit]")
    _fails(tmp_path, triangle_doc(NORMAL=np.tile(np.float32([0, 0, 1.02]), (3, 1))),
           "m.gltf: /meshes/0/primitives/0/attributes/NORMAL: normal 0 has length 1.02")
    # within the tolerance: the rounding of an 8-bit quantized normal, at most
    # sqrt(3) * 0.5 / 127 = 0.0068 off unit length
    normal = np.float32(np.round(np.array([1, 1, 1]) / np.sqrt(3) * 127 + 0.5) / 127)
    assert abs(np.linalg.norm(normal) - 1) > 0.006
    mesh = _loads(tmp_path, triangle_doc(NORMAL=np.tile(normal, (3, 1))))
    assert np.allclose(mesh.normals, np.tile(normal / np.linalg.norm(normal), (3, 1)))


def test_zero_tangent(tmp_path):
    normals = np.tile(np.float32([0, 0, 1]), (3, 1))
    tangents = np.float32([[1, 0, 0, 1], [0, 0, 0, 1], [1, 0, 0, 1]])
    _fails(tmp_path, triangle_doc(NORMAL=normals, TANGENT=tangents), "m.gltf: /meshes/0/"
           "primitives/0/attributes/TANGENT: tangent 1 has length 0; tangents are unit vectors "
           "[tangent-not-unit]")


def test_tangent_handedness_is_plus_or_minus_one(tmp_path):
    # glTF 2.0 "Meshes": "The W component of each TANGENT accessor element MUST be set to 1.0
    # or -1.0."
    normals = np.tile(np.float32([0, 0, 1]), (3, 1))
    tangents = np.float32([[1, 0, 0, 1], [1, 0, 0, -1], [1, 0, 0, 0.5]])
    _fails(tmp_path, triangle_doc(NORMAL=normals, TANGENT=tangents), "m.gltf: /meshes/0/"
           "primitives/0/attributes/TANGENT: tangent 2 has w = 0.5; w is the handedness, +1 or "
           "-1 [tangent-w]")
