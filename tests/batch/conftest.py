"""The reference render of the 50-view job, shared by the local and the Ray tests."""

from dataclasses import dataclass
from pathlib import Path

import pytest

from .support import VIEWS, checksums, sjena_batch, write_job


@dataclass(frozen=True)
class Reference:
    folder: Path
    checksums: dict


@pytest.fixture(scope="session")
def reference(tmp_path_factory) -> Reference:
    """The job rendered by one local worker: the files every other run must reproduce."""
    d = tmp_path_factory.mktemp("ref")
    res = sjena_batch(write_job(d), "-j", 1)
    assert res.returncode == 0, res.stderr
    assert "rendered 50 views" in res.stdout and "views/s" in res.stdout
    sums = checksums(d / "out")
    assert len(sums) == 2 * VIEWS
    return Reference(d / "out", sums)
