"""Interfaces of components, as ``typing.Protocol`` (structural: plugins need not inherit).

Bounds and heuristics have two steps: ``prepare(prepared_instance)`` once per
instance (where a learned component encodes the instance with its model and
caches what every node will read) and a cheap call per node or per proposal.  The
types of the prepared instance, the node and the solution are the problem's; each
problem documents them where it registers its components.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol, TypeVar, runtime_checkable

from maneuver.budget import Deadline
from maneuver.result import Result

JobT = TypeVar("JobT")
OutT = TypeVar("OutT")
PreparedT_contra = TypeVar("PreparedT_contra", contravariant=True)
NodeT_contra = TypeVar("NodeT_contra", contravariant=True)
SolutionT_co = TypeVar("SolutionT_co", covariant=True)


@runtime_checkable
class NodeBound(Protocol[NodeT_contra]):
    """A bound prepared for one instance: an admissible cost still to pay below a node."""

    def remaining(self, node: NodeT_contra) -> float: ...


@runtime_checkable
class Bound(Protocol[PreparedT_contra]):
    """A bound component: prepared once per instance into a :class:`NodeBound`."""

    name: str

    def prepare(self, prepared: PreparedT_contra) -> NodeBound[Any]: ...


@runtime_checkable
class PreparedHeuristic(Protocol[SolutionT_co]):
    """A heuristic prepared for one instance: proposes a solution within a deadline."""

    def propose(self, deadline: Deadline) -> SolutionT_co | None: ...


@runtime_checkable
class Heuristic(Protocol[PreparedT_contra]):
    """An incumbent heuristic component: prepared once per instance."""

    name: str

    def prepare(self, prepared: PreparedT_contra) -> PreparedHeuristic[Any]: ...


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
