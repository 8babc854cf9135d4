"""Bad input to the reference, the output writers, the figures and the quality reports: one
InputError naming the argument, never a raw numpy / PIL / pypng / pathlib error, a silently
wrong result, a stray file or a process killed for memory."""

from __future__ import annotations

import io
import math
import os

import numpy as np
import png
import pytest
from PIL import Image

import sjena
from sjena import quality as q
from sjena.errors import InputError
from sjena.limits import MAX_IMAGE_SIDE
from sjena.reference import raycast as rc
from sjena.render.figures import side_by_side
from sjena.render.output import encode, save

from .test_reference import box_scene

# ---------------------------------------------------------------------------------- reference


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


def test_dilate_checks_radius_and_mask():
    m = np.zeros((5, 6), bool)
    m[2, 3] = True
    for radius in (-1, 1.5, True, "2", 10 ** 6):
        with pytest.raises(InputError, match="radius"):
            rc.dilate(m, radius)
    for bad in (m.astype(float), m.astype(np.uint8), np.zeros(5, bool)):
        with pytest.raises(InputError, match="mask"):
            rc.dilate(bad, 1)
    # a radius as large as the largest image side is fine and cheap: everything is reached
    assert rc.dilate(m, MAX_IMAGE_SIDE).all()
    assert not rc.dilate(np.zeros((5, 6), bool), MAX_IMAGE_SIDE).any()
    assert rc.dilate(m, 0).tolist() == m.tolist()


def test_dilate_matches_the_square_by_brute_force():
    rng = np.random.default_rng(1)
    for shape, radius in (((9, 13), 1), ((9, 13), 3), ((4, 20), 7), ((1, 1), 2)):
        m = rng.random(shape) < 0.08
        want = np.zeros(shape, bool)
        for r, c in zip(*np.nonzero(m), strict=True):
            want[max(0, r - radius):r + radius + 1, max(0, c - radius):c + radius + 1] = True
        assert rc.dilate(m, radius).tolist() == want.tolist(), (shape, radius)


def test_scored_mask_checks_the_refs_dtypes():
    ids = np.zeros((4, 4), np.int32)
    good = {"hit": ids >= 0, "object_id": ids, "n_dot_l": np.ones((4, 4)),
            "in_cone": np.ones((4, 4), bool)}
    for key, value in (("n_dot_l", np.full((4, 4), "x")), ("in_cone", np.full((4, 4), 0.5)),
                       ("hit", np.ones((4, 4))), ("object_id", np.zeros((4, 4)))):
        with pytest.raises(InputError, match=f"ref\\['{key}'\\]: expected"):
            rc.scored_mask({**good, key: value})
    assert rc.scored_mask(good).shape == (4, 4)


def test_shadow_metrics_wants_a_shadow_factor_in_0_1():
    truth = np.array([[1, 1, 0, 0]] * 3, float)
    mask = np.ones(truth.shape, bool)
    for rendered in (truth * 255, np.full(truth.shape, 5.0), truth - 0.5):
        with pytest.raises(InputError, match=r"rendered: expected values in \[0, 1\]"):
            rc.shadow_metrics(rendered, truth, mask)
    # float32 rounding just past 1 (a cascade blend) is still a shadow factor
    m = rc.shadow_metrics(np.where(truth == 1, np.float32(1 + 1e-7), 0), truth, mask)
    assert m["misclassified"] == 0
    # unscored pixels are not judged
    outside = truth * 1.0
    outside[0, 0] = 255
    mask[0, 0] = False
    assert rc.shadow_metrics(outside, truth, mask)["scored"] == 11


def test_penumbra_error_rejects_a_nan_or_out_of_range_truth():
    soft = np.full((6, 6), 0.5)
    rendered = np.full((6, 6), 0.4)
    mask = np.ones((6, 6), bool)
    for bad in (np.nan, 2.0, -0.5):
        s = soft.copy()
        s[3, 3] = bad
        with pytest.raises(InputError, match="soft_truth"):
            rc.penumbra_error(rendered, s, mask)
    assert rc.penumbra_error(rendered, soft, mask) == pytest.approx(0.1)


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


# ------------------------------------------------------------------------------------- output


def _rgb(h=12, w=16):
    return np.arange(h * w * 3, dtype=np.uint8).reshape(h, w, 3)


