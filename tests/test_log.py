"""sjena.log: one line per feature per file, counted; --strict makes it an error."""

from __future__ import annotations

import logging

import pytest

from sjena.errors import InputError
from sjena.log import Notes, get_logger, install_cli_handler


def test_notes_log_one_line_per_feature_with_counts(caplog):
    notes = Notes("Spheres.glb")
    for _ in range(196):
        notes.add("KHR_materials_sheen is ignored")
    notes.add("COLOR_0 is ignored", 3)
    with caplog.at_level(logging.WARNING, logger="sjena"):
        lines = notes.flush()
    assert lines == ["Spheres.glb: KHR_materials_sheen is ignored (196 times)",
                     "Spheres.glb: COLOR_0 is ignored (3 times)"]
    assert [r.getMessage() for r in caplog.records] == lines
    assert all(r.name == "sjena.assets" for r in caplog.records)
    assert notes.flush() == []  # flushed once


def test_strict_notes_raise_at_the_first():
    notes = Notes("a.glb", strict=True)
    with pytest.raises(InputError, match=r"a\.glb: skins are ignored \(--strict"):
        notes.add("skins are ignored")


def test_cli_handler_prints_the_sjena_prefix(capsys):
    install_cli_handler()
    install_cli_handler()  # once per process
    get_logger("assets").warning("m.glb: x is ignored (1 time)")
    assert capsys.readouterr().err == "sjena: warning: m.glb: x is ignored (1 time)\n"
