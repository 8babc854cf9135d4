"""The peer comparison (benchmarks/peers.py) works end to end on what needs no extra
environment: sjena's three modes against the raw moderngl floor, two tiny rounds. Nothing here
asserts a speed (docs/performance.md has the measured table); it checks that every measurement
exists, that each sjena mode redraws the shadow map as it says, that the ratio table is the
median of the same-round ratios, and that sjena and the raw floor, two independent renderers,
draw the same picture of the scene.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT / "benchmarks" / "peers.py"
sys.path.insert(0, str(ROOT / "benchmarks"))


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    prefix = tmp_path_factory.mktemp("peers") / "p"
    proc = subprocess.run([sys.executable, str(PEERS), "--only", "sjena,raw", "--rounds", "2",
                           "--sizes", "64x48,48x32", "--budget-s", "0.05", "--min-frames", "2",
                           "--out", str(prefix)], capture_output=True, text=True, timeout=300)
    return proc, prefix


def test_every_measurement_exists_and_modes_do_what_they_say(run):
    proc, prefix = run
    assert proc.returncode == 0, proc.stderr[-4000:]
    rep = json.loads(prefix.with_suffix(".json").read_text())
    assert rep["sizes"] == ["64x48", "48x32"] and len(rep["rounds"]) == 2
    assert set(rep["missing"]) == set()
    for rnd in rep["rounds"]:
        assert rnd["loadavg_start"] >= 0 and rnd["loadavg_end"] >= 0
        for size in rep["sizes"]:
            assert set(rnd["fps"][size]) == {"raw/default", "sjena/render", "sjena/render_many",
                                             "sjena/map_every_frame"}
            assert all(v > 0 for v in rnd["fps"][size].values())
            detail = rnd["detail"][size]
            assert all(d["frames"] >= 2 for d in detail.values())
            # The map is drawn during the warm-up and then reused, or redrawn every frame.
            assert detail["sjena/render"]["maps_rendered_per_frame"] == 0.0
            assert detail["sjena/render_many"]["maps_rendered_per_frame"] == 0.0
            assert detail["sjena/map_every_frame"]["maps_rendered_per_frame"] == 1.0
    table = prefix.with_suffix(".md").read_text()
    assert "| 64x48 | render_many, map every frame |" in table
    assert "load average" in table


def test_ratios_are_medians_of_same_round_ratios(run):
    _proc, prefix = run
    import peers

    rep = json.loads(prefix.with_suffix(".json").read_text())
    for size in rep["sizes"]:
        for mode in ("render", "render_many", "map_every_frame"):
            expected = np.median([rnd["fps"][size][f"sjena/{mode}"]
                                  / rnd["fps"][size]["raw/default"] for rnd in rep["rounds"]])
            assert rep["ratios"][size][mode]["raw"]["median"] == pytest.approx(expected)
            assert rep["ratios"][size][mode]["panda3d"]["median"] is None
    # Same-round ratios, not a ratio of medians: a synthetic report where they differ.
    fake = {"sizes": ["s"], "rounds": [
        {"fps": {"s": {"sjena/render": 10.0, "raw/default": 5.0}}},
        {"fps": {"s": {"sjena/render": 40.0, "raw/default": 40.0}}},
        {"fps": {"s": {"sjena/render": 30.0, "raw/default": 10.0}}}]}
    got = peers.ratios(fake)["s"]["render"]["raw"]
    assert got["rounds"] == [2.0, 1.0, 3.0] and got["median"] == 2.0  # medians: 30 / 10 = 3


def test_sjena_and_the_raw_floor_draw_the_same_picture(run):
    _proc, prefix = run
    from PIL import Image

    rep = json.loads(prefix.with_suffix(".json").read_text())
    img = {name: np.asarray(Image.open(prefix.parent / rep["pngs"][name]).convert("RGB"),
                            dtype=np.int16) for name in ("sjena", "raw")}
    assert img["sjena"].shape == (48, 64, 3)
    diff = np.abs(img["sjena"] - img["raw"]).max(axis=2)
    # Lit ground, cubes, the cone's edge and the background agree; shadow edges may differ
    # (sjena's PCF takes four compares, the floor's one).
    assert (diff <= 2).mean() > 0.97
    assert np.ptp(img["raw"]) > 100  # not a blank frame


def test_bad_sizes_are_one_line(tmp_path):
    proc = subprocess.run([sys.executable, str(PEERS), "--sizes", "64by48"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "expected WIDTHxHEIGHT" in proc.stderr
    assert "Traceback" not in proc.stderr
