"""What a batch job file may make sjena read: its scene inside the job's folder unless
``allow_outside_paths = true`` (or ``--allow-outside-paths``), a regular file, never a FIFO."""

import os

import pytest

from sjena.batch.job import load_job
from sjena.errors import InputError

JOB = """\
scene = "{scene}"
size = [8, 8]
[output]
folder = "out"
[[views]]
type = "orbit"
count = 1
"""
SCENE = '[[objects]]\nmesh = { type = "cube" }\n'


def _job(folder, scene, extra=""):
    p = folder / "job.toml"
    p.write_text(extra + JOB.format(scene=scene))
    return p


@pytest.fixture
def outside(tmp_path):
    """tmp/jobs/job.toml's scene tmp/scenes/s.toml, outside the job's folder."""
    (tmp_path / "jobs").mkdir()
    (tmp_path / "scenes").mkdir()
    (tmp_path / "scenes" / "s.toml").write_text(SCENE)
    return tmp_path


@pytest.mark.parametrize("scene", ["../scenes/s.toml", "ABS", "link/s.toml"])
def test_scene_outside_the_jobs_folder_needs_the_key_or_the_flag(outside, scene):
    (outside / "jobs" / "link").symlink_to(outside / "scenes")
    scene = str(outside / "scenes" / "s.toml") if scene == "ABS" else scene
    job = _job(outside / "jobs", scene)
    with pytest.raises(InputError, match=r"job\.toml: scene: .* is outside the folder of "
                                         r"job\.toml .* allow_outside_paths = true in the job "
                                         r"file \(or --allow-outside-paths\) allows it$"):
        load_job(job)
    real = str((outside / "scenes" / "s.toml").resolve())
    assert load_job(job, allow_outside_paths=True).scene == real
    job = _job(outside / "jobs", scene, "allow_outside_paths = true\n")
    loaded = load_job(job)
    assert loaded.scene == real and loaded.allow_outside_paths
    assert loaded.file_access().allow_outside_paths


def test_the_key_is_a_boolean(outside):
    job = _job(outside / "jobs", "shadows", 'allow_outside_paths = "yes"\n')
    with pytest.raises(InputError, match="allow_outside_paths: expected true or false"):
        load_job(job)


def test_a_fifo_scene_or_job_is_named_as_such(tmp_path):
    os.mkfifo(tmp_path / "s.toml")
    with pytest.raises(InputError, match=r"job\.toml: scene: scene file 's\.toml' .* is a FIFO "
                                         r"\(named pipe\), not a file"):
        load_job(_job(tmp_path, "s.toml"))
    os.mkfifo(tmp_path / "fifo.toml")
    with pytest.raises(InputError, match=r"fifo\.toml: the job file is a FIFO"):
        load_job(tmp_path / "fifo.toml")


def test_a_folder_scene_or_job_is_named_as_such(tmp_path):
    (tmp_path / "s.toml").mkdir()
    with pytest.raises(InputError, match=r"job\.toml: scene: scene file 's\.toml' .* is a "
                                         "folder, not a file"):
        load_job(_job(tmp_path, "s.toml"))
    with pytest.raises(InputError, match=r": the job file is a folder, not a file"):
        load_job(tmp_path)


def test_nul_in_the_scene_name(tmp_path):
    with pytest.raises(InputError, match=r"job\.toml: scene: contains a NUL character"):
        load_job(_job(tmp_path, "a\\u0000b.toml"))
