"""The manifest: one JSON object per line per rendered view, appended and fsynced as views finish.

A crash can cut the last line short; readers skip such a torn tail, and the writer cuts it off
before appending, so the next record starts on a line of its own. A view may appear more than once
(rendered again after its files went missing, or after the job changed): the last record wins.
One writer at a time: the writer holds an exclusive ``flock`` on the manifest.
"""

from __future__ import annotations

import fcntl
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import OutputError, SjenaError

MANIFEST_NAME = "manifest.jsonl"


@dataclass
class ManifestContents:
    """What a manifest holds.

    Attributes:
        records: the last record of each view id.
        lines: complete lines read.
        damaged: 1-based numbers of complete lines that are not a view record (skipped: their
            views count as not done and are rendered again).
        torn_tail: whether the file ended in a partial line (a write cut short by a crash).
    """

    records: dict[int, dict] = field(default_factory=dict)
    lines: int = 0
    damaged: list[int] = field(default_factory=list)
    torn_tail: bool = False


def parse_manifest(data: bytes) -> ManifestContents:
    out = ManifestContents()
    *complete, tail = data.split(b"\n")
    out.torn_tail = bool(tail)
    for number, line in enumerate(complete, 1):
        out.lines += 1
        try:
            rec = json.loads(line)
            view = rec["view"]
            if not isinstance(view, int) or not isinstance(rec.get("files"), dict):
                raise ValueError
        except (ValueError, KeyError, TypeError):
            out.damaged.append(number)
            continue
        out.records[view] = rec
    return out


def read_manifest(folder: Path) -> ManifestContents:
    """The manifest in ``folder`` (empty if there is none)."""
    path = folder / MANIFEST_NAME
    try:
        return parse_manifest(path.read_bytes())
    except FileNotFoundError:
        return ManifestContents()
    except OSError as e:
        raise OutputError(f"{path}: cannot read ({e.strerror})") from None


class ManifestWriter:
    """Appends records to ``folder/manifest.jsonl``, each batch fsynced before it returns."""

    def __init__(self, folder: Path):
        self.path = folder / MANIFEST_NAME
        created = not self.path.exists()
        try:
            self._f = open(self.path, "ab")  # noqa: SIM115 - held open for the whole run
        except OSError as e:
            raise OutputError(f"{self.path}: cannot open for writing ({e.strerror})") from None
        try:
            fcntl.flock(self._f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self._f.close()
            raise SjenaError(f"{self.path}: another sjena batch is writing this output folder; "
                             "wait for it to finish or give this job another folder") from None
        if created:
            _fsync_dir(folder)

    def read(self) -> ManifestContents:
        """Read the manifest and cut off a torn last line (under the lock: no one else writes)."""
        data = self.path.read_bytes()
        contents = parse_manifest(data)
        if contents.torn_tail:
            os.ftruncate(self._f.fileno(), data.rfind(b"\n") + 1)
            os.fsync(self._f.fileno())
        return contents

    def append(self, records: list[dict]) -> None:
        if not records:
            return
        text = "".join(json.dumps(r, separators=(",", ":")) + "\n" for r in records)
        try:
            self._f.write(text.encode())
            self._f.flush()
            os.fsync(self._f.fileno())
        except OSError as e:
            raise OutputError(f"{self.path}: cannot append ({e.strerror})") from None

    def close(self) -> None:
        self._f.close()


def _fsync_dir(folder: Path) -> None:
    fd = os.open(folder, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)
