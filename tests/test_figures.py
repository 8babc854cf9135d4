"""The committed figures in docs/figures are what the code renders now: scripts/figures.py draws
each one afresh and every pixel must match within TOLERANCE.

Tolerance: 2/255 per channel, at every pixel. Mesa's llvmpipe renders the same bytes on every
run (the figures came out byte-identical twice in a row), so any real change to a render,
even one that moves a shadow edge by a pixel, exceeds it, while a rounding difference of one
or two levels (another Pillow's PNG or resampling path) does not. Renders on other drivers (a
GPU's rasterisation and filtering differ within the spec) are not comparable, so the comparison
runs on llvmpipe only. When it fails: `python scripts/figures.py` and commit docs/figures.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
TOLERANCE = 2  # of 255, per channel


def test_every_figure_has_a_maker_and_every_maker_a_figure():
    sys.path.insert(0, str(ROOT / "scripts"))
    try:
        import figures
    finally:
        sys.path.remove(str(ROOT / "scripts"))
    assert set(figures.MAKERS) == {p.name for p in FIGURES.glob("*.png")}


def test_committed_figures_match_a_fresh_render(renderer, tmp_path):
    if not renderer.info.renderer.startswith("llvmpipe"):
        pytest.skip(f"the figures are made on Mesa llvmpipe, this is {renderer.info.renderer}")
    res = subprocess.run([sys.executable, str(ROOT / "scripts" / "figures.py"), "--out",
                          str(tmp_path)], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    stale = []
    for committed in sorted(FIGURES.glob("*.png")):
        a = np.asarray(Image.open(committed).convert("RGB")).astype(np.int16)
        b = np.asarray(Image.open(tmp_path / committed.name).convert("RGB")).astype(np.int16)
        if a.shape != b.shape:
            stale.append(f"{committed.name}: {a.shape[1]}x{a.shape[0]} committed, "
                         f"{b.shape[1]}x{b.shape[0]} rendered")
            continue
        diff = np.abs(a - b).max(axis=2)
        if diff.max() > TOLERANCE:
            stale.append(f"{committed.name}: {int((diff > TOLERANCE).sum())} pixels differ by up "
                         f"to {int(diff.max())}/255")
    assert not stale, ("stale figures (run `python scripts/figures.py` and commit "
                       "docs/figures): " + "; ".join(stale))
