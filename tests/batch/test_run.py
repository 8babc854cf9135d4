"""``sjena batch`` end to end on llvmpipe: a 50-view job rendered, killed (a worker, the driver,
Ctrl-C), resumed, verified; byte-identical files whatever the worker count; clear errors."""

import os
import signal
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from ..helpers import fails_cleanly
from .support import (
    JOB,
    VIEWS,
    alive,
    assert_complete,
    batch_cmd,
    inodes,
    records,
    sjena_batch,
    wait_for,
    worker_pids,
    write_job,
)


def test_reference_run_writes_files_and_manifest(reference):
    folder = reference.folder
    rec = records(folder)[0]
    img = np.asarray(Image.open(folder / rec["files"]["color"]["path"]))
    assert img.shape == (48, 64, 3) and img.std() > 5
    assert rec["files"]["visibility"]["path"].startswith("visibility/")
    assert {"K", "camera_from_world", "world_from_camera", "clip_from_view"} <= set(rec["camera"])
    assert rec["lights"][0]["type"] == "SpotLight" and len(rec["key"]) == 64
    assert rec["device"].startswith("llvmpipe")


def test_two_workers_render_the_same_bytes(tmp_path, reference):
    job = write_job(tmp_path)
    res = sjena_batch(job, "-j", 2)
    assert res.returncode == 0, res.stderr
    assert "local-0" in res.stdout and "local-1" in res.stdout
    assert_complete(tmp_path / "out", reference.checksums)
    workers = {r["worker"] for r in records(tmp_path / "out")}
    assert workers == {"local-0", "local-1"}  # both took part, in whatever order
    again = sjena_batch(job, "-j", 2)
    assert again.returncode == 0 and "50 of 50 views were done already" in again.stdout
    assert sjena_batch(job, "--verify").returncode == 0


def test_sigkill_to_a_worker_loses_only_its_views_in_flight(tmp_path, reference):
    job = write_job(tmp_path)
    folder = tmp_path / "out"
    proc = subprocess.Popen(batch_cmd(job, "-j", 2), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: len(records(folder)) >= 10, what="10 views")
        pids = worker_pids(proc.pid)
        assert len(pids) == 2
        os.kill(pids[0], signal.SIGKILL)
        before = records(folder)
        assert len(before) < VIEWS
        files_before = inodes(folder, before)
        out, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "was killed by SIGKILL" in err and "handed out again" in err
    assert_complete(folder, reference.checksums)
    # Views recorded before the kill were never rendered again: same files, untouched.
    assert {p: v for p, v in inodes(folder, records(folder)).items()
            if p in files_before} == files_before
    manifest = (folder / "manifest.jsonl").read_bytes()
    res = sjena_batch(job, "-j", 2)
    assert res.returncode == 0 and "50 of 50 views were done already" in res.stdout
    assert (folder / "manifest.jsonl").read_bytes() == manifest
    assert sjena_batch(job, "--verify").returncode == 0


