"""The reference ray caster's camera rays for orthographic and off-axis (intrinsics) cameras,
against the rays written out in numpy from each camera's definition."""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.reference import raycast as rc
from sjena.scene.model import Camera, Mesh, Node, Scene, SpotLight

W, H = 40, 30


def test_orthographic_rays_are_parallel_from_the_eyes_plane():
    eye, target = np.array([2.0, 3.0, 4.0]), np.array([0.0, 0.5, 0.0])
    cam = Camera.orthographic(eye=eye, target=target, height_m=3.0, near=0.5, far=20.0)
    o, d = rc.pixel_rays(cam, W, H)
    forward = (target - eye) / np.linalg.norm(target - eye)
    right = np.cross(forward, [0, 1, 0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    np.testing.assert_allclose(d, np.tile(forward, (W * H, 1)), atol=1e-6)
    # Pixel (r, c)'s centre lies (c + 0.5) / W across the view's width from its left edge.
    cc, rr = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    x = (cc.ravel() / W - 0.5) * 3.0 * W / H
    y = (0.5 - rr.ravel() / H) * 3.0
    want = eye + x[:, None] * right + y[:, None] * up
    np.testing.assert_allclose(o, want, atol=1e-5)


def test_intrinsics_rays_follow_k():
    """Ray of pixel (r, c) in OpenCV camera axes: ((c + 0.5 - cx) / fx, (r + 0.5 - cy) / fy, 1)."""
    pose_cv = np.eye(4)
    pose_cv[:3, :3] = [[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]  # looks along +x
    pose_cv[:3, 3] = [-3.0, 1.0, 0.5]
    fx, fy, cx, cy = 52.0, 47.0, 13.25, 19.5  # off-centre, non-square pixels
    cam = Camera.from_pose(pose_cv, (fx, fy, cx, cy), (W, H), convention="opencv")
    o, d = rc.pixel_rays(cam, W, H)
    cc, rr = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    ray_cv = np.column_stack([(cc.ravel() - cx) / fx, (rr.ravel() - cy) / fy, np.ones(W * H)])
    want = ray_cv @ pose_cv[:3, :3].T
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    np.testing.assert_allclose(d, want, atol=1e-6)
    np.testing.assert_allclose(o, np.tile(pose_cv[:3, 3], (W * H, 1)), atol=1e-6)
    with pytest.raises(InputError, match="K is for 40x30 images, and a 40x40 frame"):
        rc.pixel_rays(cam, 40, 40)


def _wall(z: float) -> Mesh:
    """A 4 m square facing +z at depth z."""
    p = np.array([[-2, -2, z], [2, -2, z], [2, 2, z], [-2, 2, z]], float)
    return Mesh(p, np.tile([0, 0, 1.0], (4, 1)), None, np.array([[0, 1, 2], [0, 2, 3]]))


def test_orthographic_depth_is_view_depth_and_clipped_per_ray():
    cam = Camera.orthographic(eye=(0, 0, 5), target=(0, 0, 0), height_m=2.0, near=1.0,
                              far=10.0)
    scene = Scene([Node(_wall(0.0))], [SpotLight(position=(0, 0, 4), direction=(0, 0, -1))],
                  cam)
    ref = rc.visibility(scene, W, H)
    assert ref["hit"].all()
    np.testing.assert_allclose(ref["depth"], 5.0, rtol=1e-6)
    # A wall nearer than the near plane is clipped away everywhere, as the rasteriser does.
    scene.nodes = [Node(_wall(4.5))]
    assert not rc.visibility(scene, W, H)["hit"].any()
