"""Are a batch job's files byte-identical from run to run, whatever the number of workers?

    python benchmarks/batch_determinism.py                         # 48 views, runs 1,1,2,4
    python benchmarks/batch_determinism.py --views 60 --runs 1,1,2,4,1:OPENBLAS_CORETYPE=Haswell \\
        -o determinism.json --compare-to benchmarks/results/determinism-h100-2026-12-14.json

Renders one job (``--scene`` at ``--size``, AOVs ``--aovs``, PNG; half the views an orbit, half
seeded random poses) once per entry of ``--runs``, each a fresh ``run_job`` in its own process
(so its workers, EGL contexts, shader compiles and numpy/BLAS set-up are its own) into its own
folder, and compares every file's sha256 with the first run's. ``N:VAR=VALUE,...`` runs N
workers with those environment variables set (e.g. ``OPENBLAS_CORETYPE=Haswell``: numpy's
OpenBLAS picks its kernels by CPU, and ``@`` and ``np.linalg.inv`` round differently with and
without FMA, which is what a different host's CPU does to the float64 matrices the renderer
casts to float32). Before the runs, one process checks itself: the job's first views encoded
twice by one ``ViewRenderer`` (interleaved with others), one view rendered 10 times in a row,
and ``render_many`` against ``render()`` over the same cameras.

Every differing file is decoded: how many pixels differ, by how much, where (the first 16).
The manifests' camera and light records are compared too (view by view, as JSON). The JSON
(``-o``) holds the machine (GL renderer and version, driver, CPU, numpy and its BLAS), every
run, every comparison, and the first run's sha256 per file, which ``--compare-to`` compares
with an earlier JSON of this script (another machine, say). ``--budget-s`` skips the runs
that would start after that many seconds; the JSON is rewritten after every step. Exit status
0 if every compared file was identical, 1 if not. Runs anywhere sjena runs (llvmpipe too).
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import io
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

try:
    from common import cpu_model, job_arguments
except ImportError:  # imported as benchmarks.batch_determinism
    from .common import cpu_model, job_arguments

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

JOB = """\
scene = "{scene}"
size = [{width}, {height}]
aovs = [{aovs}]
shadows = true

[output]
folder = "out"
format = "png"

[[views]]
type = "orbit"
count = {orbit}

[[views]]
type = "random"
count = {random}
seed = 7
region = "sphere"
radius = [8.0, 16.0]
elevation_deg = [5.0, 60.0]
target_jitter = [0.5, 0.2, 0.5]
"""
MAX_PIXELS_LISTED = 16


def _args(argv=None):
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    job_arguments(p, views=48)
    p.add_argument("--aovs", default="color,visibility", help="default color,visibility")
    p.add_argument("--runs", default="1,1,2,4",
                   help="worker count per run, optionally N:VAR=VALUE,... (default 1,1,2,4)")
    p.add_argument("--in-process-views", type=int, default=8,
                   help="views of the one-process check (0: skip it; default 8)")
    p.add_argument("--budget-s", type=float, default=None,
                   help="start no run after this many seconds")
    p.add_argument("--folder", default=None, help="render here and keep it (default: a "
                   "temporary folder, removed after)")
    p.add_argument("--save-diffs", default=None,
                   help="write both versions of every differing file to this .tar.gz")
    p.add_argument("--compare-to", default=None,
                   help="an earlier JSON of this script: compare its first run's files")
    p.add_argument("-o", "--output", default=None, help="write the results as JSON here")
    p.add_argument("--run-one", default=None, help=argparse.SUPPRESS)
    p.add_argument("--workers", type=int, default=1, help=argparse.SUPPRESS)
    return p.parse_args(argv)


def _parse_runs(text: str) -> list[tuple[int, dict]]:
    """'1,1,2,4,1:OPENBLAS_CORETYPE=Haswell' -> [(1, {}), ..., (1, {'OPENBLAS_CORETYPE': ...})].
    A VAR=VALUE item belongs to the run before it."""
    runs: list[tuple[int, dict]] = []
    for item in [s.strip() for s in text.split(",") if s.strip()]:
        if ":" in item:
            n, _, var = item.partition(":")
            runs.append((int(n), {}))
            item = var
        elif "=" not in item:
            runs.append((int(item), {}))
            continue
        if not runs:
            raise SystemExit(f"--runs: {item!r} before any worker count")
        key, _, value = item.partition("=")
        runs[-1][1][key] = value
    return runs


# ---------------------------------------------------------------------------------------------
def _run_one(folder: Path, workers: int) -> int:
    """Child process: render the job in ``folder`` with ``workers`` local workers."""
    from sjena.batch import LocalOptions, load_job, run_job

    report = run_job(load_job(folder / "job.toml"), LocalOptions(workers), progress="none")
    r = report.as_dict()
    print("RESULT " + json.dumps({"rendered": report.rendered, "views_per_s": r["views_per_s"],
                                  "elapsed_s": r["elapsed_s"],
                                  "devices": sorted({w["device"] for w in r["workers"]}),
                                  "blas": _blas()}), flush=True)
    return 0


def _blas() -> dict:
    """numpy's BLAS and, where threadpoolctl is there, the kernel set OpenBLAS chose."""
    import numpy as np

    out = {"numpy": np.__version__}
    try:
        blas = np.__config__.CONFIG["Build Dependencies"]["blas"]
        out["blas"] = f"{blas.get('name')} {blas.get('openblas configuration', '')}".strip()
    except Exception:  # numpy's config layout is not an API
        pass
    try:
        import threadpoolctl

        out["threadpools"] = [{k: d.get(k) for k in ("internal_api", "version", "architecture",
                                                     "num_threads")}
                              for d in threadpoolctl.threadpool_info()]
    except Exception:
        pass
    out["OPENBLAS_CORETYPE"] = os.environ.get("OPENBLAS_CORETYPE")
    return out


