"""What a normal map costs the host beside what it costs as a colour map, by tracemalloc (numpy
registers its arrays with it): a PNG loaded through a scene file and drawn once, as each kind.

Specular anti-aliasing once held float64 and float32 moment arrays of the map's size, about
90 bytes a texel (docs/performance.md, "Texture memory"); its moments are now made on the GPU,
so a normal map holds what a colour map holds: the decoded texels and, during the upload, one
flipped copy of them. No timing is asserted (benchmarks/texture_memory.py measures peak RSS and
time per size and kind).
"""

from __future__ import annotations

import gc
import json
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from sjena.scenes.scenefile import load_any

ROOT = Path(__file__).resolve().parents[2]
BENCH = ROOT / "benchmarks" / "texture_memory.py"

SCENE = """format = 1
[camera]
eye = [0.0, 1.2, 3.0]
target = [0.0, 0.0, 0.0]
[textures.t]
type = "file"
path = {path}
color_space = "{space}"
[materials.m]
specular = [0.4, 0.4, 0.4]
shininess = 64.0
{slot} = "t"
[[objects]]
mesh = {{ type = "plane", size = [4.0, 4.0] }}
material = "m"
[[lights]]
type = "spot"
position = [-1.5, 3.0, 1.5]
target = [0.0, 0.0, 0.0]
shadow = {{ map_size = 64 }}
"""


def noisy_normal_png(path: Path, side: int) -> None:
    rng = np.random.default_rng(1)
    v = rng.normal(size=(side, side, 3)) * (0.4, 0.4, 0.0) + (0.0, 0.0, 1.0)
    v /= np.linalg.norm(v, axis=-1, keepdims=True)
    Image.fromarray(np.rint((v * 0.5 + 0.5) * 255.0).astype(np.uint8)).save(path)


def traced_peak(renderer, scene_file: Path) -> int:
    """Peak bytes tracemalloc saw above the start while loading ``scene_file`` and drawing it."""
    gc.collect()
    tracemalloc.start()
    try:
        start = tracemalloc.get_traced_memory()[0]
        scene = load_any(str(scene_file))[0]
        renderer.render(scene, size=(64, 48))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    return peak - start


@pytest.mark.parametrize("side", [512, 1024])
def test_a_normal_map_costs_the_host_at_most_twice_a_colour_map(renderer, tmp_path, side):
    png = tmp_path / "n.png"
    noisy_normal_png(png, side)
    peaks = {}
    for kind, slot, space in (("color", "color_map", "srgb"), ("normal", "normal_map", "linear")):
        f = tmp_path / f"{kind}.toml"
        f.write_text(SCENE.format(path=json.dumps(str(png)), space=space, slot=slot))
        traced_peak(renderer, f)  # programs compiled and caches warm: not the texture's
        peaks[kind] = traced_peak(renderer, f)
    texels = side * side
    assert peaks["normal"] <= 2 * peaks["color"], peaks
    # Proportional to the texture itself: 3 bytes a texel decoded, 3 more while it is flipped
    # for the upload, and a little for everything else.
    assert peaks["normal"] <= 7 * texels, (peaks, texels)
    assert peaks["color"] >= 3 * texels  # the decoded map was seen: the measure measures


def test_the_benchmark_runs_end_to_end(tmp_path):
    out = tmp_path / "r.json"
    proc = subprocess.run([sys.executable, str(BENCH), "--sizes", "64", "--patterns", "flat",
                           "--kinds", "none,color,normal", "--frame", "32x24", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    rows = json.loads(out.read_text())["results"]
    assert [r["kind"] for r in rows] == ["none", "color", "normal"]
    assert all(r["peak_rss_mb"] > 0 and r["render_s"] > 0 for r in rows)
