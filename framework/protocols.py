"""Interfaces of components, as ``typing.Protocol`` (structural: plugins need not inherit)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol, TypeVar, runtime_checkable

from maneuver.budget import Deadline
from maneuver.result import Result

JobT = TypeVar("JobT")
OutT = TypeVar("OutT")


@runtime_checkable
class SolveContextLike(Protocol):
    """What a solver receives besides the instance."""

    deadline: Deadline

    def report_incumbent(self, objective: float, source: str) -> None: ...


@runtime_checkable
class Solver(Protocol):
    """A solver or engine: one instance in, one :class:`~maneuver.result.Result` out."""

    def solve(self, instance: Any, context: SolveContextLike) -> Result: ...


@runtime_checkable
class Executor(Protocol):
    """Runs a batch of independent, picklable jobs (``fn(job)``).

    ``imap_unordered`` yields ``(index, output)`` as jobs finish, so a caller can save
    each result at once and lose nothing on interruption; ``map`` returns outputs in
    job order.  A distributed executor (Dask) implements the same two methods.
    """

    def imap_unordered(self, fn: Callable[[JobT], OutT], jobs: Iterable[JobT], *,
                       label: str = "") -> Iterator[tuple[int, OutT]]: ...

    def map(self, fn: Callable[[JobT], OutT], jobs: Iterable[JobT], *,
            label: str = "") -> list[OutT]: ...