def _machine(renderer) -> dict:
    cpu = cpu_model()
    out = {"host": platform.node(), "cpu": cpu, "cpus": os.cpu_count(),
           "python": sys.version.split()[0], **_blas()}
    if renderer is not None:
        out["gl_renderer"] = renderer.info.renderer
        out["gl_version"] = renderer.ctx.info.get("GL_VERSION")
    try:
        smi = subprocess.run(["nvidia-smi", "--query-gpu=name,driver_version,serial,uuid",
                              "--format=csv,noheader"], capture_output=True, text=True,
                             timeout=30)
        if smi.returncode == 0:
            out["nvidia_smi"] = smi.stdout.strip()
    except (OSError, subprocess.SubprocessError):
        pass
    return out


def _write_job(folder: Path, a) -> Path:
    width, height = (int(v) for v in a.size.lower().split("x"))
    aovs = ", ".join(f'"{x.strip()}"' for x in a.aovs.split(",") if x.strip())
    orbit = max(1, a.views // 2)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "job.toml"
    path.write_text(JOB.format(scene=a.scene, width=width, height=height, aovs=aovs,
                               orbit=orbit, random=max(1, a.views - orbit)))
    return path


def _hashes(out: Path) -> dict[str, str]:
    return {str(p.relative_to(out)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(out.rglob("*")) if p.is_file() and p.name != "manifest.jsonl"}


def _poses(out: Path) -> dict[str, str]:
    """View id -> the manifest's camera and lights as canonical JSON (last record wins)."""
    poses = {}
    path = out / "manifest.jsonl"
    if path.exists():
        for line in path.read_text().splitlines():
            if line.strip():
                rec = json.loads(line)
                poses[str(rec["view"])] = json.dumps([rec.get("camera"), rec.get("lights"),
                                                      rec.get("key")], sort_keys=True)
    return poses


def _decode(data: bytes):
    import numpy as np
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(data)))
    return img.astype(np.int64)


def pixel_diff(a: bytes, b: bytes) -> dict:
    """Where two PNGs of one AOV differ, and by how much (per pixel: largest channel)."""
    import numpy as np

    x, y = _decode(a), _decode(b)
    if x.shape != y.shape:
        return {"shape": [list(x.shape), list(y.shape)]}
    d = np.abs(x - y)
    per_px = d.max(axis=2) if d.ndim == 3 else d
    rows, cols = np.nonzero(per_px)
    listed = []
    for r, c in list(zip(rows.tolist(), cols.tolist(), strict=True))[:MAX_PIXELS_LISTED]:
        listed.append({"row": r, "col": c, "a": np.atleast_1d(x[r, c]).tolist(),
                       "b": np.atleast_1d(y[r, c]).tolist()})
    return {"pixels_differing": int(len(rows)), "max_abs_diff": int(per_px.max()),
            "sum_abs_diff": int(d.sum()), "pixels": listed}


