"""Orthographic and off-axis (intrinsics) cameras in the renderer, against independent
references: the pixel square a cube must cover (numpy), the exact ray caster's depth, Blinn-Phong
written out for a constant view direction, and cascade boxes holding the frustum corners that K
or the orthographic view define."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sjena import CascadeSettings, ShadowSettings
from sjena.errors import InputError
from sjena.geometry.primitives import cube, plane, uv_sphere
from sjena.reference import metrics
from sjena.reference import raycast as rc
from sjena.render.cascades import cascade_views, corners_sphere, slice_corners, split_distances
from sjena.scene import transforms as tf
from sjena.scene.model import Camera, DirectionalLight, Material, Node, Scene, SpotLight

PIPELINES = ("raster", "compute")
#: An off-axis camera: OpenCV pose looking at the origin from (4, 3, 5), principal point off
#: the centre, non-square pixels.
K_SIZE = (160, 120)
K = np.array([[150.0, 0.0, 70.0], [0.0, 170.0, 68.0], [0.0, 0.0, 1.0]])


def _pose_looking_at(eye, target) -> np.ndarray:
    """world_from_camera in OpenCV axes (x right, y down, z forward)."""
    z = np.subtract(target, eye) / np.linalg.norm(np.subtract(target, eye))
    x = np.cross(z, [0.0, -1.0, 0.0])
    x /= np.linalg.norm(x)
    m = np.eye(4)
    m[:3, 0], m[:3, 1], m[:3, 2], m[:3, 3] = x, np.cross(z, x), z, eye
    return m


def _objects() -> list[Node]:
    return [Node(plane((10.0, 10.0)), Material(), casts_shadows=False, name="ground"),
            Node(cube(1.0), Material(), tf.translation((0, 0.5, 0)), name="box"),
            Node(uv_sphere(0.6, 48, 24), Material(), tf.translation((1.5, 0.6, -1.0)),
                 name="sphere")]


def _cameras() -> dict[str, Camera]:
    return {
        "orthographic": Camera.orthographic(eye=(5.0, 4.0, 6.0), target=(0, 0.3, 0),
                                            height_m=6.0, near=0.5, far=30.0),
        "intrinsics": Camera.from_pose(_pose_looking_at((4.0, 3.0, 5.0), (0, 0.3, 0)), K,
                                       K_SIZE, convention="opencv", near=0.5, far=30.0),
    }


@pytest.mark.parametrize("pipeline", PIPELINES)
@pytest.mark.parametrize("axis", ["z", "x"])
def test_orthographic_cube_covers_exactly_its_pixel_square(renderer, pipeline, axis):
    w, h, height_m = 64, 48, 2.0
    eye = (0.0, 0.0, 5.0) if axis == "z" else (5.0, 0.0, 0.0)
    cam = Camera.orthographic(eye=eye, target=(0, 0, 0), height_m=height_m, near=1.0, far=9.0)
    scene = Scene([Node(cube(1.0), Material())], [SpotLight(position=eye, direction=(
        -np.asarray(eye) / 5.0))], cam)
    depth = renderer.render(scene, (w, h), aov="depth", pipeline=pipeline)
    # Pixel (r, c) samples the view point x = ((c + 0.5) / w - 0.5) * width_m, y likewise down
    # from the top; the cube's face covers |x|, |y| <= 0.5.
    metres_per_px = height_m / h
    x = ((np.arange(w) + 0.5) - w / 2) * metres_per_px
    y = (h / 2 - (np.arange(h) + 0.5)) * metres_per_px
    want = (np.abs(y)[:, None] <= 0.5) & (np.abs(x)[None, :] <= 0.5)
    assert want.sum() == 24 * 24
    assert np.array_equal(depth > 0, want)
    np.testing.assert_allclose(depth[want], 4.5, rtol=1e-6)  # the face is 4.5 m from the eye


@pytest.mark.parametrize("pipeline", PIPELINES)
@pytest.mark.parametrize("kind", ["orthographic", "intrinsics"])
def test_reference_sees_the_same_depth_as_the_renderer(renderer, pipeline, kind):
    cam = _cameras()[kind]
    w, h = K_SIZE
    scene = Scene(_objects(), [SpotLight.aimed((-3.0, 5.0, 2.0), (0, 0, 0))], cam)
    depth = renderer.render(scene, (w, h), aov="depth", pipeline=pipeline)
    ref = rc.visibility(scene, w, h)
    hit = ref["hit"]
    assert hit.mean() > 0.5
    assert ((depth > 0) == hit).mean() > 0.999
    both = hit & (depth > 0) & ~metrics.silhouette_mask(ref["object_id"])
    view = cam.view_from_world()
    p = ref["position_ws"].astype(np.float64)
    view_depth = -(p @ view[2, :3] + view[2, 3])
    assert np.abs(depth[both] - view_depth[both]).max() < 1e-4 * view_depth[both].max()
    if kind == "orthographic":  # the reference's distance along a parallel ray is view depth
        np.testing.assert_allclose(ref["depth"][both], view_depth[both], rtol=1e-5)


def test_a_frame_of_another_aspect_than_k_is_one_line(renderer):
    scene = Scene(_objects(), [SpotLight.aimed((-3.0, 5.0, 2.0), (0, 0, 0))],
                  _cameras()["intrinsics"])
    with pytest.raises(InputError) as e:
        renderer.render(scene, (100, 100))
    assert str(e.value).startswith("camera.intrinsics: K is for 160x120 images, and a 100x100 "
                                   "frame has another aspect ratio")
    assert renderer.render(scene, (320, 240)).shape == (240, 320, 3)  # K scales


def _srgb(c: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 encoding."""
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


