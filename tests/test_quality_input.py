"""Bad input to sjena.quality (evaluate, the report writers): one InputError naming the
argument, never a raw numpy / matplotlib / pathlib error, a stray file, or a figure too large
to allocate."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PIL import Image

from sjena import quality as q
from sjena.errors import InputError
from sjena.reference.metrics import scored_mask


def _report():
    h, w = 12, 20
    cols = np.arange(w)[None].repeat(h, 0)
    soft = np.clip((cols - 5.5) / 6.0, 0, 1).astype(np.float32)
    hard = {"visibility": (cols >= 10).astype(np.float32), "hit": np.ones((h, w), bool),
            "object_id": np.zeros((h, w), np.int32), "in_cone": np.ones((h, w), bool),
            "n_dot_l": np.ones((h, w))}
    mask = scored_mask(hard)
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
