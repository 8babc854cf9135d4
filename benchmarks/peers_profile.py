"""Where sjena's and the raw floor's frames of the peers scene spend their time.

    python benchmarks/peers_profile.py [--sizes 640x480,1280x720] [--rounds 3] [--frames 20]
                                       [--out PREFIX]

On llvmpipe the "GPU" is this machine's CPU cores: a frame's cost is the wall time until
``ctx.finish()`` returns. Each worker (peers.py's, one process per renderer and size) renders
the scene in a few ways, every frame ended by ``ctx.finish()``, the median ms per frame of each:

    map_redrawn+readback   the whole frame as the peers render it (both passes, readback)
    map_cached+readback    the depth pass left out (sjena: nothing changed; raw: done once)
    map_redrawn            both passes, no readback
    map_cached             the forward (lit) pass alone
    shadows_off            (sjena) the forward pass without shadow lookups

and the parts are differences of those, within a round: depth pass = map_redrawn - map_cached,
readback = map_cached+readback - map_cached, forward pass = map_cached, shadow lookups in the
forward pass = map_cached - shadows_off. sjena also reports its own CPU ms (Python and GL calls
up to the finish: on llvmpipe the vertex work of each draw is inside it), its timer-query GPU
ms, and the first frame of a scene it has not seen (the uploads). Then cProfile of 30 frames of
each sjena mode and of the floor. The rounds alternate the two workers; the table gives medians
over the rounds and the sjena / raw ratio of each part. Writes PREFIX.json and PREFIX.md
(default benchmarks/results/<gpu>-<date>-<commit>-peers-profile). See docs/performance.md.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import common  # noqa: E402
import peers  # noqa: E402

PARTS = {  # name: (minuend case, subtrahend case or None)
    "whole frame (both passes, readback)": ("map_redrawn+readback", None),
    "depth pass (map redrawn)": ("map_redrawn", "map_cached"),
    "forward pass": ("map_cached", None),
    "shadow lookups in the forward pass": ("map_cached", "shadows_off"),
    "readback into numpy": ("map_cached+readback", "map_cached"),
}


def parts(cases: dict) -> dict:
    out = {}
    for name, (a, b) in PARTS.items():
        if a in cases and (b is None or b in cases):
            out[name] = cases[a]["wall_ms"] - (cases[b]["wall_ms"] if b else 0.0)
    return out


def _med(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def format_tables(rep: dict) -> str:
    m = rep["machine"]
    loads = [x for rnd in rep["rounds"] for x in rnd["loadavg"]]
    lines = [f"## Where the frames go: sjena and the raw floor, {m['gpu']}",
             f"{m['date']}, commit {m['commit']}, {len(rep['rounds'])} rounds of "
             f"{m['frames']} frames per case, load average {min(loads):.1f} to "
             f"{max(loads):.1f}", "",
             "ms per frame (wall time to ctx.finish()), median over the rounds; sjena / raw: "
             "median of the same-round ratios:", "",
             "| size | part | sjena ms | raw ms | sjena / raw |", "| --- | --- | --- | --- | --- |"]
    for size in rep["sizes"]:
        for part in PARTS:
            sj = [rnd["parts"][size]["sjena"].get(part) for rnd in rep["rounds"]]
            raw = [rnd["parts"][size]["raw"].get(part) for rnd in rep["rounds"]]
            ratio = [a / b for a, b in zip(sj, raw, strict=True) if a is not None and b]
            cells = [_med(sj), _med(raw), _med(ratio)]
            lines.append(f"| {size} | {part} | " + " | ".join(
                "-" if v is None else f"{v:.2f}" for v in cells) + " |")
    lines += ["", "sjena's own figures (medians): CPU ms = Python and GL calls up to the "
              "finish; GPU ms = its timer query:", "",
              "| size | case | wall ms | CPU ms | GPU ms (timer query) |",
              "| --- | --- | --- | --- | --- |"]
    for size in rep["sizes"]:
        cases = [rnd["cases"][size]["sjena"] for rnd in rep["rounds"]]
        for case in cases[0]:
            row = [_med([c[case].get(k) for c in cases]) for k in ("wall_ms", "cpu_ms",
                                                                     "gpu_ms")]
            lines.append(f"| {size} | {case} | " + " | ".join(
                "-" if v is None else f"{v:.2f}" for v in row) + " |")
    for size, profiles in rep["cprofile"].items():
        for label, rows in profiles.items():
            lines += ["", f"cProfile, {size}, {label}: own time per frame", "",
                      "| function | calls/frame | own ms/frame | cumulative ms/frame |",
                      "| --- | --- | --- | --- |"]
            for r in rows[:10]:
                lines.append(f"| `{r['function']}` | {r['calls_per_frame']:.1f} | "
                             f"{r['tottime_ms_per_frame']:.2f} | "
                             f"{r['cumtime_ms_per_frame']:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n", 2)[2])
    p.add_argument("--sizes", type=peers._sizes, default="640x480,1280x720")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--frames", type=int, default=20, help="frames per case (default 20)")
    p.add_argument("--cprofile-frames", type=int, default=30)
    p.add_argument("--out", default=None, help="write PREFIX.json and PREFIX.md")
    a = p.parse_args(argv)
    if a.rounds < 1 or a.frames < 1 or a.cprofile_frames < 1:
        p.error("--rounds, --frames and --cprofile-frames must be at least 1")
    tmp = tempfile.TemporaryDirectory(prefix="sjena-peers-profile-")
    folder = Path(tmp.name)
    scene = common.peers_scene()
    scene_json = common.export_scene(scene, common.orbit(scene.camera, peers.CAMERAS), folder)
    workers = {(name, size): peers.Worker(name, scene_json, folder, f"{name}-{size[0]}")
               for name in ("sjena", "raw") for size in a.sizes}
    try:
        gpu = workers["sjena", a.sizes[0]].ask(op="info")["gl_renderer"]
        date, commit = datetime.date.today().isoformat(), peers._git_commit()
        tag = "llvmpipe" if "llvmpipe" in gpu.lower() else "gpu"
        prefix = Path(a.out) if a.out else \
            HERE / "results" / f"{tag}-{date}-{commit}-peers-profile"
        prefix.parent.mkdir(parents=True, exist_ok=True)
        rep = {"machine": {"date": date, "commit": commit, "gpu": gpu, "frames": a.frames,
                           "cpu": common.cpu_model(), "cpus": os.cpu_count()},
               "sizes": [f"{w}x{h}" for w, h in a.sizes], "rounds": [], "cprofile": {}}
        for r in range(a.rounds):
            rnd = {"loadavg": [os.getloadavg()[0]], "cases": {}, "parts": {}}
            for w, h in a.sizes:
                size = f"{w}x{h}"
                rnd["cases"][size], rnd["parts"][size] = {}, {}
                for name in (("sjena", "raw") if r % 2 == 0 else ("raw", "sjena")):
                    res = workers[name, (w, h)].ask(op="profile", size=[w, h],
                                                    frames=a.frames)
                    cases = {k: v for k, v in res.items() if k != "ok"}
                    rnd["cases"][size][name] = cases
                    rnd["parts"][size][name] = parts(cases)
                    peers._log(f"round {r + 1}/{a.rounds} {size} {name}: " + ", ".join(
                        f"{k} {v:.1f}" for k, v in rnd["parts"][size][name].items()))
            rnd["loadavg"].append(os.getloadavg()[0])
            rep["rounds"].append(rnd)
        for w, h in a.sizes:
            size = f"{w}x{h}"
            rep["cprofile"][size] = {}
            for name, modes in (("sjena", ("render", "render_many", "map_every_frame")),
                                ("raw", ("default",))):
                for mode in modes:
                    label = name if name == "raw" else f"sjena {peers.SJENA_LABELS[mode]}"
                    rep["cprofile"][size][label] = workers[name, (w, h)].ask(
                        op="cprofile", mode=mode, size=[w, h], frames=a.cprofile_frames)["top"]
        prefix.with_suffix(".json").write_text(json.dumps(rep, indent=1) + "\n")
        table = format_tables(rep)
        prefix.with_suffix(".md").write_text(table + "\n")
        print(table)
        peers._log(f"wrote {prefix}.json, {prefix}.md")
        return 0
    finally:
        for wk in workers.values():
            wk.close()
        tmp.cleanup()


if __name__ == "__main__":
    sys.exit(main())
