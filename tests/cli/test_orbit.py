"""`sjena orbit`: the video's frames are the renderer's frames of a circle of cameras."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

import sjena
from sjena.cli.main import main
from sjena.cli.orbit import orbit_cameras


def test_orbit_cameras_keep_radius_height_and_target():
    cam = sjena.load_scene("shadows").camera
    cams = orbit_cameras(cam, 8)
    target = np.asarray(cam.target)
    r0 = np.linalg.norm(np.subtract(cam.eye, target))
    assert np.allclose(cams[0].eye, cam.eye)
    for c in cams:
        assert np.allclose(c.target, cam.target)
        assert math.isclose(np.linalg.norm(np.subtract(c.eye, target)), r0, rel_tol=1e-9)
        assert math.isclose(c.eye[1], cam.eye[1], abs_tol=1e-9)  # up is +y: same height
    # evenly spaced angles, a full turn without repeating the first frame
    a = [math.atan2(c.eye[2] - target[2], c.eye[0] - target[0]) for c in cams]
    steps = np.diff(np.unwrap(a))
    assert np.allclose(steps, steps[0]) and math.isclose(abs(steps[0]), 2 * math.pi / 8)


def test_gif_frames_are_the_rendered_orbit(tmp_path, capsys):
    out = tmp_path / "o.gif"
    assert main(["orbit", "cubes", "-o", str(out), "--frames", "4", "--seconds", "1",
                 "--size", "96x64"]) == 0
    with Image.open(out) as im:
        assert im.n_frames == 4
        im.seek(2)
        frame = np.asarray(im.convert("RGB"), dtype=np.float64)
    scene = sjena.load_scene("cubes")
    scene.camera = orbit_cameras(scene.camera, 4)[2]
    truth = sjena.render(scene, size=(96, 64)).astype(np.float64)
    # GIF keeps 256 colours a frame: close, not equal.
    assert np.abs(frame - truth).mean() < 6.0
    assert not list(tmp_path.glob(".o.gif.*"))  # no temporary file left


def test_mp4_decodes_to_the_frames(tmp_path):
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "o.mp4"
    assert main(["orbit", "shadows", "-o", str(out), "--frames", "6", "--seconds", "1",
                 "--size", "96x64"]) == 0
    reader = imageio_ffmpeg.read_frames(str(out))
    meta = reader.__next__()
    assert tuple(meta["size"]) == (96, 64)
    frames = [np.frombuffer(f, np.uint8).reshape(64, 96, 3) for f in reader]
    assert len(frames) == 6
    first = sjena.render("shadows", size=(96, 64)).astype(np.float64)
    assert np.abs(frames[0].astype(np.float64) - first).mean() < 4.0  # H.264 is lossy


@pytest.mark.parametrize("args, message", [
    (["-o", "x.avi"], "unsupported video format '.avi'"),
    (["-o", "x.gif", "--frames", "0"], "--frames: expected 1..100000"),
    (["-o", "x.gif", "--seconds", "0"], "--seconds: expected a positive number"),
    (["-o", "x.gif", "--frames", "1000", "--seconds", "1"], "outside 0.1..240"),
])
def test_bad_arguments_are_one_line(tmp_path, capsys, args, message, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["orbit", "cubes", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]
    assert not list(tmp_path.iterdir())


def test_missing_video_extra_names_the_install(tmp_path, capsys, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import raises ImportError
    assert main(["orbit", "cubes", "-o", str(tmp_path / "o.mp4")]) == 2
    assert "pip install 'sjena[video]'" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())