@pytest.mark.parametrize("pipeline", PIPELINES)
def test_orthographic_shading_sees_one_view_direction(renderer, pipeline):
    """A flat plane under a directional light seen by an orthographic camera has one colour:
    normal, light and view direction are the same at every point. Blinn-Phong written out."""
    light_dir = np.array([0.3, -1.0, 0.4])
    light = DirectionalLight(direction=tuple(light_dir), ambient=(0.05, 0.05, 0.05),
                             diffuse=(0.6, 0.6, 0.6), specular=(1.0, 1.0, 1.0))
    material = Material(ambient=(1.0, 1.0, 1.0), diffuse=(0.5, 0.4, 0.3),
                        specular=(0.8, 0.8, 0.8), shininess=8.0)
    eye, target = np.array([0.0, 3.0, 2.0]), np.zeros(3)
    ortho = Camera.orthographic(eye=tuple(eye), target=(0, 0, 0), height_m=1.0, near=0.5,
                                far=10.0)
    scene = Scene([Node(plane((20.0, 20.0)), material)], [light], ortho)
    img = renderer.render(scene, (64, 48), shadows=False, pipeline=pipeline).astype(int)
    n = np.array([0.0, 1.0, 0.0])
    to_light = -light_dir / np.linalg.norm(light_dir)
    to_eye = (eye - target) / np.linalg.norm(eye - target)
    half = (to_light + to_eye) / np.linalg.norm(to_light + to_eye)
    spec = max(n @ half, 0.0) ** material.shininess
    linear = (np.multiply(material.ambient, light.ambient)
              + np.multiply(material.diffuse, light.diffuse) * max(n @ to_light, 0.0)
              + np.multiply(material.specular, light.specular) * spec)
    want = np.round(_srgb(linear) * 255)
    assert np.abs(img - want).max() <= 1, (img.reshape(-1, 3).min(0), img.max((0, 1)), want)
    # A perspective camera at the same eye sees the highlight move across the plane: the test
    # tells the two apart.
    scene.camera = Camera(eye=tuple(eye), target=(0, 0, 0), fov_y_deg=60.0)
    persp = renderer.render(scene, (64, 48), shadows=False, pipeline=pipeline).astype(int)
    assert np.ptp(persp.reshape(-1, 3), axis=0).max() > 10


