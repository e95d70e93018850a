"""The local executor's worker processes: capped in number, and gone with their caller.

The lifetime tests run a real batch command (``maneuver bench dtnu --generate`` on
two workers) in a subprocess, wait until its workers have finished a first job,
kill the command and poll ``/proc`` until every process it had started is gone.
The deadline is a generous functional bound (forked workers used to wait forever
on a queue their siblings keep open), not a timing measurement.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from maneuver.executors import WORKERS_PER_CPU, usable_cpus, worker_count
from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig

DEADLINE_SECONDS = 30.0


def test_a_worker_count_above_the_machine_is_capped_with_one_line(capsys):
    cap = WORKERS_PER_CPU * usable_cpus()
    executor = LocalExecutor(LocalExecutorConfig(workers=100_000, progress=False))
    assert executor.workers == cap
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1 and "workers=100000" in lines[0] and f"using {cap}" in lines[0]


def test_a_worker_count_the_machine_can_run_is_kept_silently(capsys):
    assert worker_count(2, executor="local") == 2
    assert worker_count(0, executor="local") == usable_cpus()
    assert capsys.readouterr().err == ""


def _children(pid: int) -> set[int]:
    """Process ids whose parent is ``pid`` (Linux ``/proc``)."""
    found = set()
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rpartition(")")[2].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                found.add(int(entry.name))
    return found


def _alive(pid: int) -> bool:
    """True while ``pid`` runs (a zombie, dead but not yet reaped, counts as gone)."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
    except OSError:
        return False
    return state != "Z"


def _wait_for(condition, what: str) -> None:
    deadline = time.monotonic() + DEADLINE_SECONDS
    while not condition():
        if time.monotonic() > deadline:
            pytest.fail(f"not within {DEADLINE_SECONDS} s: {what}")
        time.sleep(0.05)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc (Linux)")
@pytest.mark.parametrize("signum", [signal.SIGKILL, signal.SIGTERM])
def test_workers_die_with_the_batch_command(tmp_path, signum):
    out = tmp_path / "bench"
    command = [sys.executable, "-m", "maneuver.cli.main", "bench", "dtnu", "--generate",
               "--benchmarks", "B3", "--sample", "400", "--time-limit", "30",
               "--workers", "2", "--out", str(out)]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    batch = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             env=env)
    try:
        csv = out / "dtnu.csv"

        def working() -> bool:
            assert batch.poll() is None, "the batch ended before it could be killed"
            return (len(_children(batch.pid)) >= 2 and csv.exists()
                    and len(csv.read_text().splitlines()) >= 2)

        _wait_for(working, "two workers and a first row")
        children = _children(batch.pid)
        batch.send_signal(signum)
        code = batch.wait(timeout=DEADLINE_SECONDS)
        _wait_for(lambda: not any(_alive(pid) for pid in children),
                  f"the workers {sorted(children)} to exit")
    finally:
        if batch.poll() is None:
            batch.kill()
            batch.wait()
    if signum == signal.SIGTERM:
        assert code == 128 + signal.SIGTERM  # stopped its pool and exited, not just died
