"""The bounded solve pool: solves run off the event loop, and overload is a 503.

No request may block the others or take the server down, so a solve never runs on
the event loop: it goes to a pool of ``workers`` (processes forked after the graphs
were loaded, or threads), and at most ``capacity`` (workers + queue) solves are in
flight; one more is refused at once (:class:`Overloaded`, answered 503) instead of
waiting without bound.  A solve that raises is a :class:`SolveFailed` (answered 500);
a worker process that dies breaks a process pool, which is then rebuilt.

Every stack honours its budget, but a solve that overran it anyway (a backend that
ignores its time limit) must not hold a worker for ever: past ``time_limit +``
:func:`overrun_grace` the request is answered :class:`Overran` (504) and, in a process
pool, the workers are stopped and the pool rebuilt, freeing every slot (solves running
beside it at that moment are answered 500, as for a worker that died).  A thread
cannot be stopped: a thread pool only answers 504, the thread running on until the
solve returns.

Processes, not threads, by default: a solve is Python and numpy code that holds the
GIL most of its time, so with threads the solves and the HTTP loop share one core;
processes use every core (measured in docs/service.md).
"""

from __future__ import annotations

import asyncio
import multiprocessing
import threading
import time
from concurrent.futures import Executor, ProcessPoolExecutor, ThreadPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.service import worker
from maneuver.problems.itinerary.service.missions import SolveJob


class Overloaded(Exception):
    """Every slot (running and queued) is taken."""


class SolveFailed(Exception):
    """The solve raised (a bug in a component, a worker that died)."""


class Overran(Exception):
    """The solve ran past its time limit and the grace after it."""


def overrun_grace(time_limit: float) -> float:
    """Seconds a solve may run past its limit before it is stopped: half the limit,
    at least 2 s (a solve returns its incumbent a little after its deadline)."""
    return max(2.0, 0.5 * time_limit)


def run_job(job: SolveJob) -> dict[str, Any]:
    """Run in a worker: the result and when the worker started and finished it
    (``time.monotonic``: one clock for every process of the machine)."""
    started = time.monotonic()
    result = worker.solve(job)
    return {"result": result, "started": started, "finished": time.monotonic()}


def _ignore_outcome(future: asyncio.Future) -> None:
    """Collect the outcome of a solve nobody waits for any more (its 504 was sent)."""
    if not future.cancelled():
        future.exception()


class SolvePool:
    """``workers`` solve workers of ``kind`` (``process`` or ``thread``) and a cap of
    ``capacity`` solves in flight.  :meth:`solve` is called on the event loop only,
    so the in-flight count needs no lock."""

    def __init__(self, kind: str, workers: int, capacity: int, graphs: dict[str, Graph],
                 stacks: tuple[str, ...]) -> None:
        if kind not in ("process", "thread"):
            raise ValueError(f"pool kind must be process or thread, not {kind!r}")
        self.kind = kind
        self.workers = workers
        self.capacity = max(capacity, workers)
        self.in_flight = 0
        self.served = 0
        self.failed = 0
        self.refused = 0
        self._lock = threading.Lock()
        self._initargs = (graphs, tuple(stacks))
        self._executor = self._new_executor()

    def _new_executor(self) -> Executor:
        if self.kind == "thread":
            executor: Executor = ThreadPoolExecutor(self.workers, thread_name_prefix="solve",
                                                    initializer=worker.start_worker,
                                                    initargs=self._initargs)
        else:
            # fork: the workers inherit the loaded graphs and warm shortest paths.
            executor = ProcessPoolExecutor(self.workers,
                                           mp_context=multiprocessing.get_context("fork"),
                                           initializer=worker.start_worker,
                                           initargs=self._initargs)
        barrier = threading.Barrier(self.workers) if self.kind == "thread" else None
        futures = [executor.submit(worker.ping, barrier) for _ in range(self.workers)]
        for future in futures:  # every worker started and its stacks assembled
            future.result()
        return executor

    async def solve(self, job: SolveJob) -> dict[str, Any]:
        """Solve ``job`` in the pool; Overloaded when full, SolveFailed when it raised."""
        if self.in_flight >= self.capacity:
            self.refused += 1
            raise Overloaded(f"{self.in_flight} solves in flight (the server's cap: "
                             f"{self.workers} workers + {self.capacity - self.workers} "
                             "queued); retry later")
        self.in_flight += 1
        loop = asyncio.get_running_loop()
        executor = self._executor
        future = loop.run_in_executor(executor, run_job, job)
        allowed = job.time_limit + overrun_grace(job.time_limit)
        try:
            answer = await asyncio.wait_for(asyncio.shield(future), timeout=allowed)
        except TimeoutError:
            self.failed += 1
            future.add_done_callback(_ignore_outcome)
            if self.kind == "process":
                self._stop_workers(executor)
                self._rebuild(executor)
            raise Overran(f"the solve ran {allowed:g} s, past its time limit of "
                          f"{job.time_limit:g} s; its worker was stopped") from None
        except BrokenProcessPool as exc:
            self.failed += 1
            self._rebuild(executor)
            raise SolveFailed(f"a solve worker died ({exc}); the pool was restarted") \
                from exc
        except Exception as exc:
            self.failed += 1
            raise SolveFailed(f"{type(exc).__name__}: {exc}") from exc
        finally:
            self.in_flight -= 1
        self.served += 1
        return answer

    @staticmethod
    def _stop_workers(executor: Executor) -> None:
        """Terminate the processes of a process pool (the standard library offers no
        public way to stop one running task)."""
        for process in list(getattr(executor, "_processes", {}).values()):
            process.terminate()

    def _rebuild(self, broken: Executor) -> None:
        with self._lock:
            if self._executor is broken:
                broken.shutdown(wait=False, cancel_futures=True)
                self._executor = self._new_executor()

    def stats(self) -> dict[str, Any]:
        """Counters for ``/healthz``."""
        return {"pool": self.kind, "workers": self.workers, "capacity": self.capacity,
                "in_flight": self.in_flight, "served": self.served, "failed": self.failed,
                "refused": self.refused}

    def close(self) -> None:
        """Stop the workers: queued solves are cancelled, running ones (bounded by
        their time limit) finish, then every worker exits."""
        self._executor.shutdown(wait=True, cancel_futures=True)
