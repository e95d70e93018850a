"""The ``dask`` executor: the same batches on a Dask cluster (``maneuver[dist]``).

By default it starts a ``distributed.LocalCluster`` of ``workers`` processes of one
thread each for the batch and shuts it down when the batch ends, however it ends
(exhausted, an error, ``KeyboardInterrupt``, the caller closing the generator);
with ``address`` it connects to a running scheduler (``tcp://host:8786``) and
leaves that cluster running.  The address is checked when the options are
(``scheme://host:port`` or ``host:port``), and a scheduler that does not answer
within ``timeout`` seconds (default 10) is a one-line error, not a long wait.
``with DaskExecutor(...) as executor:`` keeps one cluster (or connection) for every
batch run inside the block.

Jobs are submitted with ``pure=False`` (two equal jobs are two solves, never one
cached result), a window of them at a time, and come back as they finish
(``as_completed``), so the caller saves each output at once, as with ``local``.
A job that raises is retried ``retries`` times.  A worker that dies loses only
its job: the local cluster's scheduler holds each worker to one task at a time
(``worker-saturation`` 1.0) and allows one death per task
(``allowed-failures`` 1), so the job is retried once on another worker and a job
that kills its worker twice raises :class:`~maneuver.executors.JobLostError`.
Outputs of other jobs that were still in the dead worker's memory, not yet
collected, are recomputed by Dask (not counted as failures; jobs are pure functions
of their inputs, so the outputs are the same).  A
real scheduler applies its own ``distributed.scheduler.allowed-failures``
(Dask's default: 3).

No thesis section: infrastructure.
"""

from __future__ import annotations

import gc
import re
import sys
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any, TypeVar

from maneuver.errors import ConfigError
from maneuver.executors import JobLostError, outputs_in_order, worker_count
from maneuver.progress import Progress

JobT = TypeVar("JobT")
OutT = TypeVar("OutT")

#: Scheduler settings of the LocalCluster this executor starts (see the module doc).
LOCAL_SCHEDULER_CONFIG = {
    "distributed.scheduler.allowed-failures": 1,
    "distributed.scheduler.worker-saturation": 1.0,
}
#: ``scheme://host:port`` or ``host:port``; the host a name, an IPv4 address or an
#: IPv6 one in brackets (``tcp://[::1]:8786``).
_ADDRESS = re.compile(r"(?:[a-z][a-z0-9+.-]*://)?(?:\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+)"
                      r":(?P<port>[0-9]{1,5})")


def check_address(address: str) -> None:
    """Refuse a scheduler address Dask could not connect to (ValueError)."""
    match = _ADDRESS.fullmatch(address)
    if match is None or not 0 < int(match["port"]) < 65536:
        raise ValueError("address must be scheme://host:port or host:port with a port "
                         f"of 1-65535, e.g. tcp://sched:8786, got {address!r}")


@dataclass(frozen=True)
class DaskExecutorConfig:
    """``address``: a scheduler to connect to (empty: start a LocalCluster);
    ``workers``: processes of that LocalCluster (0 = one per CPU; ignored with an
    address; capped like ``local``); ``retries``: reruns of a job that raised;
    ``max_pending``: jobs submitted at once (0 = four per worker thread);
    ``timeout``: seconds to wait for the scheduler at ``address`` to answer."""

    address: str = ""
    workers: int = 0
    retries: int = 1
    progress: bool = True
    max_pending: int = 0
    timeout: float = 10.0

    def __post_init__(self) -> None:
        for name in ("workers", "retries", "max_pending"):
            value = getattr(self, name)
            if value < 0:
                raise ValueError(f"{name} must be >= 0, got {value}")
        if not 0 < self.timeout < float("inf"):
            raise ValueError(f"timeout must be a positive number of seconds, got "
                             f"{self.timeout}")
        if self.address:
            check_address(self.address)


def _ignore_unraisable(_unraisable: Any) -> None:
    """Drop an exception raised in a ``__del__`` (see :func:`_connect`)."""