def _frustum_corners_ws(cam: Camera, aspect: float, depth: float) -> np.ndarray:
    """The four corners of the view at view depth ``depth``, from the camera's definition."""
    eye = np.asarray(cam.eye)
    fwd = cam.forward_ws()
    right = np.cross(fwd, cam.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    if cam.is_orthographic:
        hh = cam.ortho_height_m / 2
        offsets = [(sx * hh * aspect, sy * hh) for sx in (-1, 1) for sy in (-1, 1)]
    else:
        # K: pixel u across [0, w] is x / d = (u - cx) / fx; v down is -y / d = (v - cy) / fy.
        (fx, fy, cx, cy), (w, h) = cam.intrinsics, cam.intrinsics_size
        offsets = [((u - cx) / fx * depth, -(v - cy) / fy * depth) for u in (0, w)
                   for v in (0, h)]
    return np.array([eye + fwd * depth + right * x + up * y for x, y in offsets])


@pytest.mark.parametrize("kind", ["orthographic", "intrinsics"])
def test_cascades_hold_the_frustum_slices(kind):
    cam = _cameras()[kind]
    aspect = K_SIZE[0] / K_SIZE[1]
    light = DirectionalLight(direction=(0.8, -1.0, -0.5),
                             cascades=CascadeSettings(count=3, max_distance_m=20.0))
    views = cascade_views(light, cam, aspect, [(0, 0, 1024)] * 3)
    splits = split_distances(cam.near, 20.0, 3, light.cascades.split_lambda)
    for k, v in enumerate(views):
        corners = np.vstack([_frustum_corners_ws(cam, aspect, d) for d in splits[k:k + 2]])
        ndc = tf.transform_points(v.clip_from_world, corners)
        assert np.abs(ndc[:, :2]).max() <= 1.0 + 1e-9, (k, ndc)


def test_slice_sphere_is_the_closed_form_on_a_symmetric_frustum():
    """Smallest sphere centred on the axis of a symmetric slice (tangents tx, ty) between depths
    a and b: centre z = (a + b)(1 + k2) / 2 clamped into [a, b], k2 = tx^2 + ty^2."""
    fov, aspect = 50.0, 1.6
    ty = math.tan(math.radians(fov / 2))
    tx, k2 = ty * aspect, ty * ty * (1 + aspect * aspect)
    proj = tf.perspective(fov, aspect, 0.1, 100.0)
    for a, b in [(0.1, 1.0), (1.0, 6.0), (6.0, 100.0)]:
        z = min(max(0.5 * (a + b) * (1 + k2), a), b)
        r = math.sqrt(max((z - a) ** 2 + a * a * k2, (b - z) ** 2 + b * b * k2))
        centre, radius = corners_sphere(*slice_corners(proj, a, b))
        np.testing.assert_allclose(centre, [0, 0, -z], atol=1e-9 * b)
        assert radius == pytest.approx(r, rel=1e-12)
    assert tx > 0


@pytest.mark.parametrize("kind", ["orthographic", "intrinsics"])
def test_directional_shadows_against_the_reference(renderer, kind):
    w, h = 320, 240
    cam = _cameras()[kind]
    light = DirectionalLight(direction=(0.8, -1.0, -0.5),
                             shadow=ShadowSettings(filter="hard", map_size=1024),
                             cascades=CascadeSettings(count=3, max_distance_m=30.0))
    scene = Scene(_objects(), [light], cam)
    ref = rc.visibility(scene, w, h)
    mask = metrics.scored_mask(ref)
    m = metrics.shadow_metrics(renderer.render(scene, (w, h), aov="visibility"), ref["visibility"],
                          mask)
    assert m["shadowed"] > 1000, m
    assert m["leak"] < 0.02 and m["acne"] < 0.003 and m["outline_error"] < 0.25, m