def test_save_parses_the_aov(tmp_path):
    img = _rgb()
    for aov in ("COLOR", "color", sjena.AOV.COLOR):
        p = save(tmp_path / "c.png", img, aov=aov)
        with Image.open(p) as im:
            assert im.mode == "RGB" and np.array_equal(np.asarray(im), img)
    for aov in (None, "bogus", 3):
        with pytest.raises(InputError, match="aov: expected one of 'color', 'visibility'"):
            save(tmp_path / "x.png", img, aov=aov)
    vis = np.linspace(0, 1, 12, dtype=np.float32).reshape(3, 4)
    save(tmp_path / "v.png", vis, aov=sjena.AOV.VISIBILITY)
    w, h, rows, info = png.Reader(filename=str(tmp_path / "v.png")).read()
    assert (w, h, info["bitdepth"], info["greyscale"]) == (4, 3, 16, True)


@pytest.mark.parametrize("aov, array, needle", [
    ("color", np.zeros((12, 16)), "expected (H, W, 3) uint8 for aov 'color', got (12, 16) float64"),
    ("color", np.zeros((12, 16, 3)), "(H, W, 3) uint8"),  # float [0, 1] would be all black
    ("color", np.full((2, 2, 3), 300), "got (2, 2, 3) int64"),  # would wrap to 44
    ("color", np.zeros((2, 2, 4), np.uint8), "got (2, 2, 4) uint8"),
    ("color", np.zeros((2, 2, 5), np.uint8), "got (2, 2, 5) uint8"),
    ("color", np.zeros(6, np.uint8), "got (6,) uint8"),
    ("color", np.zeros((0, 4, 3), np.uint8), "is empty"),
    ("color", np.zeros((2, 2, 3), object), "got (2, 2, 3) object"),
    ("color", "x", "got str"),
    ("visibility", np.zeros((2, 2, 3), np.float32), "expected (H, W) float for aov 'visibility'"),
    ("visibility", np.zeros(4, np.float32), "got (4,) float32"),
    ("visibility", np.zeros((0, 3), np.float32), "is empty"),
    ("visibility", np.full((2, 2), np.nan, np.float32), "NaN"),
    ("visibility", np.full((2, 2), 255.0), "expected values [0, 1]"),
    ("visibility", np.zeros((2, 2), object), "got (2, 2) object"),
    ("visibility", np.zeros((2, 2), bool), "got (2, 2) bool"),
    ("normal", np.zeros((2, 2), np.float32), "expected (H, W, 3) float for aov 'normal'"),
    ("normal", np.zeros((2, 2, 4), np.float32), "got (2, 2, 4) float32"),
    ("normal", np.full((2, 2, 3), 2.0), "expected values [-1, 1]"),
    ("tangent", np.full((2, 2, 3), np.inf), "infinity"),
    ("depth", np.full((2, 2), -1.0), "expected values >= 0"),
    ("depth", np.full((2, 2), 1e39), "beyond float32"),
    ("cascade", np.full((2, 2), np.nan, np.float32), "NaN"),
    ("cascade", np.full((2, 2), 7.0, np.float32), "cascade indices -1..3"),
    ("cascade", np.full((2, 2), 0.5, np.float32), "cascade indices -1..3"),
])
def test_encode_checks_the_array_per_aov(tmp_path, aov, array, needle):
    for suffix in (".png", ".npy"):
        with pytest.raises(InputError, match="array: ") as e:
            encode(array, aov, suffix)
        assert needle in str(e.value)
    with pytest.raises(InputError, match="array: "):
        save(tmp_path / "bad.png", array, aov)
    assert list(tmp_path.iterdir()) == []  # nothing written, no .tmp left


