"""Cameras from poses and intrinsics, and orthographic cameras, against the formulas they come
from: OpenCV's pinhole projection (u = fx x / z + cx, v = fy y / z + cy, in numpy) and the batch
manifest's K."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sjena.batch.views import CameraPose, intrinsics
from sjena.errors import InputError
from sjena.scene import transforms as tf
from sjena.scene.model import Camera

#: OpenCV's camera axes are OpenGL's with y and z negated.
CV_FROM_GL = np.diag([1.0, -1.0, -1.0, 1.0])


def _rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    q = q * np.sign(np.diag(r))
    return q if np.linalg.det(q) > 0 else -q


def _pose_cv(rng) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3] = _rotation(rng)
    m[:3, 3] = rng.uniform(-3, 3, 3)
    return m


def _opencv_pixels(world_from_camera_cv, k, points) -> np.ndarray:
    """OpenCV's projection, written out: camera point x_c = R^T (X - t), then K."""
    r, t = world_from_camera_cv[:3, :3], world_from_camera_cv[:3, 3]
    xc = (points - t) @ r  # rows: R^T (X - t)
    return np.stack([k[0, 0] * xc[:, 0] / xc[:, 2] + k[0, 2],
                     k[1, 1] * xc[:, 1] / xc[:, 2] + k[1, 2]], axis=1)


def _sjena_pixels(camera: Camera, size, points) -> np.ndarray:
    w, h = size
    ndc = tf.transform_points(camera.clip_from_world(w / h), points)
    return np.stack([(ndc[:, 0] + 1) / 2 * w, (1 - ndc[:, 1]) / 2 * h], axis=1)


def _points_in_front(rng, world_from_camera_cv, n=50) -> np.ndarray:
    xc = np.column_stack([rng.uniform(-1, 1, (n, 2)), rng.uniform(1, 8, n)])
    xc[:, :2] *= xc[:, 2:3]
    return xc @ world_from_camera_cv[:3, :3].T + world_from_camera_cv[:3, 3]


@pytest.mark.parametrize("seed", range(4))
def test_pose_and_k_project_points_where_opencv_does(seed):
    rng = np.random.default_rng(seed)
    size = (640, 480)
    # Off-centre principal point and non-square pixels: an off-axis projection.
    k = np.array([[610.0, 0.0, 301.5], [0.0, 575.0, 262.25], [0.0, 0.0, 1.0]])
    pose_cv = _pose_cv(rng)
    points = _points_in_front(rng, pose_cv)
    want = _opencv_pixels(pose_cv, k, points)
    cam_cv = Camera.from_pose(pose_cv, k, size, convention="opencv", near=0.5, far=20.0)
    np.testing.assert_allclose(_sjena_pixels(cam_cv, size, points), want, atol=1e-8)
    # The same camera given as OpenGL axes and as four numbers.
    cam_gl = Camera.from_pose(pose_cv @ CV_FROM_GL, (610.0, 575.0, 301.5, 262.25), size,
                              near=0.5, far=20.0)
    np.testing.assert_allclose(_sjena_pixels(cam_gl, size, points), want, atol=1e-8)
    # Depth: the near and far planes map to -1 and +1 (OpenGL), whatever K is.
    ahead = pose_cv[:3, 3] + pose_cv[:3, 2] * np.array([[0.5], [20.0]])
    z = tf.transform_points(cam_cv.clip_from_world(4 / 3), ahead)[:, 2]
    np.testing.assert_allclose(z, [-1.0, 1.0], atol=1e-9)
    # At twice the size, K scales: every pixel coordinate doubles.
    np.testing.assert_allclose(_sjena_pixels(cam_cv, (1280, 960), points), 2 * want, atol=1e-7)
    np.testing.assert_allclose(cam_cv.intrinsics_matrix((1280, 960)), k * [[2], [2], [1]])
    assert cam_cv.intrinsics_matrix(size).tolist() == k.tolist()


def test_fov_and_orthographic_poses():
    rng = np.random.default_rng(7)
    pose_cv = _pose_cv(rng)
    points = _points_in_front(rng, pose_cv)
    cam = Camera.from_pose(pose_cv, convention="opencv", fov_y_deg=50.0)
    assert cam.intrinsics is None and cam.fov_y_deg == 50.0
    f = 240 / math.tan(math.radians(25))
    k = np.array([[f, 0, 320], [0, f, 240], [0, 0, 1]])
    np.testing.assert_allclose(_sjena_pixels(cam, (640, 480), points),
                               _opencv_pixels(pose_cv, k, points), atol=1e-8)
    np.testing.assert_allclose(cam.intrinsics_matrix((640, 480)), k, atol=1e-12)
    # Orthographic: a camera point (x, y) lands at (w/2 + x / m, h/2 + y / m), m metres a pixel.
    ortho = Camera.from_pose(pose_cv, convention="opencv", ortho_height_m=3.0, near=0.5,
                             far=20.0)
    assert ortho.is_orthographic
    xc = (points - pose_cv[:3, 3]) @ pose_cv[:3, :3]
    metres_per_px = 3.0 / 480
    want = np.column_stack([320 + xc[:, 0] / metres_per_px, 240 + xc[:, 1] / metres_per_px])
    np.testing.assert_allclose(_sjena_pixels(ortho, (640, 480), points), want, atol=1e-8)
    with pytest.raises(InputError, match="orthographic camera has no pinhole"):
        ortho.intrinsics_matrix((640, 480))


