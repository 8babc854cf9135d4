"""Batch jobs with the dataset AOVs: one file per AOV and view in its format, the id table
beside the manifest, and a format an AOV cannot take refused up front."""

import json

import numpy as np

from .support import sjena_batch, write_job

JOB = """\
scene = "shadows"
size = [32, 24]
aovs = {aovs}

[output]
folder = "{{folder}}"
format = "{fmt}"

[[views]]
type = "orbit"
count = 2
"""


def test_npy_job_writes_every_aov_and_the_id_table(tmp_path):
    aovs = '["color", "instance", "semantic", "position", "uv", "depth_zbuffer"]'
    job = write_job(tmp_path, text=JOB.format(aovs=aovs, fmt="npy"))
    r = sjena_batch(job, "--workers", 1)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    ids = np.load(out / "instance" / "000000.npy")
    assert ids.dtype == np.uint32 and ids.shape == (24, 32)
    assert np.load(out / "position" / "000001.npy").shape == (24, 32, 3)
    assert np.load(out / "uv" / "000000.npy").shape == (24, 32, 2)
    table = json.loads((out / "ids.json").read_text())
    import sjena

    items = sjena.load_scene("shadows").draw_items()
    assert [e["id"] for e in table["instances"]] == list(range(1, len(items) + 1))
    assert set(np.unique(ids)) <= {0, *(e["id"] for e in table["instances"])}
    assert table["labels"] == {"0": [e["path"] for e in table["instances"]]}


def test_png_instance_ids_are_16_bit_values(tmp_path):
    job = write_job(tmp_path, text=JOB.format(aovs='["instance"]', fmt="png"))
    r = sjena_batch(job, "--workers", 1)
    assert r.returncode == 0, r.stderr
    from PIL import Image

    img = np.asarray(Image.open(tmp_path / "out" / "instance" / "000000.png"))
    import sjena

    want = sjena.Renderer().render(sjena.load_scene("shadows"), (32, 24), aov="instance")
    assert img.max() > 0 and img.max() <= len(sjena.load_scene("shadows").draw_items())
    assert np.unique(img).tolist() == np.unique(want).tolist()


def test_a_format_an_aov_cannot_take_is_refused(tmp_path):
    job = write_job(tmp_path, text=JOB.format(aovs='["color", "position"]', fmt="png"))
    r = sjena_batch(job)
    assert r.returncode == 2
    assert "aovs: AOV 'position' is written as npy or exr" in r.stderr
    assert "Traceback" not in r.stderr