def _connect(client_class: Any, config: DaskExecutorConfig) -> Any:
    """A client of the scheduler at ``config.address``, or a one-line ConfigError.

    Any failure is the address's fault from the user's side: nothing listens there
    (OSError), nothing answers in time (TimeoutError), or something else does (an
    HTTP server's bytes read as a Dask frame header ask for exabytes: MemoryError).
    The half-made ``Client`` then fails once more when it is collected (its
    ``__del__`` waits for a close that cannot happen); that second report is
    dropped, so the error stays one line."""
    hook = sys.unraisablehook
    sys.unraisablehook = _ignore_unraisable
    try:
        try:
            return client_class(config.address, set_as_default=False,
                                timeout=config.timeout)
        except Exception as exc:  # every failure is the address's, reported alike
            reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:200]
            if isinstance(exc, MemoryError):
                reason = "something other than a Dask scheduler answers there"
            kind = type(exc).__name__
        gc.collect()  # the half-made client goes now, its report dropped
    finally:
        sys.unraisablehook = hook
    raise ConfigError(f"cannot reach the Dask scheduler within {config.timeout:g} s "
                      f"(executor option timeout): {kind}: {reason}",
                      source="executor 'dask'", field="executor.address",
                      value=config.address)


class _Session:
    """A client, and the LocalCluster behind it when this executor started one."""

    def __init__(self, client: Any, cluster: Any = None) -> None:
        self.client = client
        self.cluster = cluster

    @classmethod
    def open(cls, config: DaskExecutorConfig, workers: int) -> _Session:
        import dask
        from distributed import Client, LocalCluster

        if config.address:
            return cls(_connect(Client, config))
        with dask.config.set(LOCAL_SCHEDULER_CONFIG):
            # ":0": any free port for the scheduler's HTTP routes, never a clash on 8787
            cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                   dashboard_address=":0")
        try:
            return cls(Client(cluster, set_as_default=False), cluster)
        except BaseException:
            cluster.close()
            raise

    def slots(self) -> int:
        """Worker threads of the cluster (at least 1)."""
        return max(1, sum(self.client.nthreads().values()))

    def close(self) -> None:
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()


class DaskExecutor:
    """Runs jobs on a Dask cluster: a LocalCluster it starts, or ``address``."""

    def __init__(self, config: DaskExecutorConfig | None = None) -> None:
        self.config = config or DaskExecutorConfig()
        self._session: _Session | None = None
        #: processes of the LocalCluster (an address keeps its cluster's own workers)
        self.workers = 0 if self.config.address else worker_count(self.config.workers,
                                                                  executor="dask")

    def __enter__(self) -> DaskExecutor:
        if self._session is None:
            self._session = _Session.open(self.config, self.workers)
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def close(self) -> None:
        """Shut down the cluster (or connection) kept by ``with``; idempotent."""
        session, self._session = self._session, None
        if session is not None:
            session.close()

    @property
    def address(self) -> str | None:
        """The scheduler's address while a ``with`` block holds a cluster."""
        return None if self._session is None else self._session.client.scheduler.address

    def imap_unordered(self, fn: Callable[[JobT], OutT], jobs: Iterable[JobT], *,
                       label: str = "") -> Iterator[tuple[int, OutT]]:
        """Yield ``(job index, output)`` as jobs finish."""
        job_list = list(jobs)
        progress = Progress(len(job_list), label, enabled=self.config.progress)
        session = None
        try:
            if not job_list:
                return
            session = self._session or _Session.open(self.config, self.workers)
            for index, output in self._run(session, fn, job_list):
                progress.advance()
                yield index, output
        finally:
            if session is not None and session is not self._session:
                session.close()
            progress.close()

    def _run(self, session: _Session, fn: Callable[[Any], Any],
             job_list: list[Any]) -> Iterator[tuple[int, Any]]:
        from distributed import KilledWorker, as_completed

        client = session.client
        window = self.config.max_pending or 4 * session.slots()
        pending: dict[Any, int] = {}

        def submit(index: int) -> Any:
            future = client.submit(fn, job_list[index], pure=False,
                                   retries=self.config.retries)
            pending[future] = index
            return future

        next_job = min(window, len(job_list))
        completed = as_completed([submit(index) for index in range(next_job)],
                                 loop=client.loop)
        try:
            for future in completed:
                index = pending.pop(future)
                try:
                    output = future.result()
                except KilledWorker as exc:
                    raise JobLostError(
                        f"job {index} of {len(job_list)} killed its Dask worker on every "
                        "attempt (a crash, os._exit or the out-of-memory killer)") from exc
                future.release()
                if next_job < len(job_list):
                    completed.add(submit(next_job))
                    next_job += 1
                yield index, output
        finally:
            completed.clear()
            if pending:
                client.cancel(list(pending))

    def map(self, fn: Callable[[JobT], OutT], jobs: Iterable[JobT], *,
            label: str = "") -> list[OutT]:
        """Outputs in job order."""
        return outputs_in_order(self, fn, jobs, label=label)
