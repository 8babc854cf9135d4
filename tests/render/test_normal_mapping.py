"""Normal mapping and Blinn-Phong against numpy: exact small renders."""

import dataclasses

import numpy as np
import pytest

from sjena.scene.model import Material, Mesh
from sjena.textures.procedural import (
    constant_normal_map,
    decode_normals,
    encode_normals,
    flat_normal_map,
)

from ..helpers import angle_deg, srgb
from .small_scenes import pixel_points_on_ground, top_down_light, top_down_scene

SIZE = (48, 40)
TILT_TS = np.array([0.35, -0.25, 0.9])


def _expected_ts(normal_ts, convention="gl", strength=1.0):
    """The numpy reference decode of what the map stores, then the strength rule."""
    texel = encode_normals(np.asarray(normal_ts, float)[None, None], convention)
    n = decode_normals(texel, convention)[0, 0].astype(np.float64)
    n[:2] *= strength
    return n / np.linalg.norm(n)


@pytest.mark.parametrize("convention, strength, mirrored", [
    ("gl", 1.0, False), ("dx", 1.0, False), ("gl", 0.5, False), ("gl", 2.0, False),
    ("gl", 1.0, True),
])
def test_normal_aov_decodes_the_map_through_the_tangent_frame(renderer, convention, strength,
                                                              mirrored):
    tex = constant_normal_map(TILT_TS)
    if convention == "dx":  # the same physical tilt, stored the DirectX way
        tex = dataclasses.replace(tex, data=encode_normals(np.broadcast_to(
            TILT_TS / np.linalg.norm(TILT_TS), tex.data.shape), "dx"))
    mat = Material(normal_map=tex, normal_map_strength=strength, normal_map_convention=convention)
    scene = top_down_scene(mat, top_down_light(), half=2.0)
    if mirrored:  # handedness w = -1: the bitangent flips from -Z to +Z
        m = scene.nodes[0].mesh
        tangents = m.tangents.copy()
        tangents[:, 3] = -1.0
        scene.nodes[0].mesh = Mesh(m.positions, m.normals, m.uvs, m.indices, tangents)
    n_ws = renderer.render(scene, SIZE, aov="normal")
    n_ts = _expected_ts(TILT_TS, convention, strength)
    b_ws = np.array([0.0, 0.0, 1.0 if mirrored else -1.0])
    want = n_ts[0] * np.array([1.0, 0, 0]) + n_ts[1] * b_ws + n_ts[2] * np.array([0, 1.0, 0])
    err = angle_deg(n_ws.reshape(-1, 3), want[None])
    assert err.max() < 0.05, err.max()


def test_normal_mapping_off_gives_the_vertex_normal(renderer):
    mat = Material(normal_map=constant_normal_map(TILT_TS))
    scene = top_down_scene(mat, top_down_light(), half=2.0)
    n_ws = renderer.render(scene, SIZE, aov="normal", normal_mapping=False)
    assert np.abs(n_ws - [0, 1, 0]).max() < 1e-6


def test_flat_normal_map_equals_vertex_normal_shading(renderer):
    light = top_down_light()
    flat = renderer.render(top_down_scene(Material(normal_map=flat_normal_map(), shininess=20),
                                          light), SIZE)
    plain = renderer.render(top_down_scene(Material(shininess=20), light), SIZE)
    assert np.abs(flat.astype(int) - plain.astype(int)).max() <= 1


@pytest.mark.parametrize("shadows", [False, True])
def test_tilted_normal_map_gives_the_analytic_blinn_phong_value(renderer, shadows):
    mat = Material(ambient=(0.9, 0.8, 0.7), diffuse=(0.6, 0.7, 0.8), specular=(0.5, 0.4, 0.3),
                   shininess=24.0, normal_map=constant_normal_map(TILT_TS))
    light = top_down_light(ambient=(0.05, 0.06, 0.07), diffuse=(0.9, 0.85, 0.8),
                           specular=(0.7, 0.7, 0.7))
    scene = top_down_scene(mat, light, half=2.0)
    w, h = SIZE
    got = renderer.render(scene, SIZE, shadows=shadows).astype(np.float64)

    p = pixel_points_on_ground(scene, w, h)
    n_ts = _expected_ts(TILT_TS)
    n = n_ts[0] * np.array([1.0, 0, 0]) + n_ts[1] * np.array([0, 0, -1.0]) + n_ts[2] * np.array(
        [0, 1.0, 0])
    l_vec = np.asarray(light.position) - p
    l_dir = l_vec / np.linalg.norm(l_vec, axis=-1, keepdims=True)
    v = np.asarray(scene.camera.eye) - p
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    hv = l_dir + v
    hv /= np.linalg.norm(hv, axis=-1, keepdims=True)
    ndl = np.maximum(l_dir @ n, 0)
    spec = np.where(ndl > 0, np.maximum(hv @ n, 0) ** mat.shininess, 0)
    lin = (np.multiply(mat.ambient, light.ambient) + ndl[..., None] * np.multiply(
        mat.diffuse, light.diffuse) + spec[..., None] * np.multiply(mat.specular, light.specular))
    want = np.round(srgb(lin) * 255)
    assert np.abs(got - want).max() <= 1.0, np.abs(got - want).max()


def test_tangent_aov_is_the_tangent_frame(renderer):
    scene = top_down_scene(Material(normal_map=constant_normal_map(TILT_TS)), top_down_light(),
                           half=2.0)
    t_ws = renderer.render(scene, SIZE, aov="tangent")
    assert np.abs(t_ws - [1.0, 0.0, 0.0]).max() < 1e-5  # the quad's analytic tangent, +X
    scene.nodes[0].transform = np.diag([1.0, 1.0, 1.0, 1.0]) @ _rotation_y(90.0)
    t_ws = renderer.render(scene, SIZE, aov="tangent")
    assert np.abs(t_ws - [0.0, 0.0, -1.0]).max() < 1e-5  # rotated with the object


def _rotation_y(deg):
    from sjena.scene import transforms as tf

    return tf.rotation((0, 1, 0), deg)
