"""Temporary files of killed writes: the next write into that folder removes those whose writer
is gone (its process id is in the name), and never a live writer's."""

import os
import signal
import subprocess
import sys
import textwrap
import time

from sjena.render import output
from sjena.render.output import (
    STRAY_MAX_AGE_S,
    temporary_name,
    write_atomic,
)

from .support import wait_for


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _name_of(pid: int, name: str = "000012.npy", host: str | None = None) -> str:
    """The temporary name that process ``pid`` (of host tag ``host``, default this one's) would
    write ``name`` under: temporary_name's own, with its process id swapped."""
    mine = temporary_name(name)
    head, tag_pid, rest = mine.rsplit("-", 2)
    tag = head.rsplit("-", 1)[-1]
    return f"{head[:-len(tag)]}{host or tag}-{pid}-{rest}"


def test_temporary_names_say_whose_they_are():
    name = temporary_name("000012.npy")
    assert name.startswith(".000012.npy.sjena-") and name.endswith(".tmp")
    assert f"-{os.getpid()}-" in name
    assert len(os.fsencode(temporary_name("é" * 127 + ".png"))) <= 255  # NAME_MAX


def test_the_next_write_removes_a_killed_writers_file_and_no_live_one(tmp_path):
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
    try:
        dead = tmp_path / _name_of(_dead_pid())
        dead.write_bytes(b"\0" * 1_000_000)  # a .npy cut short by SIGKILL
        live = tmp_path / _name_of(sleeper.pid)  # a writer still at it
        live.write_bytes(b"half")
        mine = tmp_path / _name_of(os.getpid(), "other.png")  # this process's own
        mine.write_bytes(b"x")
        remote = tmp_path / _name_of(_dead_pid(), host="0123abcd")  # another host's
        remote.write_bytes(b"fresh")
        stale = tmp_path / _name_of(sleeper.pid, "old.png", host="0123abcd")
        stale.write_bytes(b"abandoned")
        old = time.time() - STRAY_MAX_AGE_S - 60
        os.utime(stale, (old, old))
        others = [tmp_path / ".keep.tmp", tmp_path / "notes.txt",
                  tmp_path / ".000013.npy.k3j_x9a2.tmp"]  # not write_atomic's
        for p in others:
            p.write_bytes(b"theirs")
        link = tmp_path / _name_of(_dead_pid(), "linked.png")
        link.symlink_to(tmp_path / "notes.txt")

        write_atomic(tmp_path / "000012.npy", b"the real file")
        assert (tmp_path / "000012.npy").read_bytes() == b"the real file"
        assert not dead.exists() and not stale.exists()
        assert live.read_bytes() == b"half" and mine.exists() and remote.exists()
        assert all(p.read_bytes() == b"theirs" for p in others)
        assert link.is_symlink()  # not a regular file: not ours to remove
    finally:
        sleeper.kill()
        sleeper.wait()


def test_a_folder_is_swept_once_per_process(tmp_path, monkeypatch):
    swept = []
    monkeypatch.setattr(output, "remove_stray_temporaries", lambda f: swept.append(f) or 0)
    for k in range(3):
        write_atomic(tmp_path / f"{k}.png", b"x")
    assert swept == [tmp_path]


KILLED_WRITER = textwrap.dedent("""
    import sys
    from pathlib import Path
    from sjena.render.output import write_atomic
    folder = Path(sys.argv[1])
    data = bytes(64 << 20)
    k = 0
    while True:
        write_atomic(folder / f"{k % 3:06d}.npy", data)
        k += 1
""")


def _temporaries(folder):
    return [p for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_sigkill_during_a_large_write_leaves_nothing_after_the_next_write(tmp_path):
    """64 MB writes in a loop, killed mid-write (stopped first, to be sure it is mid-write):
    its temporary file is left, and the next write into the folder removes it."""
    proc = subprocess.Popen([sys.executable, "-c", KILLED_WRITER, str(tmp_path)])
    try:
        wait_for(lambda: (tmp_path / "000001.npy").exists(), timeout=300, what="two writes")
        for _ in range(1000):
            if _temporaries(tmp_path):
                os.kill(proc.pid, signal.SIGSTOP)
                if _temporaries(tmp_path):
                    break
                os.kill(proc.pid, signal.SIGCONT)
            time.sleep(0.005)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        proc.kill()
    left = _temporaries(tmp_path)
    assert len(left) == 1 and f"-{proc.pid}-" in left[0].name
    write_atomic(tmp_path / "next.npy", b"next")
    assert not _temporaries(tmp_path)
    assert {p.name for p in tmp_path.iterdir()} <= {"000000.npy", "000001.npy", "000002.npy",
                                                    "next.npy"}
