"""The local executor: order, pool, dying workers, interruption, progress."""

from __future__ import annotations

import io
import multiprocessing
import os
import time
from pathlib import Path

import pytest

from maneuver.executors import JobLostError
from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig
from maneuver.progress import Progress
from maneuver.testing import check_interrupted_batch_keeps_rows


def square(x: int) -> int:
    return x * x


@pytest.mark.parametrize("workers", [1, 2])
def test_map_keeps_job_order(workers):
    executor = LocalExecutor(LocalExecutorConfig(workers=workers, progress=False))
    assert executor.map(square, range(20)) == [x * x for x in range(20)]


def test_imap_unordered_yields_every_index_once():
    executor = LocalExecutor(LocalExecutorConfig(workers=2, progress=False))
    seen = dict(executor.imap_unordered(square, [3, 1, 4, 1, 5]))
    assert seen == {0: 9, 1: 1, 2: 16, 3: 1, 4: 25}


def test_stopping_early_keeps_what_was_done():
    executor = LocalExecutor(LocalExecutorConfig(workers=2, progress=False))
    done = []
    for index, output in executor.imap_unordered(square, range(100)):
        done.append((index, output))
        if len(done) == 5:
            break
    assert len(done) == 5 and all(out == i * i for i, out in done)


def test_bad_worker_count_is_refused():
    with pytest.raises(ValueError):
        LocalExecutorConfig(workers=-1)


def test_progress_prints_counts_to_a_log():
    stream = io.StringIO()
    progress = Progress(4, "gen", stream=stream)
    for _ in range(4):
        progress.advance()
    progress.close()
    lines = stream.getvalue().splitlines()
    assert lines[-1].startswith("gen: 4/4")
    assert len(lines) <= 5


# -- worker processes that die -------------------------------------------------------------

def die_once(job: tuple[int, str]) -> int:
    """Job 3 kills its process on its first attempt (a marker file says it was tried)."""
    number, marker = job
    if number == 3 and not os.path.exists(marker):
        Path(marker).touch()
        os._exit(1)
    return number * number


def always_die(number: int) -> int:
    if number == 3:
        os._exit(1)
    return number


def test_a_dying_worker_loses_only_its_jobs_which_are_retried(tmp_path):
    executor = LocalExecutor(LocalExecutorConfig(workers=2, progress=False))
    marker = str(tmp_path / "tried")
    assert executor.map(die_once, [(i, marker) for i in range(12)]) == [i * i for i in range(12)]
    assert os.path.exists(marker)
    assert multiprocessing.active_children() == []


def test_a_job_that_kills_its_worker_twice_is_named(tmp_path):
    executor = LocalExecutor(LocalExecutorConfig(workers=2, progress=False))
    done = {}
    with pytest.raises(JobLostError, match=r"job\(s\) 3 of 10 killed their worker process"):
        for index, output in executor.imap_unordered(always_die, range(10)):
            done[index] = output
    assert all(done[i] == i for i in done) and 3 not in done
    assert multiprocessing.active_children() == []


def slow_square(x: int) -> int:
    time.sleep(0.05)
    return x * x


def test_closing_the_generator_stops_every_worker():
    executor = LocalExecutor(LocalExecutorConfig(workers=2, progress=False))
    outputs = executor.imap_unordered(slow_square, range(40))
    first = [next(outputs), next(outputs)]
    outputs.close()
    assert all(out == i * i for i, out in first)
    assert multiprocessing.active_children() == []


def test_an_interrupted_batch_keeps_its_finished_rows(tmp_path):
    executor = LocalExecutor(LocalExecutorConfig(workers=2, progress=False))
    assert check_interrupted_batch_keeps_rows(executor, tmp_path / "out.csv") == 2
    assert multiprocessing.active_children() == []
