"""The manifest heals: every kind of damaged line is moved to manifest.damaged.jsonl and its view
rendered again by one rerun, after which --verify passes; lines are parsed with bounded length
and depth (no RecursionError, whatever the line); nothing in the output folder is followed
through a symbolic link."""

import hashlib
import json
import shutil

import pytest

from sjena.batch import manifest
from sjena.batch.job import load_job
from sjena.batch.manifest import (
    DAMAGED_NAME,
    MAX_DEPTH,
    MAX_LINE_BYTES,
    ManifestWriter,
    nesting_depth,
    parse_line,
    parse_manifest,
    read_manifest,
)
from sjena.batch.runner import verify_job
from sjena.errors import OutputError

from .support import JOB, checksums, records, sjena_batch, write_job

SMALL = JOB.split("[[views]]")[0] + "[[views]]\ntype = \"orbit\"\ncount = 4\n"


def _depth(value) -> int:
    """The nesting depth of a parsed JSON value: the reference for nesting_depth."""
    if isinstance(value, list):
        return 1 + max((_depth(v) for v in value), default=0)
    if isinstance(value, dict):
        return 1 + max((_depth(v) for v in value.values()), default=0)
    return 0


@pytest.mark.parametrize("value", [
    0, "x", [], {}, [[[]]], {"a": [1, {"b": [2, [3]]}]},
    {"s": "[[[{{{ not brackets ]]]", "t": ["\"[", "\\\\", "]\\\""]},
    [[["deep"]] * 3] * 2, {"view": 1, "files": {"color": {"path": "color/000001.png"}}},
])
def test_nesting_depth_is_the_depth_of_the_json(value):
    text = json.dumps(value)
    assert nesting_depth(text) == _depth(value)


@pytest.mark.parametrize("text, depth", [
    ('"abc[[[', 0),  # an unterminated string runs to the end
    ('[1"a[[["', 1),
    ('["\\"', 1),  # ["\" : the escaped quote does not end the string
    ('[[[[["]]', 5),
    ('{"a":[[', 3),
    ('"' + '\\"' * 100_000, 0),  # linear: no rescan from every escaped quote
    ('"' + '\\"' * 100_000 + '\\', 0),  # and a lone backslash at the end
])
def test_nesting_depth_of_broken_json(text, depth):
    """Where json stops at an error, the scan counts the brackets json opened before it."""
    assert nesting_depth(text) == depth
    with pytest.raises(ValueError):
        json.loads(text)


def test_lines_are_parsed_with_bounded_depth_and_length():
    record = {"view": 1, "files": {}}
    assert parse_line(json.dumps(record).encode()) == (record, None)
    deep = b"[" * 100_000 + b"]" * 100_000
    assert parse_line(deep) == (None, f"nested deeper than {MAX_DEPTH} levels")
    # Brackets inside a string are text: a record with 100,000 of them is a record.
    text = {"view": 2, "files": {}, "note": "[" * 100_000}
    assert parse_line(json.dumps(text).encode())[0] == text
    just = {"view": 3, "files": {}, "pad": ""}
    just["pad"] = "x" * (MAX_LINE_BYTES - len(json.dumps(just)))
    assert parse_line(json.dumps(just).encode())[0] == just
    just["pad"] += "x"
    assert parse_line(json.dumps(just).encode()) == (None, f"longer than {MAX_LINE_BYTES} bytes")
    assert parse_line(b"\xff\xfe{}") == (None, "not UTF-8")
    assert parse_line(b'{"view": 1, "files": {}}\x00') == (None, "holds NUL bytes")
    assert parse_line(b'{"view": true, "files": {}}')[1].startswith("not a view record")
    assert parse_line(b"[1, 2]")[1].startswith("not a view record")


