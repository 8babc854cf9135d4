"""`sjena normalmap` and `sjena height`: against closed-form slopes, and round trips."""

import numpy as np
import png
import pytest
from PIL import Image

from sjena.textures.heightmap import height_from_normals, normals_from_height

from ..helpers import fails_cleanly, ok, sjena

W, H = 64, 48


def _wave(kc=2, kr=1):
    """A tileable height in [0, 1] and its central-difference slopes in closed form:
    (sin(w(c+1)) - sin(w(c-1))) / 2 = cos(w c) sin(w)."""
    c, r = np.meshgrid(np.arange(W), np.arange(H))
    wc, wr = 2 * np.pi * kc / W, 2 * np.pi * kr / H
    phase = wc * c + wr * r
    h = 0.5 + 0.5 * np.sin(phase)
    dh_dc = 0.5 * np.cos(phase) * np.sin(wc)
    dh_dr = 0.5 * np.cos(phase) * np.sin(wr)
    return h, dh_dc, dh_dr


def _read16(path):
    w, h, rows, _ = png.Reader(filename=str(path)).read()
    return np.vstack(list(rows)).reshape(h, w).astype(float) / 65535


def test_normalmap_matches_closed_form_slopes(tmp_path):
    h, dh_dc, dh_dr = _wave()
    src = tmp_path / "h.png"
    with open(src, "wb") as f:
        png.Writer(W, H, greyscale=True, bitdepth=16).write(f, np.rint(h * 65535).astype(np.uint16))
    out = tmp_path / "n.png"
    strength = 6.0
    ok(sjena("normalmap", src, "-o", out, "--strength", strength))
    rgb = np.asarray(Image.open(out)).astype(float)
    n = rgb * 2 / 255 - 1
    # relief `strength` texels: x = -S dh/dc, y = +S dh/dr * H / W (v up, texture widths), z = 1
    want = np.stack([-strength * dh_dc, strength * dh_dr * H / W, np.ones_like(h)], axis=-1)
    want /= np.linalg.norm(want, axis=-1, keepdims=True)
    assert np.abs(n - want).max() < 1.5 / 255 + 1e-3
    # DirectX: the same with green negated
    out_dx = tmp_path / "n_dx.png"
    ok(sjena("normalmap", src, "-o", out_dx, "--strength", strength, "--convention", "dx"))
    dx = np.asarray(Image.open(out_dx)).astype(int)
    assert np.abs(dx[..., 1] - (255 - rgb[..., 1])).max() <= 1
    assert np.array_equal(dx[..., [0, 2]], rgb[..., [0, 2]])


def test_height_integrates_the_normal_map_back(tmp_path):
    h, _, _ = _wave(3, 2)
    h = 0.6 * h + 0.4 * np.roll(h, 7, axis=1) ** 2  # something less symmetric
    h = (h - h.min()) / (h.max() - h.min())
    src = tmp_path / "h.png"
    Image.fromarray(np.rint(h * 255).astype(np.uint8)).save(src)
    ok(sjena("normalmap", src, "-o", tmp_path / "n.png", "--strength", 5))
    res = ok(sjena("height", tmp_path / "n.png", "-o", tmp_path / "back.png"))
    back = _read16(tmp_path / "back.png")
    stored = np.rint(h * 255) / 255
    assert np.abs(back - stored).max() < 0.01
    relief = float(res.stdout.split("relief ")[1].split()[0])
    assert abs(relief - 5.0) < 0.05


def test_height_from_normals_is_least_squares_for_any_field():
    # An integrable slope field round-trips exactly (no quantisation in between).
    rng = np.random.default_rng(4)
    h = rng.random((32, 40))
    h = np.real(np.fft.ifft2(np.fft.fft2(h) * (np.abs(np.fft.fftfreq(40))[None] < 0.3)))
    h = (h - h.min()) / (h.max() - h.min())
    back, relief = height_from_normals(normals_from_height(h, 3.0))
    # Central differences cannot see the modes whose both frequencies are 0 or Nyquist (the
    # offset and checkerboards): compare without them.
    f = np.fft.fft2(h)
    f[np.ix_([0, 16], [0, 20])] = 0
    h_vis = np.real(np.fft.ifft2(f))
    h_vis = (h_vis - h_vis.min()) / (h_vis.max() - h_vis.min())
    assert np.abs(back - h_vis).max() < 1e-6


@pytest.mark.parametrize("args, needle", [
    (["normalmap", "missing.png", "-o", "n.png"], "missing.png: height map not found"),
    (["normalmap", "bad.png", "-o", "n.png"], "bad.png: cannot read height map"),
    (["normalmap", "h.png", "-o", "n.jpg"], "give a .png name"),
    (["normalmap", "h.png", "-o", "n.png", "--strength", "-1"], "--strength"),
    (["normalmap", "h.png", "-o", "n.png", "--strength", "1e308"],
     "--strength: expected a number in [0, 1e+06] (texels), got 1e+308"),
    (["height", "h.png", "-o", "x.png"], "expected an 8-bit RGB normal map"),
])
def test_bad_inputs_fail_cleanly(tmp_path, args, needle):
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(tmp_path / "h.png")
    (tmp_path / "bad.png").write_bytes(b"not a png")
    res = sjena(*args, cwd=tmp_path)
    fails_cleanly(res, needle)
    assert not (tmp_path / "n.png").exists() and not (tmp_path / "x.png").exists()
