"""The default executor: independent jobs on local processes, with a progress line.

Jobs are plain picklable functions of their inputs, so the same batch runs on
:class:`LocalExecutor` or on a Dask cluster without changing callers.  Results
arrive as jobs finish (``imap_unordered``): a caller that saves each one at once
keeps everything done so far if the batch is interrupted.

A worker process that dies (a crash, ``os._exit``, the out-of-memory killer)
breaks the whole ``ProcessPoolExecutor``: every job in flight in it fails with
``BrokenProcessPool``, though only one caused it.  Those jobs, and only those, are
retried once, each in a fresh pool of its own (``workers`` of them at a time), so
the retry tells the culprit apart: a job that breaks its own pool as well raises
:class:`~maneuver.executors.JobLostError`, once the other retries are done.  The
batch then goes on in a fresh shared pool.  Outputs finished before a break are
kept.  With one worker, jobs run in this process, unprotected.

Workers die with their caller.  A forked worker otherwise outlives it: it waits on
a job queue that its siblings keep open, forever.  Each worker asks Linux to kill
it when its parent dies (``prctl(PR_SET_PDEATHSIG)``) and, on every platform,
runs a watchdog thread that exits once its parent has changed (the caller died,
even by SIGKILL).  SIGTERM to the caller, while a batch runs in its main thread
with Python's default SIGTERM action, terminates the workers at once and exits
with code 143 (128 + SIGTERM) rather than waiting for the jobs in flight.

No thesis section: infrastructure.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, TypeVar

from maneuver.executors import JobLostError, outputs_in_order, worker_count
from maneuver.progress import Progress

JobT = TypeVar("JobT")
OutT = TypeVar("OutT")

_PR_SET_PDEATHSIG = 1
#: Seconds between two looks of a worker's watchdog at its parent.
WATCHDOG_SECONDS = 0.5


def _watch_parent(parent: int) -> None:
    """A worker's watchdog: exit at once when the parent process has changed."""
    while os.getppid() == parent:
        time.sleep(WATCHDOG_SECONDS)
    os._exit(1)


def _die_with_caller(caller: int) -> None:
    """Make this worker die with ``caller``, even if the caller is killed by SIGKILL."""
    if sys.platform.startswith("linux"):
        # no prctl (another libc): the watchdog still applies
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGKILL,
                                                    0, 0, 0)
    parent = os.getppid()  # read after prctl: a death in between is seen here
    forked = multiprocessing.get_start_method(allow_none=True) != "forkserver"
    if forked and parent != caller:
        os._exit(1)  # the caller died before this worker started
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True,
                     name="maneuver-parent-watchdog").start()


def worker_start(caller: int | None = None) -> None:
    """Run first in every worker process (forked from the caller, whose process id
    is ``caller``: the worker dies with it, see the module doc).

    A process forked after torch has run a parallel operation inherits an OpenMP
    thread pool it cannot use: its first parallel torch call waits forever (a learned
    child order loaded by the caller for an option check was enough).  Jobs are one
    per process, so a worker uses one torch thread; parallelism comes from the workers.
    """
    if caller is not None:
        _die_with_caller(caller)
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(1)


@contextlib.contextmanager
def _sigterm_stops(terminate: Callable[[], None]) -> Iterator[None]:
    """While the block runs, SIGTERM calls ``terminate`` then exits (code 143).

    Only in the main thread (the only one that may set handlers) and only over
    Python's default action: a handler the program installed itself is kept."""
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL):
        yield
        return

    def stop(signum: int, _frame: object) -> None:
        terminate()
        raise SystemExit(128 + signum)

    signal.signal(signal.SIGTERM, stop)
    try:
        yield
    finally:
        with contextlib.suppress(ValueError):  # closed from another thread: left set
            signal.signal(signal.SIGTERM, signal.SIG_DFL)


@dataclass(frozen=True)
class LocalExecutorConfig:
    """``workers``: processes to use (0 = one per CPU; 1 = run in this process);
    ``max_pending``: jobs handed to the pool at once (0 = four per worker).  Above
    :data:`~maneuver.executors.WORKERS_PER_CPU` per usable CPU, ``workers`` is capped
    (one warning line)."""

    workers: int = 0
    progress: bool = True
    max_pending: int = 0

    def __post_init__(self) -> None:
        if self.workers < 0:
            raise ValueError(f"workers must be >= 0, got {self.workers}")
        if self.max_pending < 0:
            raise ValueError(f"max_pending must be >= 0, got {self.max_pending}")


def _broke(future: Future[Any]) -> bool:
    """True when ``future`` failed because its pool broke (not by its job's error)."""
    return (future.done() and not future.cancelled()
            and isinstance(future.exception(), BrokenProcessPool))


class LocalExecutor:
    """Runs jobs on a local process pool (or inline with one worker)."""

    def __init__(self, config: LocalExecutorConfig | None = None) -> None:
        self.config = config or LocalExecutorConfig()
        self._workers = worker_count(self.config.workers, executor="local")

    @property
    def workers(self) -> int:
        """Number of worker processes this executor uses."""
        return self._workers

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
            for index, output in _PoolRun(fn, job_list, self.workers,
                                          self.config.max_pending).outputs():
                progress.advance()
                yield index, output
        finally:
            progress.close()

    def map(self, fn: Callable[[JobT], OutT], jobs: Iterable[JobT], *,
            label: str = "") -> list[OutT]:
        """Outputs in job order."""
        return outputs_in_order(self, fn, jobs, label=label)