def test_an_over_long_line_is_never_read_whole(tmp_path, monkeypatch):
    monkeypatch.setattr(manifest, "MAX_LINE_BYTES", 1000)
    good = b'{"view":0,"files":{}}\n'
    data = good + b"y" * 50_000 + b"\n" + good.replace(b"0", b"1") + b"z" * 3000
    m = parse_manifest(data)
    assert sorted(m.records) == [0, 1] and m.damaged == [2] and m.torn_tail
    d = m.damage[0]
    assert (d.offset, d.length, d.reason) == (len(good), 50_000, "longer than 1000 bytes")
    assert m.tail_offset == len(data) - 3000


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    """A 4-view job rendered once; each test damages a copy."""
    d = tmp_path_factory.mktemp("heal")
    job = write_job(d, text=SMALL)
    res = sjena_batch(job, "-j", 1)
    assert res.returncode == 0, res.stderr
    return d


def _copy(rendered, tmp_path):
    shutil.copytree(rendered / "out", tmp_path / "out")
    return write_job(tmp_path, text=SMALL), tmp_path / "out"


DAMAGE = {
    "garbage": lambda line: b"this is not a record",
    "truncated": lambda line: line[:len(line) // 2],
    "not utf-8": lambda line: line[:40] + b"\xff\xfe\xc3" + line[43:],
    "nul bytes": lambda line: b"\x00" * len(line),
    "50 MB": lambda line: line[:-1] + b', "pad": "' + b"x" * 50_000_000 + b'"}',
    "nested": lambda line: b"[" * 100_000 + b"]" * 100_000,
    "empty": lambda line: b"",
}


@pytest.mark.parametrize("kind", list(DAMAGE))
def test_a_damaged_line_is_quarantined_and_its_view_rendered_by_one_rerun(rendered, tmp_path,
                                                                          kind):
    job, folder = _copy(rendered, tmp_path)
    path = folder / "manifest.jsonl"
    lines = path.read_bytes().split(b"\n")
    assert len(lines) == 5 and lines[-1] == b""
    view = json.loads(lines[1])["view"]
    bad = DAMAGE[kind](lines[1])
    lines[1] = bad
    path.write_bytes(b"\n".join(lines))
    expected = checksums(rendered / "out")

    rep = verify_job(load_job(job))  # in-process: a RecursionError would be raised here
    assert rep.problems[0].startswith("manifest line 2: ")
    assert f"view {view}: not rendered" in rep.problems
    res = sjena_batch(job, "--verify")
    assert res.returncode == 1 and "manifest line 2: " in res.stdout
    assert "Traceback" not in res.stderr

    res = sjena_batch(job, "-j", 1)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr
    assert f"manifest: moved 1 damaged line(s) to {DAMAGED_NAME} (line(s) 2:" in res.stderr
    assert "3 of 4 views were done already" in res.stdout and "rendered 1 views" in res.stdout
    assert not read_manifest(folder).damage  # the manifest holds records only
    assert sorted(r["view"] for r in records(folder)) == [0, 1, 2, 3]
    assert checksums(folder) == expected
    quarantined = [json.loads(x) for x in (folder / DAMAGED_NAME).read_bytes().splitlines()]
    assert len(quarantined) == 1
    q = quarantined[0]
    assert q["line"] == 2 and q["bytes"] == len(bad)
    assert q["sha256"] == hashlib.sha256(bad).hexdigest()
    kept = q["text"].encode("utf-8", "surrogateescape")
    assert kept == bad[:MAX_LINE_BYTES] and q["truncated"] == (len(bad) > MAX_LINE_BYTES)
    res = sjena_batch(job, "--verify")
    assert res.returncode == 0, res.stdout + res.stderr
    again = sjena_batch(job, "-j", 1)
    assert again.returncode == 0 and "moved" not in again.stderr
    assert "4 of 4 views were done already" in again.stdout


def test_damage_everywhere_at_once_keeps_every_good_record_in_order(tmp_path):
    data = [json.dumps({"view": i % 3, "files": {"n": i}}).encode() for i in range(8)]
    data[1], data[4], data[6] = b"junk", b"\xff", b"[" * 1000
    (tmp_path / "manifest.jsonl").write_bytes(b"\n".join(data) + b"\n" + b'{"view": 7')
    w = ManifestWriter(tmp_path)
    try:
        m = w.read()
        assert m.damaged == [2, 5, 7] and m.torn_tail
        w.append([{"view": 9, "files": {}}])
    finally:
        w.close()
    kept = (tmp_path / "manifest.jsonl").read_bytes()
    good = [x for k, x in enumerate(data) if k not in (1, 4, 6)]
    assert kept == b"\n".join(good) + b'\n{"view":9,"files":{}}\n'
    m = read_manifest(tmp_path)
    assert not m.damage and m.records[0]["files"] == {"n": 3}  # the last record of view 0
    q = [json.loads(x)["line"] for x in (tmp_path / DAMAGED_NAME).read_bytes().splitlines()]
    assert q == [2, 5, 7]


def _outside_untouched(tmp_path, run):
    """Run ``run`` with a file outside the output folder that links inside point to."""
    outside = tmp_path / "precious.txt"
    outside.write_bytes(b"precious\n")
    before = outside.stat()
    listing = sorted(p.name for p in tmp_path.iterdir())
    res = run(outside)
    assert outside.read_bytes() == b"precious\n"
    assert outside.stat().st_mtime_ns == before.st_mtime_ns
    assert sorted(p.name for p in tmp_path.iterdir()) == listing
    return res


def _one_line(res, *needles):
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    lines = [x for x in res.stderr.splitlines() if x.strip()]
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    for n in needles:
        assert n in lines[0], lines[0]


@pytest.mark.parametrize("name", ["manifest.jsonl", "manifest.lock"])
def test_a_symlinked_manifest_or_lock_is_refused(tmp_path, name):
    job = write_job(tmp_path, text=SMALL)
    folder = tmp_path / "out"
    folder.mkdir()

    def run(outside):
        (folder / name).symlink_to(outside)
        res = sjena_batch(job, "-j", 1)
        _one_line(res, f"{folder / name}: is a symbolic link")
        if name == "manifest.jsonl":
            _one_line(sjena_batch(job, "--verify"), f"{folder / name}: is a symbolic link")
        return res

    _outside_untouched(tmp_path, run)
    assert not list(folder.rglob("*.png"))


def test_a_symlinked_aov_folder_is_refused(tmp_path):
    job = write_job(tmp_path, text=SMALL)
    folder = tmp_path / "out"
    folder.mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (folder / "color").symlink_to(elsewhere)
    _one_line(sjena_batch(job, "-j", 1), f"{folder / 'color'} is a symbolic link")
    assert not list(elsewhere.iterdir())


def test_a_view_file_replaced_by_a_link_is_rendered_again(rendered, tmp_path):
    job, folder = _copy(rendered, tmp_path)
    rec = records(folder)[2]
    target = folder / rec["files"]["color"]["path"]
    expected = target.read_bytes()

    def run(outside):
        target.unlink()
        target.symlink_to(outside)
        res = sjena_batch(job, "--verify")
        assert res.returncode == 1
        assert f"{rec['files']['color']['path']}: is a symbolic link" in res.stdout
        res = sjena_batch(job, "-j", 1)
        assert res.returncode == 0 and "rendered 1 views" in res.stdout, res.stderr
        return res

    _outside_untouched(tmp_path, run)
    assert not target.is_symlink() and target.read_bytes() == expected
    assert sjena_batch(job, "--verify").returncode == 0


def test_a_fifo_in_place_of_the_manifest_is_refused_not_waited_on(tmp_path):
    import os

    job = write_job(tmp_path, text=SMALL)
    folder = tmp_path / "out"
    folder.mkdir()
    os.mkfifo(folder / "manifest.jsonl")
    with pytest.raises(OutputError, match="is not a regular file"):
        read_manifest(folder)
    res = sjena_batch(job, "--verify")
    _one_line(res, "manifest.jsonl: is not a regular file")