def test_sigkill_to_the_driver_then_resume(tmp_path, reference):
    job = write_job(tmp_path)
    folder = tmp_path / "out"
    proc = subprocess.Popen(batch_cmd(job, "-j", 2), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    wait_for(lambda: len(records(folder)) >= 10, what="10 views")
    pids = worker_pids(proc.pid)
    assert len(pids) == 2
    proc.kill()
    proc.wait()
    # Orphaned workers notice the driver is gone and exit by themselves.
    wait_for(lambda: not any(alive(p) for p in pids), timeout=60, what="workers to exit")
    # And a crash mid-append: the last line is cut in half.
    path = folder / "manifest.jsonl"
    data = path.read_bytes()
    last = data[:-1].rsplit(b"\n", 1)[-1]
    path.write_bytes(data[:len(data) - len(last) // 2 - 1])
    before = records(folder)
    assert 9 <= len(before) < VIEWS
    files_before = inodes(folder, before)
    kept = path.read_bytes()[:path.read_bytes().rfind(b"\n") + 1]

    res = sjena_batch(job, "-j", 2)
    assert res.returncode == 0, res.stderr
    assert f"{len(before)} of 50 views were done already" in res.stdout
    assert f"rendered {VIEWS - len(before)} views" in res.stdout
    assert "torn last line" in res.stderr
    assert path.read_bytes().startswith(kept)  # append-only: earlier records untouched
    assert_complete(folder, reference.checksums)
    assert {p: v for p, v in inodes(folder, records(folder)).items()
            if p in files_before} == files_before
    assert sjena_batch(job, "--verify").returncode == 0


def test_ctrl_c_stops_cleanly_and_says_how_far_it_got(tmp_path, reference):
    job = write_job(tmp_path)
    folder = tmp_path / "out"
    # Its own process group, as a terminal's foreground job: Ctrl-C reaches every process.
    proc = subprocess.Popen(batch_cmd(job, "-j", 2), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        wait_for(lambda: len(records(folder)) >= 5, what="5 views")
        pids = worker_pids(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    done = len(records(folder))
    assert done < VIEWS
    last = err.strip().splitlines()[-1]
    assert last == (f"sjena: interrupted: {done} of {VIEWS} views done ({done} in this run); "
                    "run the same command again to resume"), err
    assert "Traceback" not in err
    assert not any(alive(p) for p in pids)
    res = sjena_batch(job, "-j", 2)
    assert res.returncode == 0 and f"{done} of 50 views were done already" in res.stdout
    assert_complete(folder, reference.checksums)


def test_verify_finds_damage_and_a_rerun_repairs_exactly_that(tmp_path):
    small = JOB.split("[[views]]")[0] + "[[views]]\ntype = \"orbit\"\ncount = 5\n"
    job = write_job(tmp_path, text=small)
    folder = tmp_path / "out"
    assert sjena_batch(job, "-j", 1).returncode == 0
    recs = records(folder)
    damaged = folder / recs[1]["files"]["color"]["path"]
    data = bytearray(damaged.read_bytes())
    data[-20] ^= 0xFF
    damaged.write_bytes(bytes(data))
    gone = folder / recs[3]["files"]["visibility"]["path"]
    gone.unlink()
    res = sjena_batch(job, "--verify")
    assert res.returncode == 1
    assert f"{recs[1]['files']['color']['path']}: sha256" in res.stdout
    assert f"{recs[3]['files']['visibility']['path']}: missing" in res.stdout
    assert "2 problem(s)" in res.stderr
    res = sjena_batch(job, "-j", 1)
    assert res.returncode == 0 and "3 of 5 views were done already" in res.stdout
    assert "rendered 2 views" in res.stdout
    assert sjena_batch(job, "--verify").returncode == 0


@pytest.mark.parametrize("text, needles", [
    ('scene = "shadows"\nsize = [64, 48]\n', ["job.toml: output: required key is missing"]),
    (JOB.replace('count = 20\n', 'count = -3\n', 1), ["job.toml: views[0].count: expected"]),
    (JOB.replace('"orbit"', '"spiral"'), ["job.toml: views[0].type", "spiral"]),
    (JOB.replace('"shadows"', '"nope"'), ["job.toml: scene: unknown scene 'nope'"]),
    (JOB.replace('["color", "visibility"]', '["colour"]'), ["job.toml: aovs", "'colour'"]),
    (JOB.replace("count = 10\n", "count = 10\nlight = 7\n"), ["views[2].light", "got index 7"]),
    ("scene = [", ["job.toml: not valid TOML"]),
])
def test_bad_job_files_exit_2_with_one_line(tmp_path, text, needles):
    job = write_job(tmp_path, text=text.replace("{folder}", "out") if "{" in text else text)
    fails_cleanly(sjena_batch(job), *needles)
    assert not (tmp_path / "out").exists()


def test_bad_options_and_missing_job(tmp_path):
    job = write_job(tmp_path)
    fails_cleanly(sjena_batch(tmp_path / "missing.toml"), "missing.toml: job file not found")
    fails_cleanly(sjena_batch(job, "-j", 0), "--workers: expected an integer >= 1")
    fails_cleanly(sjena_batch(job, "--devices", "a,b"), "--devices")
    fails_cleanly(sjena_batch(job, "--ray", "auto", "--devices", "0"), "--devices")
    line = fails_cleanly(sjena_batch(job, "--devices", "97"), "worker local-0: starting")
    assert "EGL device 97" in line


def test_unwritable_output_folder_exits_2(tmp_path):
    (tmp_path / "afile").write_text("not a folder")
    job = write_job(tmp_path, folder="afile/out")
    fails_cleanly(sjena_batch(job), "job.toml: output.folder", "cannot create")
    if Path("/sys/kernel").is_dir():  # sysfs refuses new entries, even to root
        job = write_job(tmp_path, folder="/sys/kernel/sjena-batch-out")
        fails_cleanly(sjena_batch(job), "output.folder", "/sys/kernel/sjena-batch-out")
    if os.geteuid() != 0:  # permission bits bind everyone but root
        ro = tmp_path / "ro"
        (ro / "color").mkdir(parents=True)
        (ro / "visibility").mkdir()
        ro.chmod(0o555)
        try:
            job = write_job(tmp_path, folder="ro")
            fails_cleanly(sjena_batch(job), "output.folder", "not writable")
        finally:
            ro.chmod(0o755)


@pytest.mark.parametrize("fmt", ["npy", "exr", "png16"])
def test_other_formats_hold_the_same_values(tmp_path, fmt):
    """npy holds the float AOVs as rendered; EXR the same floats; 16-bit PNG colour is 8-bit
    colour x 257. Three views of two AOVs each, as small as they come."""
    head = JOB.split("[output]")[0].replace('["color", "visibility"]', '["color", "depth"]')
    views = '[[views]]\ntype = "orbit"\ncount = 3\n'
    out = {"npy": 'format = "npy"', "exr": 'format = "exr"', "png16": "bit_depth = 16"}[fmt]
    ref_job = tmp_path / "ref.toml"
    ref_job.write_text(head + '[output]\nfolder = "ref"\nformat = "npy"\n' + views)
    job = tmp_path / "job.toml"
    job.write_text(head + f'[output]\nfolder = "out"\n{out}\n' + views)
    for j in (ref_job, job):
        res = sjena_batch(j, "-j", 1)
        assert res.returncode == 0, res.stderr
    for r, ref in zip(records(tmp_path / "out"), records(tmp_path / "ref"), strict=True):
        color = np.load(tmp_path / "ref" / ref["files"]["color"]["path"])
        depth = np.load(tmp_path / "ref" / ref["files"]["depth"]["path"])
        assert color.dtype == np.uint8 and depth.dtype == np.float32 and depth.max() > 5
        c_path = tmp_path / "out" / r["files"]["color"]["path"]
        d_path = tmp_path / "out" / r["files"]["depth"]["path"]
        if fmt == "exr":
            import OpenEXR

            assert np.array_equal(OpenEXR.File(str(d_path)).channels()["Y"].pixels, depth)
            lin = OpenEXR.File(str(c_path)).channels()["RGB"].pixels
            assert lin.shape == color.shape and np.abs(lin - (color / 255.0) ** 2.2).max() < 0.02
        elif fmt == "png16":
            import png

            w, h, rows, meta = png.Reader(filename=str(c_path)).read()
            q = np.vstack(list(rows)).reshape(h, w, 3)
            assert meta["bitdepth"] == 16 and np.array_equal(q, color.astype(np.uint16) * 257)
        else:
            assert np.array_equal(np.load(d_path), depth)
