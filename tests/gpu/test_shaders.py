"""The GLSL composer: defines, includes, #line, cache, and error reports."""

import enum

import pytest

from sjena.gpu import shaders
from sjena.gpu.shaders import ProgramCache, compose, enum_defines, source_files


class Mode(enum.IntEnum):
    A = 0
    B = 3


def test_defines_follow_the_version_line():
    src = compose("forward/forward.frag", {"MAX_LIGHTS": 8, "FLAG": True, "X": 0.5})
    lines = src.splitlines()
    assert lines[0].startswith("#version 330")
    assert "#define MAX_LIGHTS 8" in lines[1:5]
    assert "#define FLAG 1" in lines[1:5]
    assert "#define X 0.5" in lines[1:5]
    assert "#version" not in "\n".join(lines[1:])


def test_includes_are_resolved_once_with_line_directives():
    src = compose("forward/forward.frag", {"MAX_LIGHTS": 8})
    assert "#include" not in src
    files = source_files("forward/forward.frag", {"MAX_LIGHTS": 8})
    assert files[0] == "forward/forward.frag"
    assert "shadow_mapping/filters.glsl" in files  # nested include (via shadow_mapping.glsl)
    # frame.glsl is included by forward.frag only once although listed once; each file once.
    assert src.count("uniform FrameBlock") == 1
    k = files.index("common/lights.glsl")
    assert f"#line 1 {k}" in src


def test_enum_defines_come_from_python():
    d = enum_defines(Mode, "MODE", Mode.B)
    assert d == {"MODE_A": 0, "MODE_B": 3, "MODE": "MODE_B"}


def test_cache_is_keyed_by_path_and_defines():
    a = compose("forward/forward.vert", {"MAX_LIGHTS": 8})
    b = compose("forward/forward.vert", {"MAX_LIGHTS": 8})
    c = compose("forward/forward.vert", {"MAX_LIGHTS": 4})
    assert a is b
    assert a != c


def test_compile_error_prints_numbered_source(renderer, tmp_path, monkeypatch):
    (tmp_path / "bad.vert").write_text("#version 330 core\nvoid main() { gl_Position = oops; }\n")
    (tmp_path / "ok.frag").write_text(
        "#version 330 core\nout vec4 f;\nvoid main() { f = vec4(1); }\n")
    monkeypatch.setattr(shaders, "_root", lambda: tmp_path)
    shaders._compose_cached.cache_clear()
    try:
        with pytest.raises(RuntimeError) as e:
            ProgramCache(renderer.ctx).get("bad.vert", "ok.frag")
    finally:
        shaders._compose_cached.cache_clear()
    msg = str(e.value)
    assert "bad.vert" in msg
    assert "   4: void main() { gl_Position = oops; }" in msg  # version, defines, #line, body


def test_missing_version_is_reported(tmp_path, monkeypatch):
    (tmp_path / "nov.frag").write_text("void main() {}\n")
    monkeypatch.setattr(shaders, "_root", lambda: tmp_path)
    shaders._compose_cached.cache_clear()
    try:
        with pytest.raises(Exception, match="must start with a #version"):
            compose("nov.frag")
    finally:
        shaders._compose_cached.cache_clear()
