"""Bounded parsing (sjena.assets.documents): a JSON or TOML document nested past
MAX_NESTING_DEPTH, a TOML key of too many dots or a document past MAX_DOCUMENT_BYTES is one
InputError naming the file and the line, found by a scan before the recursive parsers run,
in every front end that parses them (glTF, scene files, job files, the command line)."""

import json
import re

import pytest

from sjena.assets import documents, gltf
from sjena.assets.documents import check_json, check_toml
from sjena.batch.job import load_job
from sjena.errors import InputError
from sjena.limits import MAX_NESTING_DEPTH
from sjena.scenes import scenefile

from ..helpers import fails_cleanly as _fails_cleanly
from ..helpers import sjena
from .gltf_files import triangle_doc

DEEP = 100_000
CUBE = '[[objects]]\nmesh = { type = "cube" }\n'


def _raises(fn, message):
    with pytest.raises(InputError) as e:
        fn()
    assert re.search(message, str(e.value)), str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.parametrize("open_, close", [("[", "]"), ('{"a":', "}")])
def test_json_nesting_at_and_past_the_limit(open_, close):
    ok = open_ * MAX_NESTING_DEPTH + "1" + close * MAX_NESTING_DEPTH
    check_json(ok, "x.json")
    assert json.loads(ok) is not None
    bad = "\n" + open_ * (MAX_NESTING_DEPTH + 1) + "1" + close * (MAX_NESTING_DEPTH + 1)
    _raises(lambda: check_json(bad, "x.json"), r"^x\.json: line 2: arrays and objects nest "
            rf"more than {MAX_NESTING_DEPTH} levels deep")


def _reference_depth(text):
    """Where a character-by-character JSON reader first passes the nesting limit; ("stop", i)
    where it meets a backslash outside a string (invalid JSON: the parser stops there)."""
    depth, inside, escaped = 0, False, False
    for i, ch in enumerate(text):
        if inside:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                inside = False
        elif ch == "\\":
            return ("stop", i)
        elif ch == '"':
            inside = True
        elif ch in "[{":
            depth += 1
            if depth > MAX_NESTING_DEPTH:
                return i
        elif ch in "]}":
            depth -= 1
    return None


@pytest.mark.parametrize("chunk", [3, 64])
def test_json_scan_matches_a_character_loop(monkeypatch, chunk):
    """The vectorised scan, in chunks of any size, finds what a plain loop finds."""
    import random

    monkeypatch.setattr(documents, "_SCAN_CHUNK", chunk)
    rng = random.Random(chunk)
    for _ in range(500):
        text = "".join(rng.choice('[[[{{]}"\\ab') for _ in range(rng.randint(0, 300)))
        got, want = documents._json_too_deep(text.encode()), _reference_depth(text)
        if isinstance(want, tuple):  # past an invalid byte the scan may only count more
            assert got is None or got > want[1], text
        else:
            assert got == want, text


def test_brackets_inside_strings_do_not_count():
    text = json.dumps({"a": "[" * DEEP, "b": '\\"[{' * 1000, "c": [[1]]})
    check_json(text, "x.json")
    check_toml('a = "' + "[" * DEEP + '"\nb = \'' + "{" * DEEP + "'\n# " + "[" * DEEP +
               '\nc = """\n' + "[" * DEEP + '\n"""\n', "x.toml")


@pytest.mark.parametrize("text", [
    "a = " + "[" * DEEP + "]" * DEEP,
    "a = " + "{b = " * DEEP + "1" + "}" * DEEP,
    "[" + ".".join(["t"] * DEEP) + "]\nx = 1\n",
    ".".join(["k"] * DEEP) + " = 1\n",
    ".".join(['"q"'] * DEEP) + " = 1\n",
    "x = { " + ".".join(["1"] * DEEP) + " = 2 }\n",
], ids=["arrays", "inline tables", "table header", "dotted key", "quoted key", "digit key"])
def test_deep_toml_is_refused_before_parsing(text):
    _raises(lambda: check_toml(text, "s.toml"), rf"^s\.toml: line 1: .*more than "
            rf"{MAX_NESTING_DEPTH} .*MAX_NESTING_DEPTH")


def test_floats_and_times_are_not_dotted_keys():
    values = ", ".join(["1.5"] * 1000)
    check_toml(f"a = [{values}]\nt = 07:32:00.999\nd = 1979-05-27T07:32:00.5Z\n"
               + ".".join(["k"] * MAX_NESTING_DEPTH) + " = 1\n", "s.toml")


def test_document_size_limit(monkeypatch):
    monkeypatch.setattr(documents, "MAX_DOCUMENT_BYTES", 100)
    _raises(lambda: check_json("[" + "1," * 60 + "1]", "x.json"),
            r"^x\.json: the JSON document is larger than the 100 bytes sjena parses")
    _raises(lambda: check_toml("a = 1\n" * 20, "x.toml"), r"^x\.toml: the TOML document is "
            "larger than the 100 bytes")


# ---------------------------------------------------------------------------------------------
# the front ends


def _deep_gltf(tmp_path):
    doc = triangle_doc()
    text = json.dumps(doc)[:-1] + ', "extras": ' + "[" * DEEP + "]" * DEEP + "}"
    (tmp_path / "m.gltf").write_text(text)
    return tmp_path / "m.gltf"


def test_gltf(tmp_path):
    _raises(lambda: gltf.load(_deep_gltf(tmp_path)), r"^m\.gltf: line 1: arrays and objects "
            "nest more than")


def test_scene_file(tmp_path):
    (tmp_path / "s.toml").write_text(CUBE + "x = " + "[" * DEEP + "]" * DEEP + "\n")
    _raises(lambda: scenefile.load(tmp_path / "s.toml"), r"^s\.toml: line 3: arrays and tables "
            "nest more than")


def test_job_file(tmp_path):
    (tmp_path / "job.toml").write_text("x = " + "[" * DEEP + "]" * DEEP + "\n")
    _raises(lambda: load_job(tmp_path / "job.toml"), r"job\.toml: line 1: arrays and tables nest")


def test_the_command_line(tmp_path):
    (tmp_path / "s.toml").write_text(CUBE + "x = " + "{a = " * DEEP + "1" + "}" * DEEP + "\n")
    out = tmp_path / "x.png"
    _fails_cleanly(sjena("render", tmp_path / "s.toml", "-o", out), "s.toml: line 3: arrays")
    _fails_cleanly(sjena("compare", tmp_path / "s.toml", "--toggle", "shadows", "-o", out),
                   "s.toml: line 3: arrays")
    _fails_cleanly(sjena("render", _deep_gltf(tmp_path), "-o", out), "m.gltf: line 1: arrays")
    (tmp_path / "job.toml").write_text('scene = "s.toml"\n' + "y = " + "[" * DEEP + "]" * DEEP)
    for extra in ((), ("--verify",)):
        _fails_cleanly(sjena("batch", tmp_path / "job.toml", *extra), "job.toml: line 2: arrays")
    (tmp_path / "job.toml").write_text('scene = "s.toml"\nsize = [8, 8]\n[output]\nfolder = "o"'
                                       '\n[[views]]\ntype = "orbit"\ncount = 1\n')
    for extra in ((), ("--verify",)):  # the job is fine, its scene is not
        _fails_cleanly(sjena("batch", tmp_path / "job.toml", *extra), "s.toml: line 3: arrays")
    assert not out.exists()
