"""The Khronos glTF-Validator's own test suite (372 models with its expected reports), run
through sjena's importer by scripts/gltf_validator_suite.py: every valid model loads or is
refused only for having nothing to draw, and at least 95 % of the invalid ones are refused in
one line naming the JSON pointer (or GLB byte) of the validator's first error. Runs where the
shared assets are beside the repository (skipped elsewhere)."""

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SUITE = ROOT / ".." / "shared" / "assets" / "gltf-validator" / "test"

pytestmark = pytest.mark.skipif(not SUITE.is_dir(), reason="shared assets not present")


def _suite():
    spec = importlib.util.spec_from_file_location("gltf_validator_suite",
                                                  ROOT / "scripts" / "gltf_validator_suite.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_validator_suite():
    suite = _suite()
    r = suite.run(SUITE)
    assert r.valid == 129 and r.invalid == 243, suite.table(r)
    assert not r.crashed, r.crashed[:5]
    assert not r.valid_refused, r.valid_refused[:5]
    assert r.invalid_refused == r.invalid, suite.table(r)
    assert r.pointer_share >= 0.95, "\n".join(r.invalid_missed[:10])
    assert r.problem_share >= 0.95, "\n".join(r.problem_missed[:10])