def test_encode_accepts_what_the_renderer_returns():
    f = np.float32
    vis = np.array([[0.0, 0.5], [1.0, 1 + 1e-7]], f)  # a blend can round just past 1
    normal = np.array([[[0, 0, 1], [1, 0, 0]], [[0, -1, 0], [0, 0, 0]]], f)
    depth = np.array([[0.0, 50.0], [100.0, 250.0]], f)  # beyond far: clipped to 65535
    cascade = np.array([[-1, 0], [1, 3]], f)
    for aov, a in (("visibility", vis), ("shadow_depth", vis), ("shadow_map", vis),
                   ("normal", normal), ("tangent", normal), ("depth", depth),
                   ("cascade", cascade), ("cascade", cascade.astype(np.int32))):
        got = np.load(io.BytesIO(encode(a, aov, ".npy")))
        assert got.dtype == np.float32 and np.array_equal(got, a.astype(f)), aov
        assert encode(a, aov, ".png")[:8] == b"\x89PNG\r\n\x1a\n"
    _, _, rows, _ = png.Reader(bytes=encode(depth, "depth", ".png", far=100.0)).read()
    assert np.array(list(rows)).tolist() == [[0, 32768], [65535, 65535]]
    with Image.open(io.BytesIO(encode(cascade, "cascade", ".png"))) as im:
        assert np.asarray(im)[1, 1].tolist() == [235, 200, 40]


def test_encode_checks_far_and_suffix():
    depth = np.ones((2, 2), np.float32)
    for far in (0, -1, math.nan, math.inf, "100", None, True):
        with pytest.raises(InputError, match="far: expected a number"):
            encode(depth, "depth", ".png", far=far)
    for suffix in (".bmp", "", None, "png"):
        with pytest.raises(InputError, match="suffix: expected one of .png, .npy"):
            encode(_rgb(), "color", suffix)
    assert encode(_rgb(), "color", ".PNG")[:4] == b"\x89PNG"


def test_save_checks_the_path_and_leaves_nothing_on_failure(tmp_path, monkeypatch):
    for path in (None, 5, b"x.png"):
        with pytest.raises(InputError, match="path: expected a file name"):
            save(path, _rgb())
    with pytest.raises(InputError, match=r"\.bmp"):
        save(tmp_path / "x.bmp", _rgb())
    # a failure while writing leaves neither the target nor a temporary file
    target = tmp_path / "keep.png"
    save(target, _rgb())
    before = target.read_bytes()

    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", broken)
    with pytest.raises(sjena.OutputError, match="No space left"):
        save(target, _rgb(4, 4))
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.png"]


# ------------------------------------------------------------------------------------ figures


def test_side_by_side_checks_its_arguments():
    a, b = _rgb(10, 8), _rgb(14, 6)
    cases = [
        (([], []), "images: expected at least one image"),
        (("x", ["a"]), "images: expected a list"),
        (([a.astype(float) / 255], ["a"]), r"images\[0\]: expected an \(H, W, 3\) uint8"),
        (([a, a[..., 0]], ["a", "b"]), r"images\[1\]"),
        (([a, np.zeros((0, 4, 3), np.uint8)], ["a", "b"]), r"images\[1\]: is empty"),
        (([a, b], ["a"]), r"labels: expected one per image \(2\), got 1"),
        (([a], "a"), "labels: expected a list"),
        (([a], [5]), r"labels\[0\]: expected a string"),
        (([a], ["two\nlines"]), r"labels\[0\]: expected one line"),
    ]
    for (images, labels), needle in cases:
        with pytest.raises(InputError, match=needle):
            side_by_side(images, labels)
    for gap in (1.5, -5, True, 10 ** 6):
        with pytest.raises(InputError, match="gap"):
            side_by_side([a], ["a"], gap=gap)
    for bg in ("zz", (255, 255), (0, 0, 300), (0.5, 0, 0), None):
        with pytest.raises(InputError, match="background"):
            side_by_side([a], ["a"], background=bg)
    fig = side_by_side([a, b], ("a", "b"), gap=0, background=[0, 0, 0])
    assert fig.dtype == np.uint8 and fig.shape[1] == 14 and fig.shape[2] == 3


# ------------------------------------------------------------------------------------ quality


def _report():
    h, w = 12, 20
    cols = np.arange(w)[None].repeat(h, 0)
    soft = np.clip((cols - 5.5) / 6.0, 0, 1).astype(np.float32)
    hard = {"visibility": (cols >= 10).astype(np.float32), "hit": np.ones((h, w), bool),
            "object_id": np.zeros((h, w), np.int32), "in_cone": np.ones((h, w), bool),
            "n_dot_l": np.ones((h, w))}
    mask = rc.scored_mask(hard)
    row = q.QualityRow("synthetic", 0, "SpotLight", "pcf", 512, None, w, h, "point",
                       **{k: v for k, v in q.score(soft, hard, soft, mask, False).items()
                          if k != "truth"}, gpu_ms=1.0)
    return q.QualityReport([row], hard, soft, mask, 512, images={("pcf", None): soft})


