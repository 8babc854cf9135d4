"""Per-view shadow metrics and error pictures (sjena.quality_views, sjena.quality): checked on
synthetic images against counts made here, and end to end through `sjena quality`."""

from __future__ import annotations

import csv
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from sjena import quality as q
from sjena import quality_views as qv
from sjena.reference import metrics
from sjena.scene.model import DirectionalLight, PointLight, SpotLight


def _glsl_cube_face(d):
    """shaders/shadow_mapping/shadow_mapping.glsl's cube_face(), line by line."""
    a = np.abs(d)
    if a[0] >= a[1] and a[0] >= a[2]:
        return 0 if d[0] > 0 else 1
    if a[1] >= a[2]:
        return 2 if d[1] > 0 else 3
    return 4 if d[2] > 0 else 5


def test_cube_faces_follow_the_shaders_rule():
    rng = np.random.default_rng(1)
    d = rng.normal(size=(4000, 3))
    d[:300, 1] = d[:300, 0]  # ties between axes
    d[300:600, 2] = -d[300:600, 1]
    d[600:700] = np.round(d[600:700])
    light = np.array([0.3, 1.9, -0.2])
    got = qv.cube_faces((d + light).reshape(40, 100, 3), light).ravel()
    want = [_glsl_cube_face(v) for v in (d + light) - light]
    assert np.array_equal(got, want)
    assert set(got) == set(range(6))
    nan = qv.cube_faces(np.full((1, 2, 3), np.nan), light)
    assert (nan == -1).all()


def _synthetic(h=60, w=80, seed=0):
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:h, :w]
    point = ((xx - 40) ** 2 + (yy - 30) ** 2 > 15 ** 2).astype(np.float32)  # a round shadow
    d = np.hypot(xx - 40, yy - 30)
    soft = np.clip((d - 12) / 6, 0, 1).astype(np.float32)
    rendered = np.clip(point + rng.normal(0, 0.3, point.shape), 0, 1).astype(np.float32)
    mask = np.ones((h, w), bool)
    mask[:, :3] = False
    mask[rng.random((h, w)) < 0.05] = False
    hard = {"visibility": point, "hit": np.ones((h, w), bool)}
    return rendered, hard, soft, mask


@pytest.mark.parametrize("area", [False, True])
def test_view_rows_add_up_to_the_whole_image(area):
    rendered, hard, soft, mask = _synthetic()
    index = np.where(np.arange(80)[None, :] < 37, 0, 1) * np.ones((60, 1), int)
    index[:5] = 2  # a third view along the top
    rows = qv.view_rows(rendered, hard, soft, mask, index, ("a", "b", "c"), area, scene="s",
                        light=0, filter="pcf", map_size=64, cascades=None)
    whole = q.score(rendered, hard, soft, mask, area)
    assert [r.view for r in rows] == ["a", "b", "c"]
    assert sum(r.misclassified for r in rows) == whole["misclassified"] > 0
    assert sum(r.boundary_pixels for r in rows) == whole["boundary_pixels"] > 0
    assert sum(r.scored for r in rows) == whole["scored"]
    assert sum(r.lit for r in rows) == whole["lit"]
    assert sum(r.shadowed for r in rows) == whole["shadowed"]
    acne = sum(r.acne * r.lit for r in rows if r.lit)
    leak = sum(r.leak * r.shadowed for r in rows if r.shadowed)
    assert acne == pytest.approx(whole["acne"] * whole["lit"])
    assert leak == pytest.approx(whole["leak"] * whole["shadowed"])
    # each view's own counts, made here
    truth = soft if area else hard["visibility"]
    for k, r in enumerate(rows):
        v = mask & (index == k)
        lit = v & (truth == 1)
        assert r.lit == lit.sum()
        if r.lit:
            assert r.acne == pytest.approx((lit & (rendered < 0.9)).sum() / lit.sum())
        pen = metrics.dilate(mask & (soft > 0) & (soft < 1), 2) & mask & (index == k)
        assert r.penumbra_pixels == pen.sum()
        if pen.any():
            assert r.penumbra_error == pytest.approx(np.abs(rendered - soft)[pen].mean())


