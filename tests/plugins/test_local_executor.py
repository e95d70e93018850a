"""The local executor: order, pool, interruption, progress."""

from __future__ import annotations

import io

import pytest

from maneuver.plugins.executors.local import LocalExecutor, LocalExecutorConfig
from maneuver.progress import Progress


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
