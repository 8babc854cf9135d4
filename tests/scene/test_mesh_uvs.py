"""Meshes without uvs: they draw with untextured materials, and a textured material meeting one
is a one-line error naming the node, at the point they meet."""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.geometry import primitives
from sjena.reference import metrics
from sjena.reference import raycast as rc
from sjena.scene.model import (
    Camera,
    ColorSpace,
    Material,
    Mesh,
    Node,
    Parallax,
    Scene,
    SpotLight,
    Texture,
)


def _uvless(mesh: Mesh) -> Mesh:
    return Mesh(mesh.positions, mesh.normals, None, mesh.indices, mesh.tangents,
                name="uvless")


def _normal_map() -> Texture:
    return Texture(np.full((4, 4, 3), (128, 128, 255), np.uint8), ColorSpace.LINEAR,
                   name="flat")


def test_a_mesh_may_have_no_uvs():
    cube = primitives.cube()
    m = Mesh(cube.positions, cube.normals, None, cube.indices, name="plain")
    assert m.uvs is None and not m.has_uvs and cube.has_uvs
    # Tangents are generated anyway: unit, perpendicular to the normal, w = +-1.
    t = m.tangents.astype(np.float64)
    assert np.allclose(np.linalg.norm(t[:, :3], axis=1), 1, atol=1e-5)
    assert np.allclose(np.einsum("ij,ij->i", t[:, :3], m.normals), 0, atol=1e-5)
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}
    with pytest.raises(InputError, match=r"plain\.uvs: expected 24 rows"):
        Mesh(cube.positions, cube.normals, np.zeros((3, 2)), cube.indices, name="plain")


@pytest.mark.parametrize("material", [
    Material(normal_map=_normal_map(), name="bricks"),
    Material(color_map=Texture(np.zeros((2, 2, 3), np.uint8)), name="bricks"),
    Material(normal_map=Texture(np.full((4, 4, 4), 128, np.uint8), ColorSpace.LINEAR),
             parallax=Parallax(), name="bricks"),
])
def test_textured_material_on_a_uvless_mesh_is_one_line_naming_the_node(material):
    mesh = _uvless(primitives.cube())
    with pytest.raises(InputError) as e:
        Node(mesh, material, name="crate")
    message = str(e.value)
    assert "\n" not in message
    assert message.startswith("crate: mesh 'uvless' has no uvs, but material 'bricks' has ")
    assert "give the mesh uvs" in message
    # Where they meet later: assigning either keeps the node as it was.
    node = Node(mesh, name="crate")
    plain = node.material
    with pytest.raises(InputError, match="crate: mesh 'uvless' has no uvs"):
        node.material = material
    assert node.material is plain
    textured = Node(primitives.cube(), material, name="crate")
    with pytest.raises(InputError, match="crate: mesh 'uvless' has no uvs"):
        textured.mesh = mesh
    assert textured.mesh.has_uvs


def test_a_material_textured_after_it_met_a_uvless_mesh_fails_at_render(renderer):
    material = Material(name="later")
    scene = Scene([Node(_uvless(primitives.cube()), material, name="crate")])
    material.normal_map = _normal_map()
    with pytest.raises(InputError, match="^crate: mesh 'uvless' has no uvs, but material "
                                         "'later' has normal_map"):
        renderer.render(scene, (8, 8))


def _scene(mesh: Mesh) -> Scene:
    scene = Scene(camera=Camera(eye=(1.8, 1.4, 2.5), target=(0, 0, 0), fov_y_deg=40))
    scene.add(Node(mesh, Material(diffuse=(0.7, 0.4, 0.2))))
    scene.lights.append(SpotLight.aimed((2.0, 3.0, 1.0), (0, 0, 0), casts_shadows=False))
    return scene


def test_uvless_mesh_renders_where_the_ray_caster_sees_it(renderer):
    cube = primitives.cube()
    w, h = 64, 48
    scene = _scene(_uvless(cube))
    depth = renderer.render(scene, (w, h), aov="depth")
    ref = rc.visibility(scene, w, h)
    inside = ~metrics.silhouette_mask(ref["object_id"])
    assert ref["hit"].sum() > 300
    assert ((depth > 0) == ref["hit"])[inside].all()
    # Untextured, it shades as the same mesh whose uvs are all zero (what the GPU gets).
    zero = Mesh(cube.positions, cube.normals, np.zeros((len(cube.positions), 2)), cube.indices,
                cube.tangents)
    assert np.array_equal(renderer.render(scene, (w, h)), renderer.render(_scene(zero), (w, h)))