def test_view_index_by_light_type():
    h, w = 4, 5
    pos = np.zeros((h, w, 3))
    pos[..., 0] = np.linspace(-2, 2, w)
    pos[..., 2] = 1.0
    hit = np.ones((h, w), bool)
    hit[0, 0] = False
    hard = {"hit": hit, "position_ws": pos}
    spot = qv.view_index(SpotLight(), hard)
    assert spot[0, 0] == -1 and (spot[hit] == 0).all()
    point = qv.view_index(PointLight(position=(0.0, 0.0, 0.0)), hard)
    assert point[1].tolist() == [1, 1, 4, 0, 0]
    aov = np.full((h, w), 2.0)
    aov[1, 1] = -1.0
    sun = qv.view_index(DirectionalLight(), hard, aov)
    assert sun[1, 1] == -1 and sun[0, 0] == -1 and sun[2, 3] == 2
    with pytest.raises(q.InputError, match="cascade"):
        qv.view_index(DirectionalLight(), hard)
    assert qv.view_names(PointLight())[0] == "+X"
    assert qv.view_names(DirectionalLight(), 3) == ("cascade 0", "cascade 1", "cascade 2")


def test_error_image_marks_leak_acne_and_right_pixels():
    point = np.array([[1, 1, 0, 0, 1]], np.float32)
    soft = np.array([[1, 1, 0, 0.5, 1]], np.float32)
    rendered = np.array([[1, 0.2, 0, 0.9, 1]], np.float32)
    mask = np.array([[True, True, True, True, False]])
    img = qv.error_image(rendered, {"visibility": point}, soft, mask, area_light=False)
    assert img.shape == (1, 5, 3) and img.dtype == np.uint8
    right, acne, dark, leak, unscored = img[0].astype(int)
    assert right[1] > right[0] and right[1] > right[2]  # green
    assert tuple(acne) == (38, 102, 255)  # blue
    assert dark[1] > dark[0] and dark[1] < right[1]  # green, dimmed: rendered shadowed
    assert tuple(leak) == (255, 20, 20)  # red
    assert unscored[0] == unscored[1] == unscored[2]  # grey
    # against the area light, the half-lit penumbra pixel rendered 0.9 is off by 0.4: yellow
    img = qv.error_image(rendered, {"visibility": point}, soft, mask, area_light=True)
    assert tuple(img[0, 3]) == (255, 217, 0)


def _sjena(*args):
    return subprocess.run([sys.executable, "-m", "sjena", *map(str, args)], capture_output=True,
                          text=True, env=dict(os.environ), timeout=300)


@pytest.mark.parametrize("scene,views", [("lamp", 6), ("sun", 4)])
def test_quality_writes_per_view_rows_and_error_pictures(tmp_path, scene, views):
    out = tmp_path / scene
    res = _sjena("quality", scene, "-o", out, "--size", "160x90", "--filters", "hard,pcss",
                 "--sizes", "256", "--samples", "16")
    assert res.returncode == 0, res.stderr
    with open(out / "quality.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    with open(out / "views.csv", newline="") as f:
        per_view = list(csv.DictReader(f))
    assert len(per_view) == views * len(rows)
    for r in rows:
        mine = [v for v in per_view if v["filter"] == r["filter"]]
        assert len({v["view"] for v in mine}) == views
        assert sum(int(v["misclassified"]) for v in mine) == int(r["misclassified"])
        assert sum(int(v["boundary_pixels"]) for v in mine) == int(r["boundary_pixels"])
        assert sum(int(v["scored"]) for v in mine) <= int(r["scored"])
    assert "per shadow view" in res.stdout
    suffix = "_c4" if scene == "sun" else ""
    for f in ("hard", "pcss"):
        with Image.open(out / "errors" / f"{f}_256{suffix}.png") as im:
            assert im.size == (160, 90) and im.mode == "RGB"
            a = np.asarray(im).astype(int)
        green = (a[..., 1] > a[..., 0] + 10) & (a[..., 1] > a[..., 2] + 10)
        assert green.mean() > 0.3  # mostly right