def test_evaluate_checks_image_map_size_renderer_filters_and_sizes(renderer):
    for size in (0, -5, "x", math.nan, 2048.0, True):
        with pytest.raises(InputError, match="image_map_size"):
            q.evaluate("shadows", (32, 18), ["hard"], [256], image_map_size=size)
    with pytest.raises(InputError, match="renderer: expected a sjena Renderer"):
        q.evaluate("shadows", (32, 18), ["hard"], [256], renderer="x")
    with pytest.raises(InputError, match="progress"):
        q.evaluate("shadows", (32, 18), ["hard"], [256], progress="no")
    with pytest.raises(InputError, match="filters: expected filter names"):
        q.evaluate("shadows", (32, 18), 5, [256], renderer=renderer)
    with pytest.raises(InputError, match="sizes: expected a list of integers"):
        q.evaluate("shadows", (32, 18), ["hard"], 5, renderer=renderer)
    for bad in (16, 2.5, b"512"):
        with pytest.raises(InputError, match="sizes"):
            q.parse_sizes(bad)
    with pytest.raises(InputError, match="cascades"):
        q.parse_cascades(3)
    assert q.parse_sizes(np.array([512, 256])) == [512, 256]
    # an image_map_size far from every listed size keeps the nearest, not a math error
    report = q.evaluate("shadows", (32, 18), ["hard"], [256], samples=1, renderer=renderer,
                        image_map_size=10 ** 400)
    assert report.image_map_size == 256


def test_mosaic_checks_crop_zoom_and_report(tmp_path):
    report = _report()
    p = tmp_path / "m.png"
    for zoom in (-1, 0, 1.5, "2"):
        with pytest.raises(InputError, match="zoom"):
            q.mosaic(p, report, zoom=zoom)
    with pytest.raises(InputError, match="zoom: 3 panels of 12 x 1000 pixels"):
        q.mosaic(p, report, zoom=1000)  # would allocate a 36,000-pixel-wide figure
    for crop in ("a", 0, -3, None):
        with pytest.raises(InputError, match="crop"):
            q.mosaic(p, report, crop=crop)
    for bad in (None, report.rows):
        with pytest.raises(InputError, match="report: expected the QualityReport"):
            q.mosaic(p, bad)
    with pytest.raises(InputError, match="path"):
        q.mosaic(None, report)
    assert list(tmp_path.iterdir()) == []
    with Image.open(q.mosaic(p, report, crop=8, zoom=2)) as im:
        assert im.format == "PNG" and im.height > 16


def test_table_csv_and_plot_check_rows_and_paths(tmp_path):
    report = _report()
    for bad in (None, "rows", report, [report.rows[0], {"filter": "pcf"}]):
        with pytest.raises(InputError, match="rows"):
            q.table(bad)
        with pytest.raises(InputError, match="rows"):
            q.write_csv(tmp_path / "q.csv", bad)
        with pytest.raises(InputError, match="rows"):
            q.plot(tmp_path / "q.png", bad)
    with pytest.raises(InputError, match="give a .png name"):
        q.plot(tmp_path / "q.txt", report.rows)
    for path in (None, 5):
        with pytest.raises(InputError, match="path"):
            q.write_csv(path, report.rows)
        with pytest.raises(InputError, match="path"):
            q.plot(path, report.rows)
    with pytest.raises(InputError, match="title"):
        q.plot(tmp_path / "q.png", report.rows, title=5)
    with pytest.raises(InputError, match="out_dir"):
        q.write_outputs(None, report)
    with pytest.raises(InputError, match="report"):
        q.write_outputs(tmp_path, None)
    assert list(tmp_path.iterdir()) == []
    assert "pcf" in q.table(tuple(report.rows))
    paths = q.write_outputs(tmp_path, report)
    assert sorted(p.name for p in paths.values()) == ["errors", "mosaic.png", "quality.csv",
                                                      "quality.png", "views.csv"]


@pytest.mark.parametrize("shape", [(0, 5), (5, 0), (0, 0)])
def test_dilate_of_an_empty_mask_is_empty(shape):
    from sjena.reference.raycast import dilate

    out = dilate(np.zeros(shape, bool), 2)
    assert out.shape == shape and out.dtype == np.bool_
