"""Bad input to the renderer's entry points: one InputError naming the field, never a
traceback from deep inside the renderer, and nothing rendered with a wrong guess."""

import numpy as np
import pytest

import sjena
from sjena import InputError, RenderSettings
from sjena.scene.model import Node, Scene

from .scenes import quad_mesh


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"normal_mapping": "off"}, "normal_mapping: expected True or False, got 'off'"),
    ({"shadows": None}, "shadows: expected True or False, got None"),
    ({"shadows": 1}, "shadows: expected True or False, got 1"),
    ({"aov_light": 1.5}, r"aov_light: expected a light index \(an integer\), got 1.5"),
    ({"aov_light": True}, "aov_light: expected a light index"),
    ({"aov": "albedo"}, "aov: expected one of 'color', 'visibility'"),
    ({"pipeline": "vulkan"}, "pipeline: expected one of 'raster', 'compute', got 'vulkan'"),
])
def test_render_settings_reject_wrong_types(kwargs, message):
    with pytest.raises(InputError, match=message):
        RenderSettings(**kwargs)


def test_render_settings_take_numpy_scalars():
    s = RenderSettings(normal_mapping=np.bool_(False), aov_light=np.int64(0))
    assert s.normal_mapping is False and type(s.aov_light) is int


def _scene():
    return Scene([Node(quad_mesh(1.0), name="quad")], [sjena.SpotLight(position=(0, 3, 0),
                 direction=(0, -1, 0))], name="lab")


@pytest.mark.parametrize(("edit", "message"), [
    (lambda s: setattr(s, "camera", None), "lab.camera: expected a sjena Camera, got NoneType"),
    (lambda s: setattr(s, "lights", 3), "lab.lights: expected a list of lights, got int"),
    (lambda s: s.lights.append("sun"), r"lab.lights\[1\]: expected a SpotLight, PointLight or "
                                       "DirectionalLight, got str"),
    (lambda s: setattr(s, "nodes", 3), "lab.nodes: expected a list of Nodes, got int"),
    (lambda s: s.nodes.append(None), r"lab.nodes\[1\]: expected a sjena Node, got NoneType"),
    (lambda s: s.nodes[0].children.append(7), r"quad.children\[0\]: expected a sjena Node, got "
                                              "int"),
])
def test_scene_parts_of_the_wrong_type_are_named(renderer, edit, message):
    scene = _scene()
    renderer.render(scene, (8, 8))  # renders; the edit below comes after a first frame
    edit(scene)
    with pytest.raises(InputError, match=message):
        renderer.render(scene, (8, 8))


def test_render_many_names_the_camera_that_is_not_one(renderer):
    scene = _scene()
    own = scene.camera
    cameras = [sjena.Camera(eye=(0, 4, 1)), "front"]
    frames = renderer.render_many(scene, cameras, (8, 8))
    with pytest.raises(InputError, match=r"cameras\[1\]: expected a sjena Camera, got str"):
        list(frames)
    assert scene.camera is own  # the scene's own camera is put back


def test_instances_with_nan_say_so_not_the_shape():
    inst = np.tile(np.eye(4), (3, 1, 1))
    inst[2, 0, 3] = np.nan
    with pytest.raises(InputError, match=r"q.instances: contains NaN or infinity \(matrix 2, 1 "
                                         r"such\)"):
        Node(quad_mesh(1.0), instances=inst, name="q")
    with pytest.raises(InputError, match=r"q.instances: expected a \(K, 4, 4\) array, got shape "
                                         r"\(3, 4\)"):
        Node(quad_mesh(1.0), instances=np.zeros((3, 4)), name="q")