@pytest.mark.parametrize("size", [(640, 480), (333, 517)])
def test_the_batch_manifests_k_round_trips(size):
    """What a manifest records (K, world_from_camera, clip_from_view, as batch/views.py's
    describe writes them) rebuilds the camera it came from."""
    pose = CameraPose(eye=(3.0, 2.0, 4.0), target=(0.2, 0.5, -0.1), up=(0.0, 1.0, 0.0),
                      fov_y_deg=37.0, near=0.2, far=40.0)
    cam = Camera(**dataclasses.asdict(pose))
    w, h = size
    k = intrinsics(pose, size)
    world_from_camera = np.linalg.inv(cam.view_from_world())
    again = Camera.from_pose(world_from_camera, k, size, near=pose.near, far=pose.far)
    np.testing.assert_allclose(again.clip_from_view(w / h), cam.clip_from_view(w / h),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(again.view_from_world(), cam.view_from_world(), atol=1e-12)
    assert again.fov_y_deg == pytest.approx(pose.fov_y_deg, rel=1e-12)
    np.testing.assert_allclose(again.intrinsics_matrix(size), k, rtol=1e-12)


def test_orthographic_camera():
    cam = Camera.orthographic(eye=(0, 0, 5), target=(0, 0, 0), height_m=2.0, near=1.0, far=9.0)
    assert cam.is_orthographic and cam.ortho_height_m == 2.0
    np.testing.assert_allclose(cam.forward_ws(), [0, 0, -1])
    # View height 2 m, width 2 * aspect: the corners of the view at any depth map to +-1.
    pts = np.array([[2.0, 1.0, 0.0], [-2.0, -1.0, -3.0], [0.0, 0.0, 4.0]])
    ndc = tf.transform_points(cam.clip_from_world(2.0), pts)
    np.testing.assert_allclose(ndc[:, :2], [[1, 1], [-1, -1], [0, 0]], atol=1e-12)
    np.testing.assert_allclose(ndc[:, 2], [-1 + 2 * (5 - 1) / 8, -1 + 2 * (8 - 1) / 8, -1],
                               atol=1e-12)


def test_bad_cameras_are_one_line_each():
    pose = np.eye(4)
    k = [[500.0, 0, 320], [0, 500.0, 240], [0, 0, 1]]
    cases = [
        (lambda: Camera.from_pose(pose, [[500.0, 2.0, 320], [0, 500, 240], [0, 0, 1]],
                                  (640, 480)), "intrinsics: K has skew 2"),
        (lambda: Camera.from_pose(pose, (500.0, -1.0, 320, 240), (640, 480)),
         "focal lengths fx, fy must be > 0"),
        (lambda: Camera.from_pose(pose, k), "size: required with intrinsics"),
        (lambda: Camera.from_pose(pose, k, (640, 480), fov_y_deg=40.0),
         "exactly one of .* got intrinsics, fov_y_deg"),
        (lambda: Camera.from_pose(pose), "exactly one of .* got none"),
        (lambda: Camera.from_pose(pose, fov_y_deg=40.0, size=(640, 480)),
         "size: only intrinsics need"),
        (lambda: Camera.from_pose(np.diag([2.0, 1, 1, 1]), fov_y_deg=40.0),
         "pose: its 3x3 part is not a rotation"),
        (lambda: Camera.from_pose(np.diag([-1.0, 1, 1, 1]), fov_y_deg=40.0),
         "pose: its 3x3 part mirrors"),
        (lambda: Camera.from_pose(pose, fov_y_deg=40.0, convention="directx"),
         "convention: expected one of opengl, opencv"),
        (lambda: Camera.from_pose(np.zeros((3, 4)), fov_y_deg=40.0), "pose: expected a"),
        (lambda: Camera(intrinsics=(500, 500, 320, 240)), "intrinsics_size: required"),
        (lambda: Camera(intrinsics=(500, 500, 320, 240), intrinsics_size=(640, 480)),
         "camera.fov_y_deg: the intrinsics fix the vertical field of view"),
        (lambda: Camera(intrinsics_size=(640, 480)), "intrinsics_size: given without"),
        (lambda: Camera(ortho_height_m=0.0),
         r"camera.ortho_height_m: expected a number in \(0.0, "),
        (lambda: Camera.orthographic((0, 0, 1), (0, 0, 0), height_m=float("nan")),
         "camera.ortho_height_m"),
    ]
    for make, message in cases:
        with pytest.raises(InputError, match=message) as e:
            make()
        assert "\n" not in str(e.value)


def test_an_intrinsics_camera_takes_frames_of_its_aspect_only():
    cam = Camera.from_pose(np.eye(4), (500.0, 520.0, 300.0, 250.0), (640, 480))
    assert cam.check_size((320, 240)) == (320, 240) and cam.check_size((1920, 1440))
    with pytest.raises(InputError) as e:
        cam.check_size((800, 800))
    assert str(e.value) == (
        "camera.intrinsics: K is for 640x480 images, and a 800x800 frame has another aspect "
        "ratio (it would be stretched); render at 640x480 or a size of aspect 4:3 (K scales "
        "with it), or give K for 800x800")
    with pytest.raises(InputError, match="K is for 640x480 images .aspect 1.33333."):
        cam.clip_from_view(1.0)
    # The field of view follows K and cannot be assigned apart from it.
    with pytest.raises(InputError, match="camera.fov_y_deg: the intrinsics fix"):
        cam.fov_y_deg = 30.0
    plain = dataclasses.replace(cam, intrinsics=None, intrinsics_size=None, fov_y_deg=30.0)
    assert plain.clip_from_view(1.0).shape == (4, 4)
