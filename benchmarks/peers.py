"""sjena against its peers on one scene, interleaved: the same-round ratio table.

    python benchmarks/peers.py [--rounds 5] [--sizes 640x480,1280x720] [--budget-s 2]
                               [--only raw,sjena,panda3d,pyrender,pygfx] [--out PREFIX]

The scene is ``common.peers_scene()``: a 20 x 20 m ground, five unit cubes, a spot light at
(4, 8, 4) aimed at the origin (outer cone 35 degrees, a 2048 shadow map), the camera at
(10, 7, 10) looking at (0, 0.5, 0) with a 45 degree field of view, moved along a 24-camera
orbit from there. A frame is a render plus the readback of its colour into a numpy array.

Every renderer runs in a worker process of its own, in its own environment, for the whole run
(``peer_worker.py``'s protocol): sjena (three modes: ``render()`` and ``render_many`` with the
light's map cached, and ``render_many`` with the map re-rendered every frame) and the raw
two-pass moderngl floor in this Python (which must import sjena), Panda3D, pyrender and pygfx in
the environments that ``benchmarks/peers_setup.sh`` makes. A round measures every (renderer,
mode, size) once, for ``--budget-s`` seconds each, in an order rotated every round; the ratios
are taken within a round (this machine is shared: its load moves between rounds, far less
within one) and the table prints their medians over the rounds, with the load average.

Writes PREFIX.json (every measurement, the machine, the versions), PREFIX.md (the tables) and
the first camera's frame of every renderer as PNG beside them. Default PREFIX:
benchmarks/results/<gpu>-<date>-<commit>-peers. See docs/performance.md, "Peers on llvmpipe".
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import common  # noqa: E402
from peer_worker import REPLY_MARK  # noqa: E402

#: (name, script, venv or None for this Python, its modes, extra environment)
PEERS = {
    "raw": ("peers_sjena.py", None, ["default"], {}),
    "sjena": ("peers_sjena.py", None, ["render", "render_many", "map_every_frame"], {}),
    "panda3d": ("panda3d_bench.py", ".panda3d-venv", ["default"], {}),
    "pyrender": ("pyrender_bench.py", ".pyrender-venv", ["default"],
                 {"PYOPENGL_PLATFORM": "egl", "PYGLET_HEADLESS": "true"}),
    "pygfx": ("pygfx_bench.py", ".pygfx-venv", ["default"], {}),
}
LABELS = {"raw": "raw two-pass moderngl", "panda3d": "Panda3D", "pyrender": "pyrender",
          "pygfx": "pygfx"}
SJENA_LABELS = {"render": "render(), map cached", "render_many": "render_many, map cached",
                "map_every_frame": "render_many, map every frame"}
CAMERAS = 24
REPLY_TIMEOUT_S = 600.0


def _log(msg: str) -> None:
    print(f"[peers] {msg}", file=sys.stderr, flush=True)


class Worker:
    """One renderer's process at one image size (Panda3D allows one ShowBase, so one window,
    per process; every peer is run the same way): requests on its stdin, replies (after
    REPLY_MARK) on its stdout; its stderr goes to a log file."""

    def __init__(self, name: str, scene_json: Path, log_dir: Path, tag: str):
        script, venv, self.modes, extra_env = PEERS[name]
        self.name = name
        if venv is None:
            python = sys.executable
        else:
            python = str(HERE / venv / "bin" / "python")
            if not Path(python).exists():
                raise FileNotFoundError(f"{name}: {HERE / venv} is missing: run "
                                        f"bash benchmarks/peers_setup.sh {name}")
        env = dict(os.environ, **extra_env)
        paths = [str(HERE)] + ([str(ROOT / "src")] if venv is None else [])
        if venv is None and env.get("PYTHONPATH"):
            paths.append(env["PYTHONPATH"])
        env["PYTHONPATH"] = os.pathsep.join(paths)
        env.pop("PYTHONHOME", None)
        args = [python, str(HERE / script), str(scene_json), "--serve"]
        if script == "peers_sjena.py":
            args += ["--renderer", name]
        self.log_path = log_dir / f"{tag}.log"
        self._log = open(self.log_path, "w")  # noqa: SIM115 (the worker's life, closed by close)
        self.proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                     stderr=self._log, env=env, text=True, cwd=HERE)

    def ask(self, **req) -> dict:
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        for line in self.proc.stdout:
            if line.startswith(REPLY_MARK):
                reply = json.loads(line[len(REPLY_MARK):])
                if not reply.get("ok"):
                    raise RuntimeError(f"{self.name}: {reply.get('error')}")
                return reply
        self._log.flush()
        tail = "\n".join(self.log_path.read_text(errors="replace").splitlines()[-15:])
        raise RuntimeError(f"{self.name}: the worker exited (exit {self.proc.wait()}); the "
                           f"end of its log:\n{tail}")

    def close(self) -> None:
        with contextlib.suppress(RuntimeError, OSError):
            self.ask(op="quit")
        try:
            self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
        self._log.close()


def _git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, check=True,
                             capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=ROOT, capture_output=True, text=True).stdout.strip()
        return out + ("-dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def _sizes(text: str) -> list[tuple[int, int]]:
    """argparse type of --sizes: WxH,WxH,..."""
    out = []
    for item in text.split(","):
        try:
            w, h = (int(v) for v in item.lower().split("x"))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT,..., got {item!r}") from None
        if not (16 <= w <= 4096 and 16 <= h <= 4096):
            raise argparse.ArgumentTypeError(f"{item}: sides from 16 to 4096 pixels")
        out.append((w, h))
    return out


def _median(values) -> float | None:
    v = [x for x in values if x is not None]
    return float(np.median(v)) if v else None


def ratios(report: dict) -> dict:
    """{size: {sjena mode: {peer: median over rounds of that round's fps ratio}}}."""
    out = {}
    for size in report["sizes"]:
        out[size] = {}
        for mode in PEERS["sjena"][2]:
            row = {}
            for peer in ("raw", "panda3d", "pyrender", "pygfx"):
                per_round = []
                for rnd in report["rounds"]:
                    sj = rnd["fps"].get(size, {}).get(f"sjena/{mode}")
                    other = rnd["fps"].get(size, {}).get(f"{peer}/default")
                    if sj and other:
                        per_round.append(sj / other)
                row[peer] = {"median": _median(per_round), "rounds": per_round}
            out[size][mode] = row
    return out


def format_tables(report: dict) -> str:
    m = report["machine"]
    loads = [x for rnd in report["rounds"] for x in (rnd["loadavg_start"], rnd["loadavg_end"])]
    lines = [f"## sjena and its peers: {m['gpu']}",
             f"{m['date']}, commit {m['commit']}, {m['cpus']}-core {m['cpu']}, Python "
             f"{m['python']}; {len(report['rounds'])} interleaved rounds of {m['budget_s']} s "
             f"per measurement; load average (1 min) {min(loads):.1f} to {max(loads):.1f} "
             f"(median {np.median(loads):.1f})", "",
             "sjena fps / peer fps, median of the same-round ratios (> 1: sjena faster):", "",
             "| size | sjena mode | vs " + " | vs ".join(LABELS.values()) + " |",
             "| --- | --- |" + " --- |" * len(LABELS)]
    rat = report["ratios"]
    for size, modes in rat.items():
        for mode, row in modes.items():
            cells = []
            for peer in LABELS:
                v = row[peer]["median"]
                cells.append("-" if v is None else f"{v:.2f}")
            lines.append(f"| {size} | {SJENA_LABELS[mode]} | " + " | ".join(cells) + " |")
    lines += ["", "fps, median over the rounds (min to max):", "",
              "| renderer | " + " | ".join(report["sizes"]) + " |",
              "| --- |" + " --- |" * len(report["sizes"])]
    keys = [f"sjena/{mode}" for mode in PEERS["sjena"][2]] + [f"{p}/default" for p in LABELS]
    for key in keys:
        name, mode = key.split("/")
        label = f"sjena {SJENA_LABELS[mode]}" if name == "sjena" else LABELS[name]
        cells = []
        for size in report["sizes"]:
            v = [rnd["fps"].get(size, {}).get(key) for rnd in report["rounds"]]
            v = [x for x in v if x is not None]
            cells.append(f"{np.median(v):.1f} ({min(v):.1f} to {max(v):.1f})" if v else "-")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    if report["missing"]:
        lines += ["", "not measured: " + "; ".join(f"{k}: {v}" for k, v in
                                                    report["missing"].items())]
    return "\n".join(lines)


def run(args) -> int:
    sizes = args.sizes
    names = [n.strip() for n in args.only.split(",")] if args.only else list(PEERS)
    unknown = [n for n in names if n not in PEERS]
    if unknown or "sjena" not in names:
        print(f"peers.py: --only: expected sjena and any of {', '.join(PEERS)}, got "
              f"{args.only!r}", file=sys.stderr)
        return 2
    commit = _git_commit()
    tmp = tempfile.TemporaryDirectory(prefix="sjena-peers-")
    folder = Path(tmp.name)
    scene = common.peers_scene()
    scene_json = common.export_scene(scene, common.orbit(scene.camera, CAMERAS), folder)
    workers: dict[tuple[str, tuple[int, int]], Worker] = {}
    missing: dict[str, str] = {}
    for name in names:
        for w, h in sizes:
            try:
                workers[name, (w, h)] = Worker(name, scene_json, folder, f"{name}-{w}x{h}")
            except FileNotFoundError as exc:
                missing[name] = str(exc)
                _log(str(exc))
                break
    try:
        infos = {}
        for (name, _size), w in list(workers.items()):
            try:
                infos[name] = {k: v for k, v in w.ask(op="info").items() if k != "ok"}
            except RuntimeError as exc:
                missing[name] = str(exc).splitlines()[-1]
                _log(f"{name} failed to start: {exc}")
        for key in [k for k in workers if k[0] in missing]:
            workers.pop(key).close()
        gpu = infos["sjena"].get("gl_renderer", "unknown")
        tag = "llvmpipe" if "llvmpipe" in gpu.lower() else "gpu"
        date = datetime.date.today().isoformat()
        prefix = Path(args.out) if args.out else \
            HERE / "results" / f"{tag}-{date}-{commit}-peers"
        prefix.parent.mkdir(parents=True, exist_ok=True)
        report = {"machine": {"date": date, "commit": commit, "gpu": gpu,
                              "cpu": common.cpu_model(), "cpus": os.cpu_count(),
                              "python": platform.python_version(),
                              "budget_s": args.budget_s, "min_frames": args.min_frames},
                  "sizes": [f"{w}x{h}" for w, h in sizes], "peers": infos, "missing": missing,
                  "rounds": [], "pngs": {}}
        if not args.no_png:  # the first camera's frame, after each renderer's warm-up
            w, h = sizes[0]
            for (name, size), wk in workers.items():
                if size == (w, h):
                    path = prefix.parent / f"{prefix.name}-{name}-{w}x{h}.png"
                    wk.ask(op="png", mode=wk.modes[0], size=[w, h], path=str(path))
                    report["pngs"][name] = path.name
        jobs = [(name, mode) for (name, size), wk in workers.items() if size == sizes[0]
                for mode in wk.modes]
        for r in range(args.rounds):
            rnd = {"loadavg_start": os.getloadavg()[0], "fps": {}, "detail": {}}
            order = jobs[r % len(jobs):] + jobs[:r % len(jobs)]
            for w, h in sizes:
                size = f"{w}x{h}"
                rnd["fps"][size], rnd["detail"][size] = {}, {}
                for name, mode in order:
                    res = workers[name, (w, h)].ask(op="measure", mode=mode, size=[w, h],
                                            budget_s=args.budget_s, min_frames=args.min_frames)
                    key = f"{name}/{mode}"
                    rnd["fps"][size][key] = res["fps"]
                    rnd["detail"][size][key] = {k: v for k, v in res.items() if k != "ok"}
                    _log(f"round {r + 1}/{args.rounds} {size} {key}: {res['fps']:.1f} fps")
            rnd["loadavg_end"] = os.getloadavg()[0]
            report["rounds"].append(rnd)
            report["ratios"] = ratios(report)
            prefix.with_suffix(".json").write_text(json.dumps(report, indent=1) + "\n")
        for (name, _size), w in workers.items():  # again: some name their GL renderer now
            report["peers"][name] = {k: v for k, v in w.ask(op="info").items() if k != "ok"}
        prefix.with_suffix(".json").write_text(json.dumps(report, indent=1) + "\n")
        table = format_tables(report)
        prefix.with_suffix(".md").write_text(table + "\n")
        print(table)
        _log(f"wrote {prefix}.json, {prefix}.md" + (", PNGs" if report["pngs"] else ""))
        return 0
    finally:
        for w in workers.values():
            w.close()
        tmp.cleanup()


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter,
                                epilog=__doc__.split("\n", 2)[2])
    p.add_argument("--rounds", type=int, default=5, help="interleaved rounds (default 5)")
    p.add_argument("--sizes", type=_sizes, default="640x480,1280x720", help="WxH,... (default "
                   "640x480,1280x720; the PNGs are of the first)")
    p.add_argument("--budget-s", type=float, default=2.0,
                   help="seconds of frames per measurement (default 2)")
    p.add_argument("--min-frames", type=int, default=3,
                   help="frames per measurement at least (default 3)")
    p.add_argument("--only", default=None, help=f"comma-separated subset of {','.join(PEERS)}"
                   " (sjena always)")
    p.add_argument("--out", default=None, help="write PREFIX.json, PREFIX.md and the PNGs")
    p.add_argument("--no-png", action="store_true", help="save no first frames")
    args = p.parse_args(argv)
    if args.rounds < 1 or args.budget_s <= 0 or args.min_frames < 1:
        p.error("--rounds and --min-frames must be at least 1, --budget-s positive")
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
