"""Two Ctrl-Cs: the run stops at once, and the count it prints is the manifest's."""

import os
import signal
import subprocess
import sys
import textwrap
import time

from .support import VIEWS, alive, batch_cmd, records, wait_for, worker_pids, write_job

#: The driver, with a second Ctrl-C arriving the moment the third record is fsynced: where the
#: signal handler raised, that exception fell between the record's append and its count.
DOUBLE_SIGINT_AFTER_APPEND = textwrap.dedent("""
    import os, signal, sys
    from sjena.batch import manifest
    from sjena.cli.main import main

    append = manifest.ManifestWriter.append
    calls = []

    def append_then_two_sigints(self, records):
        append(self, records)
        calls.append(len(records))
        if len(calls) == 3:
            os.kill(os.getpid(), signal.SIGINT)
            os.kill(os.getpid(), signal.SIGINT)

    manifest.ManifestWriter.append = append_then_two_sigints
    if __name__ == "__main__":
        sys.exit(main(sys.argv[1:]))
""")


def _last_line(err: str, done: int) -> None:
    last = err.strip().splitlines()[-1]
    assert last == (f"sjena: interrupted: {done} of {VIEWS} views done ({done} in this run); "
                    "run the same command again to resume"), err
    assert "Traceback" not in err


def test_a_second_sigint_right_after_an_append_is_counted(tmp_path):
    job = write_job(tmp_path)
    res = subprocess.run([sys.executable, "-c", DOUBLE_SIGINT_AFTER_APPEND, "batch", str(job),
                          "-j", "2", "--progress", "log"], capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 130, res.stderr
    done = len({r["view"] for r in records(tmp_path / "out")})
    assert done >= 3
    _last_line(res.stderr, done)
    assert "again: stopping now" in res.stderr


def test_two_ctrl_c_stop_at_once_and_report_the_manifest_count(tmp_path):
    job = write_job(tmp_path)
    folder = tmp_path / "out"
    proc = subprocess.Popen(batch_cmd(job, "-j", 2), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        wait_for(lambda: len(records(folder)) >= 5, what="5 views")
        pids = worker_pids(proc.pid)
        os.killpg(proc.pid, signal.SIGINT)
        time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        proc.kill()
    assert proc.returncode == 130, err
    done = len({r["view"] for r in records(folder)})
    assert done < VIEWS
    _last_line(err, done)
    assert not any(alive(p) for p in pids)