class _PoolRun:
    """One batch on a process pool: a window of jobs in flight, recovery after a break."""

    def __init__(self, fn: Callable[[Any], Any], job_list: list[Any], workers: int,
                 max_pending: int) -> None:
        self.fn = fn
        self.job_list = job_list
        self.workers = workers
        self.window = max_pending or 4 * workers
        self.queue: deque[int] = deque(range(len(job_list)))
        self.pending: dict[Future[Any], int] = {}
        self.pool: ProcessPoolExecutor | None = None
        self.live_pools: set[ProcessPoolExecutor] = set()  # every pool not shut down
        self.empty_breaks = 0  # breaks in a row with no job in flight

    def new_pool(self, workers: int) -> ProcessPoolExecutor:
        """A pool whose workers die with this process (see :func:`worker_start`)."""
        pool = ProcessPoolExecutor(max_workers=workers, initializer=worker_start,
                                   initargs=(os.getpid(),))
        self.live_pools.add(pool)
        return pool

    def close_pool(self, pool: ProcessPoolExecutor) -> None:
        self.live_pools.discard(pool)
        pool.shutdown(wait=True, cancel_futures=True)

    def terminate(self) -> None:
        """Stop every worker now (SIGTERM, Ctrl-C): the jobs in flight are lost,
        nothing waits for them to finish."""
        for pool in list(self.live_pools):
            processes = getattr(pool, "_processes", None) or {}
            for process in list(processes.values()):
                with contextlib.suppress(OSError, ValueError):
                    process.terminate()

    def outputs(self) -> Iterator[tuple[int, Any]]:
        """``(index, output)`` as jobs finish; every pool is shut down however this ends."""
        with _sigterm_stops(self.terminate):
            try:
                yield from self._outputs()
            except (KeyboardInterrupt, SystemExit):
                self.terminate()
                raise
            finally:
                self._shutdown()

    def _outputs(self) -> Iterator[tuple[int, Any]]:
        while self.queue or self.pending:
            if self.pool is None:
                self.pool = self.new_pool(self.workers)
            if self._fill():
                finished, _ = wait(self.pending, return_when=FIRST_COMPLETED)
                if not any(_broke(future) for future in finished):
                    for future in finished:
                        index = self.pending.pop(future)
                        yield index, future.result()
                    continue
            yield from self._recover()

    def _fill(self) -> bool:
        """Hand queued jobs to the pool up to the window; False if the pool broke."""
        assert self.pool is not None
        while self.queue and len(self.pending) < self.window:
            index = self.queue.popleft()
            try:
                future = self.pool.submit(self.fn, self.job_list[index])
            except BrokenProcessPool:
                self.queue.appendleft(index)  # never in flight
                return False
            self.pending[future] = index
        return True

    def _recover(self) -> Iterator[tuple[int, Any]]:
        """After a break: keep what finished, retry once, in isolation, what was in flight."""
        self._shutdown()
        finished, in_flight = [], []
        for future, index in sorted(self.pending.items(), key=lambda item: item[1]):
            if future.cancelled():
                self.queue.appendleft(index)  # never started
            elif _broke(future):
                in_flight.append(index)
            else:
                finished.append((index, future))
        self.pending.clear()
        self.empty_breaks = 0 if in_flight or finished else self.empty_breaks + 1
        if self.empty_breaks > 2:
            raise JobLostError("the process pool broke three times before running any job")
        for index, future in finished:
            yield index, future.result()  # a job's own error propagates as before
        yield from self._isolated(in_flight)

    def _isolated(self, indices: list[int]) -> Iterator[tuple[int, Any]]:
        """Run each job in a pool of its own (``workers`` at a time): a job whose pool
        breaks is the one that kills its process, and is lost."""
        queue = deque(indices)
        running: dict[Future[Any], tuple[int, ProcessPoolExecutor]] = {}
        lost: list[int] = []
        try:
            while queue or running:
                while queue and len(running) < self.workers:
                    index = queue.popleft()
                    pool = self.new_pool(1)
                    running[pool.submit(self.fn, self.job_list[index])] = (index, pool)
                finished, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in sorted(finished, key=lambda f: running[f][0]):
                    index, pool = running.pop(future)
                    self.close_pool(pool)
                    if _broke(future):
                        lost.append(index)
                    else:
                        yield index, future.result()
        finally:
            for future, (_, pool) in running.items():
                future.cancel()
                self.close_pool(pool)
        if lost:
            raise JobLostError(
                f"job(s) {', '.join(map(str, sorted(lost)))} of {len(self.job_list)} killed "
                "their worker process twice (a crash, os._exit or the out-of-memory "
                "killer): in flight when a pool broke, then alone in a fresh one")

    def _shutdown(self) -> None:
        if self.pool is None:
            return
        for future in self.pending:
            future.cancel()
        self.close_pool(self.pool)
        self.pool = None
