"""Helpers of the batch tests: the 50-view job, running `sjena batch`, reading its outputs,
finding and watching its processes."""

import json
import subprocess
import sys
import time
from pathlib import Path

JOB = """\
scene = "shadows"
size = [64, 48]
aovs = ["color", "visibility"]

[output]
folder = "{folder}"

[[views]]
type = "orbit"
count = 20

[[views]]
type = "random"
count = 20
seed = 5
region = "sphere"
radius = [8, 15]
elevation_deg = [10, 70]

[[views]]
type = "light_sweep"
count = 10
"""
VIEWS = 50


def write_job(tmp_path: Path, folder="out", text=JOB) -> Path:
    p = tmp_path / "job.toml"
    p.write_text(text.format(folder=folder))
    return p


def batch_cmd(job, *args):
    return [sys.executable, "-m", "sjena", "batch", str(job), "--progress", "log", *map(str, args)]


def sjena_batch(job, *args):
    return subprocess.run(batch_cmd(job, *args), capture_output=True, text=True, timeout=600)


def records(folder: Path) -> list[dict]:
    """Every complete manifest line, in order."""
    p = folder / "manifest.jsonl"
    if not p.exists():
        return []
    *lines, _ = p.read_bytes().split(b"\n")
    return [json.loads(x) for x in lines]


def checksums(folder: Path) -> dict[str, str]:
    return {e["path"]: e["sha256"] for r in records(folder) for e in r["files"].values()}


def inodes(folder: Path, recs) -> dict[str, tuple]:
    out = {}
    for r in recs:
        for e in r["files"].values():
            st = (folder / e["path"]).stat()
            out[e["path"]] = (st.st_ino, st.st_mtime_ns)
    return out


def wait_for(cond, timeout=120.0, what="condition"):
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def _stat(pid: int):
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()
    return fields[0], int(fields[1])  # state, ppid


def worker_pids(driver: int) -> list[int]:
    """The driver's spawned worker processes (not multiprocessing's resource tracker)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            st = _stat(int(d.name))
            try:
                cmd = (d / "cmdline").read_bytes()
            except OSError:
                continue
            if st and st[1] == driver and b"spawn_main" in cmd:
                pids.append(int(d.name))
    return pids


def alive(pid: int) -> bool:
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")


def assert_complete(folder: Path, reference: dict[str, str]):
    """Every view recorded exactly once, every file there with the reference's bytes."""
    recs = records(folder)
    assert sorted(r["view"] for r in recs) == list(range(VIEWS))
    assert checksums(folder) == reference
    assert not list(folder.rglob("*.tmp"))


def ray_actor_pids() -> list[int]:
    """Processes of this machine running sjena's Ray actor (Ray titles them ray::RenderActor)."""
    pids = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                cmd = (d / "cmdline").read_bytes()
            except OSError:
                continue
            if cmd.startswith(b"ray::RenderActor") and alive(int(d.name)):
                pids.append(int(d.name))
    return pids
