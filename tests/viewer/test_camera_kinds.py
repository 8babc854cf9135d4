"""The viewer's camera controller keeps an orthographic camera orthographic (zoom scales its
view, pan follows the cursor at its scale) and shows an intrinsics camera as a plain one."""

from __future__ import annotations

import numpy as np

from sjena.scene.model import Camera
from sjena.viewer.camera import CameraController


def test_orthographic_camera_stays_orthographic():
    cam = Camera.orthographic(eye=(0.0, 0.0, 8.0), target=(0, 0, 0), height_m=4.0, near=0.5,
                              far=50.0)
    c = CameraController(cam)
    first = c.camera()
    assert first.is_orthographic and first.ortho_height_m == 4.0 and first.eye == cam.eye
    c.zoom(1)
    # The view height shrinks with the distance, as a perspective view's footprint would.
    assert np.isclose(c.camera().ortho_height_m, 4.0 * c.distance / 8.0)
    assert c.camera().ortho_height_m < 4.0
    # Panning 100 pixels of a 400-pixel-high view moves by a quarter of the view height.
    height = c.camera().ortho_height_m
    eye = c.eye.copy()
    c.pan(0, 100, 400)
    np.testing.assert_allclose(c.eye - eye, [0, height / 4, 0], atol=1e-12)
    c.reset()
    assert c.camera().ortho_height_m == 4.0


def test_intrinsics_camera_is_shown_as_its_field_of_view():
    cam = Camera.from_pose(np.eye(4), (500.0, 520.0, 300.0, 250.0), (640, 480))
    shown = CameraController(cam).camera()
    assert shown.intrinsics is None and shown.intrinsics_size is None
    assert shown.fov_y_deg == cam.fov_y_deg and shown.eye == cam.eye
