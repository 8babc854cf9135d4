"""The same 50-view job through Ray, on a local Ray cluster this module starts (2 CPUs, usage
statistics off, a small object store, every address on loopback): the files match the local
run's bytes; an actor killed, or the driver killed, loses only the views in flight."""

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from .support import (
    VIEWS,
    alive,
    assert_complete,
    batch_cmd,
    inodes,
    ray_actor_pids,
    records,
    sjena_batch,
    wait_for,
    write_job,
)

RAY_ENV = {
    # One node: Ray then binds and connects on 127.0.0.1 only, not the machine's own address.
    "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0",
    # A cluster on loopback that lives for this module needs no token.
    "RAY_AUTH_MODE": "disabled",
    "RAY_USAGE_STATS_ENABLED": "0",
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def ray_cluster():
    """``ray start --head --block`` in its own process group; stopped by SIGTERM at the end."""
    ray = Path(sys.executable).with_name("ray")
    port = _free_port()
    # Short: Ray puts Unix sockets under it, and their paths must fit in 107 bytes.
    temp = Path(tempfile.mkdtemp(prefix="sjr", dir="/tmp"))
    log = temp / "start.log"
    env = {**os.environ, **RAY_ENV}
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [ray, "start", "--head", f"--port={port}", "--num-cpus=2", "--num-gpus=0",
             "--object-store-memory=100000000", "--include-dashboard=false",
             "--disable-usage-stats", f"--temp-dir={temp}", "--block"],
            env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    saved = {k: os.environ.get(k) for k in RAY_ENV}
    try:
        wait_for(lambda: b"Ray runtime started" in log.read_bytes() or proc.poll() is not None,
                 timeout=180, what="the Ray head node")
        assert proc.poll() is None, log.read_text()
        os.environ.update(RAY_ENV)  # the drivers the tests start inherit the same settings
        yield f"127.0.0.1:{port}"
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
        proc.terminate()
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(60)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)  # whatever of that group is left
        proc.wait()
        shutil.rmtree(temp, ignore_errors=True)


def test_ray_renders_the_local_bytes(tmp_path, reference, ray_cluster):
    job = write_job(tmp_path)
    res = sjena_batch(job, "--ray", ray_cluster, "-j", 2)
    assert res.returncode == 0, res.stderr
    assert "2 Ray actor(s) (one CPU each, llvmpipe)" in res.stdout
    assert "ray-0" in res.stdout and "ray-1" in res.stdout
    assert_complete(tmp_path / "out", reference.checksums)
    assert {r["worker"] for r in records(tmp_path / "out")} == {"ray-0", "ray-1"}
    assert not list((tmp_path / "out").glob(".sjena-ray-probe-*"))
    res = sjena_batch(job, "--ray", ray_cluster, "-j", 2)
    assert res.returncode == 0 and "50 of 50 views were done already" in res.stdout
    assert sjena_batch(job, "--verify").returncode == 0


def test_ray_actor_killed_loses_only_its_batches(tmp_path, reference, ray_cluster):
    job = write_job(tmp_path)
    folder = tmp_path / "out"
    proc = subprocess.Popen(batch_cmd(job, "--ray", ray_cluster, "-j", 2, "--batch-size", 2),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for(lambda: len(records(folder)) >= 10, what="10 views")
        actors = ray_actor_pids()
        assert len(actors) == 2
        os.kill(actors[0], signal.SIGKILL)
        before = records(folder)
        files_before = inodes(folder, before)
        out, err = proc.communicate(timeout=300)
    finally:
        proc.kill()
    assert proc.returncode == 0, err
    assert "died" in err and "handed out again" in err
    assert_complete(folder, reference.checksums)
    assert {p: v for p, v in inodes(folder, records(folder)).items()
            if p in files_before} == files_before


def test_ray_driver_killed_then_resumed_with_driver_writes(tmp_path, reference, ray_cluster):
    job = write_job(tmp_path)
    folder = tmp_path / "out"
    proc = subprocess.Popen(batch_cmd(job, "--ray", ray_cluster, "-j", 2),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    wait_for(lambda: len(records(folder)) >= 10, what="10 views")
    actors = ray_actor_pids()
    proc.kill()
    proc.wait()
    # Ray ends the actors of a driver that is gone.
    wait_for(lambda: not any(alive(p) for p in actors), timeout=120, what="actors to end")
    before = records(folder)
    assert len(before) < VIEWS
    files_before = inodes(folder, before)
    res = sjena_batch(job, "--ray", ray_cluster, "-j", 2, "--ray-files", "driver")
    assert res.returncode == 0, res.stderr
    assert f"{len(before)} of 50 views were done already" in res.stdout
    assert_complete(folder, reference.checksums)
    assert {p: v for p, v in inodes(folder, records(folder)).items()
            if p in files_before} == files_before
    assert sjena_batch(job, "--verify").returncode == 0


def test_ray_cluster_too_small_or_unreachable(tmp_path, ray_cluster):
    job = write_job(tmp_path)
    res = sjena_batch(job, "--ray", ray_cluster, "-j", 5)
    assert res.returncode == 2
    assert "--workers 5: the Ray cluster has 2 CPU(s)" in res.stderr.strip().splitlines()[-1]
    res = sjena_batch(job, "--ray", f"127.0.0.1:{_free_port()}")
    assert res.returncode == 2
    assert "no Ray head node answers there" in res.stderr.strip().splitlines()[-1]
    res = sjena_batch(job, "--ray", "nonsense")
    assert res.returncode == 2 and "expected auto, HOST:PORT" in res.stderr


def test_ray_actor_stopped_is_killed_and_its_views_rendered(tmp_path, reference, ray_cluster):
    """SIGSTOP to an actor: Ray sees a live process; the view timeout finds it stuck."""
    timeout = 15.0
    job = write_job(tmp_path)
    folder = tmp_path / "out"
    proc = subprocess.Popen(batch_cmd(job, "--ray", ray_cluster, "-j", 2, "--batch-size", 1,
                                      "--view-timeout", timeout),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stopped = None
    try:
        wait_for(lambda: {r["worker"] for r in records(folder)} == {"ray-0", "ray-1"},
                 what="a view of each actor")
        actors = ray_actor_pids()
        assert len(actors) == 2
        stopped = actors[0]
        os.kill(stopped, signal.SIGSTOP)
        t_stop = time.monotonic()
        out, err = proc.communicate(timeout=600)
        took = time.monotonic() - t_stop
    finally:
        proc.kill()
        if stopped is not None and alive(stopped):
            os.kill(stopped, signal.SIGKILL)
            os.kill(stopped, signal.SIGCONT)
    assert proc.returncode == 0, err
    assert took < 2 * timeout, (took, err)
    assert "spent over 15 s on a batch of 1 view(s)" in err and "handed out again" in err, err
    assert_complete(folder, reference.checksums)
    wait_for(lambda: not alive(stopped), timeout=60, what="the stopped actor to end")
