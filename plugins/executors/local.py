"""The default executor: independent jobs on local processes, with a progress line.

Jobs are plain picklable functions of their inputs, so the same batch runs on
:class:`LocalExecutor` or on a Dask cluster without changing callers.  Results
arrive as jobs finish (``imap_unordered``): a caller that saves each one at once
keeps everything done so far if the batch is interrupted.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, TypeVar

from maneuver.progress import Progress

JobT = TypeVar("JobT")
OutT = TypeVar("OutT")


@dataclass(frozen=True)
class LocalExecutorConfig:
    """``workers``: processes to use (0 = one per CPU; 1 = run in this process)."""

    workers: int = 0
    progress: bool = True
    max_pending: int = 0

    def __post_init__(self) -> None:
        if self.workers < 0:
            raise ValueError(f"workers must be >= 0, got {self.workers}")


class LocalExecutor:
    """Runs jobs on a local process pool (or inline with one worker)."""

    def __init__(self, config: LocalExecutorConfig | None = None) -> None:
        self.config = config or LocalExecutorConfig()

    @property
    def workers(self) -> int:
        """Number of worker processes this executor uses."""
        return self.config.workers or os.cpu_count() or 1

    def imap_unordered(self, fn: Callable[[JobT], OutT], jobs: Iterable[JobT], *,
                       label: str = "") -> Iterator[tuple[int, OutT]]:
        """Yield ``(job index, output)`` as jobs finish."""
        job_list = list(jobs)
        progress = Progress(len(job_list), label, enabled=self.config.progress)
        try:
            if self.workers == 1 or len(job_list) <= 1:
                for index, job in enumerate(job_list):
                    output = fn(job)
                    progress.advance()
                    yield index, output
                return
            yield from self._pool(fn, job_list, progress)
        finally:
            progress.close()

    def _pool(self, fn: Callable[[JobT], OutT], job_list: list[JobT],
              progress: Progress) -> Iterator[tuple[int, OutT]]:
        window = self.config.max_pending or 4 * self.workers
        pool = ProcessPoolExecutor(max_workers=self.workers)
        pending: dict[Future[Any], int] = {}
        next_job = 0
        try:
            while next_job < len(job_list) or pending:
                while next_job < len(job_list) and len(pending) < window:
                    pending[pool.submit(fn, job_list[next_job])] = next_job
                    next_job += 1
                finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                for future in finished:
                    index = pending.pop(future)
                    output = future.result()
                    progress.advance()
                    yield index, output
        finally:
            for future in pending:
                future.cancel()
            pool.shutdown(wait=True, cancel_futures=True)

    def map(self, fn: Callable[[JobT], OutT], jobs: Iterable[JobT], *,
            label: str = "") -> list[OutT]:
        """Outputs in job order."""
        job_list = list(jobs)
        outputs: list[Any] = [None] * len(job_list)
        for index, output in self.imap_unordered(fn, job_list, label=label):
            outputs[index] = output
        return outputs
