"""How long large model and scene files take to load, or to be refused, and the peak memory.

    python benchmarks/loader_scale.py [--out results.json] [--quick]

Writes the files it loads into a temporary folder: a glTF of 10^6 nodes (each drawing one
shared triangle at its own translation, about 50 MB) and one of MAX_NODES nodes; a scene file of
10^6 cube objects, one of 10^6 instances of one cube, and one of as many instances as MAX_TABLES
allows. Each is loaded with ``sjena.scenes.scenefile.load_any`` (what ``sjena render`` does) in
its own process, so that the peak resident memory is that load's alone; the table gives the
wall time, the peak RSS and whether it loaded or was refused (with the first words of the
message). ``--quick`` uses 10^4 in place of 10^6 (a smoke run). Numbers go in docs/assets.md
with the machine they came from, not here.
"""

from __future__ import annotations

import argparse
import ast
import base64
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

# The peak is VmHWM: getrusage's ru_maxrss survives exec on Linux, so a child would report the
# parent's peak (the parent builds the 50 MB documents) where its own was lower.
_CHILD = """
import re, sys, time
t0 = time.perf_counter()
from sjena.errors import SjenaError
from sjena.scenes.scenefile import load_any
try:
    scene, _ = load_any(sys.argv[1])
    outcome = f"loaded: {len(scene.draw_items())} draw items"
except SjenaError as e:
    outcome = "refused: " + str(e)[:110]
status = open("/proc/self/status").read()
hwm_kb = int(re.search(r"VmHWM:\\s+(\\d+) kB", status).group(1))
print(repr((time.perf_counter() - t0, hwm_kb, outcome)))
"""


def _gltf(path: Path, nodes: int) -> Path:
    import numpy as np

    triangle = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    doc = {"asset": {"version": "2.0"}, "scene": 0, "scenes": [{"nodes": list(range(nodes))}],
           "nodes": [{"mesh": 0, "translation": [i % 1000, i // 1000, 0]} for i in range(nodes)],
           "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
           "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
                          "min": [0, 0, 0], "max": [1, 1, 0]}],
           "bufferViews": [{"buffer": 0, "byteLength": 36}],
           "buffers": [{"byteLength": 36, "uri": "data:application/octet-stream;base64,"
                        + base64.b64encode(triangle).decode()}]}
    path.write_text(json.dumps(doc))
    return path


def _objects(path: Path, n: int) -> Path:
    with open(path, "w") as f:
        for i in range(n):
            f.write(f'[[objects]]\nmesh = {{ type = "cube", size = 0.5 }}\n'
                    f"translation = [{i % 1000}.0, {i // 1000}.0, 0.0]\n")
    return path


def _instances(path: Path, n: int) -> Path:
    with open(path, "w") as f:
        f.write('[[objects]]\nmesh = { type = "cube", size = 0.5 }\ninstances = [\n')
        for i in range(n):
            f.write(f"  {{ translation = [{i % 1000}.0, {i // 1000}.0, 0.0] }},\n")
        f.write("]\n")
    return path


def run(quick: bool) -> list[dict]:
    sys.path.insert(0, str(ROOT / "src"))
    from sjena.assets.gltf import MAX_NODES
    from sjena.scenes.scenefile import MAX_TABLES

    big = 10**4 if quick else 10**6
    rows = []
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        cases = [
            (f"glTF, {big} nodes", _gltf(folder / "big.gltf", big)),
            (f"glTF, {MAX_NODES} nodes (MAX_NODES)", _gltf(folder / "limit.gltf", MAX_NODES)),
            (f"scene file, {big} objects", _objects(folder / "objects.toml", big)),
            (f"scene file, {big} instances", _instances(folder / "instances.toml", big)),
            (f"scene file, {MAX_TABLES // 2 - 3} instances (MAX_TABLES)",
             _instances(folder / "limit.toml", MAX_TABLES // 2 - 3)),
        ]
        for label, path in cases:
            t0 = time.perf_counter()
            out = subprocess.run([sys.executable, "-c", _CHILD, str(path)], capture_output=True,
                                 text=True, env={"PYTHONPATH": str(ROOT / "src")}, check=False)
            wall = time.perf_counter() - t0
            if out.returncode != 0:
                rows.append({"case": label, "error": out.stderr[-500:]})
                continue
            load_s, rss_kb, outcome = ast.literal_eval(out.stdout.strip().splitlines()[-1])
            rows.append({"case": label, "bytes": path.stat().st_size,
                         "load_s": round(load_s, 2), "process_s": round(wall, 2),
                         "peak_rss_mb": round(rss_kb / 1024), "outcome": outcome})
            print(f"{label:45s} {path.stat().st_size / 1e6:7.1f} MB  {load_s:7.2f} s  "
                  f"{rss_kb / 1024:7.0f} MB  {outcome}", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=None, help="Also write the rows as JSON here.")
    ap.add_argument("--quick", action="store_true", help="10^4 instead of 10^6 (a smoke run).")
    args = ap.parse_args()
    rows = run(args.quick)
    if args.out:
        args.out.write_text(json.dumps(rows, indent=2) + "\n")


if __name__ == "__main__":
    main()