def compare(ref: dict, other: dict, ref_dir: Path | None, other_dir: Path | None,
            saved: list | None = None) -> dict:
    """Files of ``other`` against ``ref`` (path -> sha256), with pixel details where both
    folders are at hand."""
    common = sorted(set(ref) & set(other))
    differing = [p for p in common if ref[p] != other[p]]
    out = {"files_compared": len(common), "files_identical": len(common) - len(differing),
           "files_differing": len(differing),
           "only_in_reference": sorted(set(ref) - set(other)),
           "only_in_this": sorted(set(other) - set(ref)), "differences": {}}
    by_aov: dict[str, int] = {}
    for p in differing:
        aov = p.split("/", 1)[0]
        by_aov[aov] = by_aov.get(aov, 0) + 1
        if ref_dir is not None and other_dir is not None:
            a, b = (ref_dir / p).read_bytes(), (other_dir / p).read_bytes()
            out["differences"][p] = pixel_diff(a, b)
            if saved is not None:
                saved.append((p, a, b))
        else:
            out["differences"][p] = {}
    out["differing_by_aov"] = by_aov
    return out


def outcomes(runs: list[dict]) -> list[list[str]]:
    """The runs grouped by identical files (every file's sha256 the same): one group if all
    agree."""
    groups: dict[str, list[str]] = {}
    for r in runs:
        if "sha256" in r:
            digest = hashlib.sha256(json.dumps(r["sha256"], sort_keys=True).encode()).hexdigest()
            groups.setdefault(digest, []).append(f"run {r['index']}: {r['label']}")
    return list(groups.values())


# ---------------------------------------------------------------------------------------------
def in_process(job_path: Path, k: int) -> tuple[dict, object]:
    """One process, one renderer: the same views encoded twice, one view 10 times in a row,
    and render_many against render() over the same cameras."""
    import numpy as np

    from sjena.batch import load_job
    from sjena.batch.views import apply_view, generate_views
    from sjena.batch.worker import ViewRenderer

    job = load_job(job_path)
    vr = ViewRenderer(job)
    views = generate_views(job, vr.scene)[:k]
    first = [vr.encode(v) for v in views]
    second = [vr.encode(v) for v in views]
    encode_twice = {"views": len(views), "aovs": list(job.aovs), "files_differing": []}
    for v, a, b in zip(views, first, second, strict=True):
        for aov in a:
            if a[aov] != b[aov]:
                encode_twice["files_differing"].append(
                    {"view": v.id, "aov": aov, **pixel_diff(a[aov], b[aov])})
    same_view = []
    ref = first[0]
    for n in range(10):
        again = vr.encode(views[0])
        same_view += [{"repeat": n, "aov": aov} for aov in again if again[aov] != ref[aov]]
    r, scene = vr.renderer, vr.scene
    cams, singles = [], []
    for v in views:
        apply_view(v, scene, vr.base_camera, vr.base_lights)
        cams.append(scene.camera)
        singles.append(r.render(scene, job.size, normal_mapping=job.normal_mapping,
                                shadows=job.shadows))
    many = list(r.render_many(scene, cams, job.size, normal_mapping=job.normal_mapping,
                              shadows=job.shadows))
    many_vs_render = []
    for v, a, b in zip(views, singles, many, strict=True):
        if not np.array_equal(a, b):
            d = np.abs(a.astype(int) - b.astype(int)).max(axis=2)
            many_vs_render.append({"view": v.id, "pixels_differing": int((d > 0).sum()),
                                   "max_abs_diff": int(d.max())})
    res = {"encode_twice": encode_twice,
           "same_view_10_times": {"aovs": list(job.aovs), "differing": same_view},
           "render_many_vs_render": {"views": len(views), "aov": "color",
                                     "differing": many_vs_render}}
    res["identical"] = not (encode_twice["files_differing"] or same_view or many_vs_render)
    return res, vr.renderer


