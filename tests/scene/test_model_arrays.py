"""The arrays a Mesh, Texture, Node or Material holds are its own copies and read-only: an
in-place edit (``mesh.indices[0, 2] = 10**6``) raises instead of reaching the GPU unchecked, and
editing the caller's array afterwards changes nothing. Assigning a new array still works, and
is checked."""

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.scene.model import Material, Mesh, Node, Texture


def _mesh_arrays():
    pos = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32)
    nrm = np.tile(np.float32([0, 0, 1]), (3, 1))
    uv = np.array([[0, 0], [1, 0], [0, 1]], np.float32)
    idx = np.array([[0, 1, 2]], np.uint32)
    tan = np.tile(np.float32([1, 0, 0, 1]), (3, 1))
    return pos, nrm, uv, idx, tan


@pytest.mark.parametrize("field", ["positions", "normals", "uvs", "indices", "tangents"])
def test_mesh_arrays_are_read_only_copies(field):
    arrays = _mesh_arrays()
    mesh = Mesh(*arrays)
    held = getattr(mesh, field)
    with pytest.raises(ValueError, match="read-only"):
        held[0, 0] = 10**6 if field == "indices" else 5.0
    given = dict(zip(["positions", "normals", "uvs", "indices", "tangents"], arrays,
                     strict=True))[field]
    before = held.copy()
    given[...] = 0  # the caller's array is not the mesh's
    assert np.array_equal(getattr(mesh, field), before)


def test_the_issue_case_raises():
    mesh = Mesh(*_mesh_arrays())
    with pytest.raises(ValueError):
        mesh.indices[0, 2] = 10**6
    assert mesh.indices.max() == 2


def test_generated_tangents_are_read_only():
    pos, nrm, uv, idx, _ = _mesh_arrays()
    mesh = Mesh(pos, nrm, uv, idx)
    assert not mesh.tangents.flags.writeable


def test_texture_data_is_a_read_only_copy():
    data = np.zeros((2, 2, 3), np.uint8)
    tex = Texture(data)
    with pytest.raises(ValueError, match="read-only"):
        tex.data[0, 0, 0] = 255
    data[...] = 9
    assert tex.data.max() == 0


@pytest.mark.parametrize("field", ["transform", "instances"])
def test_node_arrays_are_read_only_copies(field):
    m = np.eye(4)
    value = m if field == "transform" else np.stack([m, m])
    node = Node(**{field: value})
    with pytest.raises(ValueError, match="read-only"):
        getattr(node, field)[..., 0, 3] = 1.0
    value[..., 0, 3] = 7.0
    assert (getattr(node, field)[..., 0, 3] == 0).all()
    # assigning a new array still works, is checked, and is copied again
    new = value.copy()
    setattr(node, field, new)
    new[..., 0, 3] = 3.0
    assert (getattr(node, field)[..., 0, 3] == 7.0).all()
    assert not getattr(node, field).flags.writeable
    with pytest.raises(InputError):
        setattr(node, field, np.full_like(value, np.nan))


def test_default_transform_is_read_only():
    assert not Node().transform.flags.writeable


def test_material_uv_transforms_are_read_only_copies():
    m = np.eye(3)
    mat = Material(color_map_transform=m)
    m[0, 2] = 5.0
    assert mat.color_map_transform[0, 2] == 0.0
    with pytest.raises(ValueError):
        mat.color_map_transform[0, 2] = 1.0
