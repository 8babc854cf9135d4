"""sjena.show: the PNG handed to IPython's display is the rendered image."""

from __future__ import annotations

import io

import numpy as np
import pytest
from PIL import Image

import sjena


def test_show_displays_the_render(monkeypatch):
    display = pytest.importorskip("IPython.display")
    shown = []
    monkeypatch.setattr(display, "display", shown.append)
    out = sjena.show("cubes", size=(64, 48))
    assert shown == [out]
    img = np.asarray(Image.open(io.BytesIO(out.data)).convert("RGB"))
    assert np.array_equal(img, sjena.render("cubes", size=(64, 48)))


def test_show_of_a_float_aov_is_grey(monkeypatch):
    display = pytest.importorskip("IPython.display")
    monkeypatch.setattr(display, "display", lambda x: None)
    vis = np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4)
    img = np.asarray(Image.open(io.BytesIO(sjena.show(vis).data)))
    assert np.array_equal(img, np.round(vis * 255).astype(np.uint8))


def test_show_refuses_what_is_no_image():
    pytest.importorskip("IPython.display")
    with pytest.raises(sjena.InputError, match="expected a uint8"):
        sjena.show(np.zeros((4, 4, 2)))


def test_framing_camera_and_headlight_are_public():
    scene = sjena.load_scene("cubes")
    cam = sjena.framing_camera(scene)
    lo, hi = scene.bounds()
    # the bounding sphere lies inside the vertical field of view
    centre, radius = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
    d = np.linalg.norm(np.subtract(cam.eye, centre))
    assert np.degrees(np.arcsin(radius / d)) <= cam.fov_y_deg / 2 + 1e-9
    scene.camera = cam
    light = sjena.headlight(scene)
    assert isinstance(light, sjena.SpotLight)