def main(argv=None) -> int:
    a = _args(argv)
    if a.run_one:
        return _run_one(Path(a.run_one), a.workers)
    t0 = time.perf_counter()
    runs = _parse_runs(a.runs)
    root = Path(a.folder) if a.folder else Path(tempfile.mkdtemp(prefix="sjena-determinism-"))
    report = {"benchmark": "batch_determinism", "date": date.today().isoformat(),
              "job": {"scene": a.scene, "size": a.size, "aovs": a.aovs.split(","),
                      "views": a.views, "format": "png"}, "runs": [], "comparisons": [],
              "skipped_runs": []}

    def save():
        report["elapsed_s"] = time.perf_counter() - t0
        if a.output:
            Path(a.output).write_text(json.dumps(report, indent=1) + "\n")

    saved: list = []
    try:
        job0 = _write_job(root / "in-process", a)
        renderer = None
        if a.in_process_views > 0:
            t = time.perf_counter()
            res, renderer = in_process(job0, a.in_process_views)
            res["seconds"] = time.perf_counter() - t
            report["in_process"] = res
            print(f"in-process: {'identical' if res['identical'] else 'DIFFERENT'} "
                  f"({res['seconds']:.1f} s)", flush=True)
        report["machine"] = _machine(renderer)
        if renderer is not None:
            renderer.release()
        save()
        ref_hashes = ref_dir = ref_poses = None
        env_base = dict(os.environ)
        paths = [str(ROOT / "src")] + ([env_base["PYTHONPATH"]] if env_base.get("PYTHONPATH")
                                       else [])
        env_base["PYTHONPATH"] = os.pathsep.join(paths)
        for i, (workers, extra) in enumerate(runs):
            label = f"{workers} worker(s)" + "".join(f" {k}={v}" for k, v in extra.items())
            if a.budget_s is not None and time.perf_counter() - t0 > a.budget_s:
                report["skipped_runs"].append(label)
                print(f"run {i}: {label}: skipped (budget)", flush=True)
                continue
            d = root / f"run-{i}"
            shutil.rmtree(d, ignore_errors=True)
            _write_job(d, a)
            t = time.perf_counter()
            timeout = None if a.budget_s is None else max(30.0, a.budget_s * 1.5
                                                          - (time.perf_counter() - t0))
            proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--run-one",
                                   str(d), "--workers", str(workers)],
                                  env={**env_base, **extra}, capture_output=True, text=True,
                                  timeout=timeout)
            line = next((x for x in proc.stdout.splitlines() if x.startswith("RESULT ")), None)
            run = {"index": i, "workers": workers, "env": extra, "label": label,
                   "exit": proc.returncode, "seconds": time.perf_counter() - t}
            if line is None:
                run["error"] = proc.stderr[-2000:]
                report["runs"].append(run)
                print(f"run {i}: {label}: FAILED\n{proc.stderr[-2000:]}", flush=True)
                save()
                continue
            run.update(json.loads(line[len("RESULT "):]))
            out = d / "out"
            hashes, poses = _hashes(out), _poses(out)
            run["files"] = len(hashes)
            run["sha256"] = hashes
            report["runs"].append(run)
            if ref_hashes is None:
                ref_hashes, ref_dir, ref_poses = hashes, out, poses
                report["reference_run"] = i
                report["reference_sha256"] = hashes
                print(f"run {i}: {label}: {len(hashes)} files, reference "
                      f"({run['seconds']:.1f} s)", flush=True)
            else:
                c = compare(ref_hashes, hashes, ref_dir, out, saved)
                c["run"] = i
                c["label"] = label
                c["poses_differing"] = sorted(
                    (v for v in set(ref_poses) & set(poses) if ref_poses[v] != poses[v]),
                    key=int)
                report["comparisons"].append(c)
                print(f"run {i}: {label}: {c['files_identical']}/{c['files_compared']} files "
                      f"identical to run {report['reference_run']}"
                      + (f", differing by AOV {c['differing_by_aov']}" if c["files_differing"]
                         else "") + f", {len(c['poses_differing'])} manifest poses differ "
                      f"({run['seconds']:.1f} s)", flush=True)
            save()
        report["outcomes"] = outcomes(report["runs"])
        save()
        if a.compare_to and ref_hashes is not None:
            earlier = json.loads(Path(a.compare_to).read_text())
            c = compare(earlier.get("reference_sha256", {}), ref_hashes, None, None)
            c["earlier"] = {"file": a.compare_to, "date": earlier.get("date"),
                            "machine": earlier.get("machine")}
            report["compare_to"] = c
            print(f"against {a.compare_to}: {c['files_identical']}/{c['files_compared']} "
                  f"identical, by AOV {c['differing_by_aov']}", flush=True)
        if a.save_diffs and saved:
            import tarfile

            with tarfile.open(a.save_diffs, "w:gz") as tar:
                for n, (p, x, y) in enumerate(saved):
                    for tag, data in (("reference", x), (f"other{n}", y)):
                        info = tarfile.TarInfo(f"{tag}/{p}")
                        info.size = len(data)
                        tar.addfile(info, io.BytesIO(data))
    finally:
        save()
        if not a.folder:
            shutil.rmtree(root, ignore_errors=True)
    bad = any(c["files_differing"] for c in report["comparisons"]) or not report.get(
        "in_process", {"identical": True})["identical"]
    for n, group in enumerate(report.get("outcomes", [])):
        print(f"outcome {n}: " + "; ".join(group), flush=True)
    print(json.dumps({"runs": len(report["runs"]), "skipped": report["skipped_runs"],
                      "differing": {f"run {c['run']}: {c['label']}": c["files_differing"]
                                    for c in report["comparisons"]},
                      "elapsed_s": round(time.perf_counter() - t0, 1)}), flush=True)
    return 1 if bad else 0


if __name__ == "__main__":
    if importlib.util.find_spec("sjena") is None:
        sys.path.insert(0, str(ROOT / "src"))
    sys.exit(main())
