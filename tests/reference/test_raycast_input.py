"""Bad input to the ray-cast reference (sjena.reference.raycast): one InputError naming the
argument, never a raw numpy or embree error, rays that silently miss, or a process killed for
memory."""

from __future__ import annotations

import numpy as np
import pytest

from sjena.errors import InputError
from sjena.limits import MAX_IMAGE_SIDE
from sjena.reference import raycast as rc

from .box_scenes import box_scene, occluder_scene


def test_visibility_validates_arguments():
    s = box_scene()
    with pytest.raises(InputError, match="light_index"):
        rc.visibility(s, 8, 8, light_index=1)
    with pytest.raises(InputError, match="width"):
        rc.visibility(s, 0, 8)
    with pytest.raises(InputError, match="scene"):
        rc.visibility("nope", 8, 8)
    with pytest.raises(InputError, match="camera"):
        rc.pixel_rays(None, 8, 8)
    rs = rc.RayScene(s)
    with pytest.raises(InputError, match="origins"):
        rs.intersect(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(InputError, match="dirs"):
        rs.intersect(np.zeros((3, 3)), np.zeros((2, 3)))
    with pytest.raises(InputError, match="dirs"):
        rs.intersect(np.zeros((1, 3)), np.zeros((1, 3)))
    with pytest.raises(InputError, match="tfar"):
        rs.occluded(np.zeros((2, 3)), np.ones((2, 3)), tfar=[1, 2, 3])


def test_soft_visibility_validates():
    s = occluder_scene(0, 0, None)
    with pytest.raises(InputError, match="samples"):
        rc.soft_visibility(s, 8, 8, samples=10)
    with pytest.raises(InputError, match=r"samples: must be a perfect square \(k x k strata\) of "
                                         r"at most 4096, got 10000"):
        rc.soft_visibility(s, 8, 8, samples=100 * 100)
    with pytest.raises(InputError, match="radius"):
        rc.soft_visibility(s, 8, 8, radius=-1)


def test_image_sides_are_capped_as_the_renderer_caps_them():
    s = box_scene()
    for w, h in ((10 ** 5, 10 ** 5), (8, MAX_IMAGE_SIDE + 1)):
        with pytest.raises(InputError, match=f"(width|height): expected an integer in \\[1, "
                                             f"{MAX_IMAGE_SIDE}\\]"):
            rc.pixel_rays(s.camera, w, h)
    with pytest.raises(InputError, match="width"):
        rc.visibility(s, 10 ** 6, 10 ** 6)
    with pytest.raises(InputError, match="height"):
        rc.soft_visibility(s, 8, 10 ** 6)
    o, d = rc.pixel_rays(s.camera, MAX_IMAGE_SIDE, 1)  # the limit itself is fine
    assert o.shape == d.shape == (MAX_IMAGE_SIDE, 3)


def test_soft_visibility_seed_must_be_a_non_negative_integer():
    s = box_scene()
    for seed in (-1, 1.5, None, True, "0"):
        with pytest.raises(InputError, match="seed"):
            rc.soft_visibility(s, 8, 8, samples=4, seed=seed)
    assert rc.soft_visibility(s, 8, 8, samples=4, seed=np.int64(7)).shape == (8, 8)


def test_rays_beyond_float32_are_rejected_not_missed():
    rs = rc.RayScene(box_scene())
    down = np.array([[0.0, -1.0, 0.0]])
    with pytest.raises(InputError, match="origins: expected values within"):
        rs.intersect([[0.0, 1e39, 0.0]], down)
    with pytest.raises(InputError, match="dirs: expected non-zero directions of length"):
        rs.intersect([[0.0, 10.0, 0.0]], down * 1e-50)
    with pytest.raises(InputError, match="dirs"):
        rs.occluded([[0.0, 10.0, 0.0]], down * 1e-12, tfar=np.inf)
    with pytest.raises(InputError, match="dirs"):
        rs.visible_along([[0.0, 0.0, 3.0]], [[0.0, 1.0, 0.0]], -down * 1e-50)
    with pytest.raises(InputError, match="targets"):
        rs.visible([[0.0, 0.0, 3.0]], [[0.0, 1.0, 0.0]], [[0.0, 1e300, 0.0]])
    # short but representable directions still hit: t is in their units
    h = rs.intersect([[0.0, 10.0, 0.0]], down * 1e-6)
    assert h.hit[0] and h.t[0] == pytest.approx(8e6)
