"""What a solve reads of shortest paths, whatever computed them (thesis §3.3.4).

Two tables answer the same questions: the all-pairs matrices of
:mod:`~maneuver.problems.itinerary.paths.shortest_paths` (small graphs, computed once per
graph) and the single-source rows of
:mod:`~maneuver.problems.itinerary.paths.terminal_paths` (road-map sizes, ``O(n·k)``
memory).  A solve only ever asks for costs between terminals, the node path between
two of them, and, for A*, the distances from every node to the terminals, so both
derive from :class:`PathTable` and the consumers never touch an ``n x n`` matrix.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np

from maneuver.budget import Deadline

NO_PREDECESSOR = -9999
"""scipy's marker in ``pred`` for "no predecessor" (``i == j`` or unreachable)."""


class OutOfTime(Exception):
    """The deadline passed while shortest paths were being computed.

    Raised between two Dijkstra runs (so at most one run past the deadline) and caught
    by the itinerary solvers, which then answer ``unknown`` like any solve whose
    budget ran out before a solution; it never reaches the user.
    """

    def __init__(self, seconds: float, what: str = "shortest paths") -> None:
        super().__init__(f"the budget ran out while computing {what}")
        self.seconds = seconds
        self.what = what


def check_deadline(deadline: Deadline | None, started: float, now: float,
                   what: str = "shortest paths") -> None:
    """Raise :class:`OutOfTime` when ``deadline`` has passed (``started``/``now``:
    ``time.perf_counter()`` readings, for the seconds the message reports)."""
    if deadline is not None and deadline.expired():
        raise OutOfTime(now - started, what)


def trace_path(pred_row: np.ndarray, i: int, j: int) -> list[int]:
    """Node indices ``i .. j`` from the predecessor row of source ``i`` (``j`` reachable)."""
    nodes = [int(j)]
    current = int(j)
    for _ in range(pred_row.size):
        current = int(pred_row[current])
        nodes.append(current)
        if current == i:
            nodes.reverse()
            return nodes
        if current < 0:
            break
    raise RuntimeError(f"predecessor row of node index {i} has no path to {j}")


class PathTable:
    """Shortest-path costs and paths from some sources, as a solve reads them.

    A subclass provides :meth:`row` (distances and predecessors from one source) and
    may override the bulk reads with faster versions; every cost must be the same
    whichever table gives it, down to the last bit, so that a solve does not depend
    on the graph's size class (on a dense graph whose rows ran pruned, a walk may be
    another shortest path of the same cost).
    """

    __slots__ = ()

    fingerprint: str

    @property
    def n(self) -> int:
        """Number of nodes."""
        raise NotImplementedError

    def row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(dist, pred)`` from node index ``i`` to every node (read-only, length ``n``)."""
        raise NotImplementedError

    def costs(self, sources: Sequence[int] | np.ndarray,
              targets: Sequence[int] | np.ndarray) -> np.ndarray:
        """``len(sources) x len(targets)`` shortest-path costs (``inf``: unreachable)."""
        targets = np.asarray(targets, dtype=np.int64)
        rows = [self.row(int(s))[0][targets] for s in np.asarray(sources).tolist()]
        return np.array(rows, dtype=np.float64).reshape(len(rows), targets.size)

    def distances_to(self, targets: Sequence[int] | np.ndarray,
                     deadline: Deadline | None = None) -> np.ndarray:
        """``n x len(targets)``: column ``c`` holds the cost from every node to
        ``targets[c]`` (A*'s heuristic needs them; thesis §3.3.5)."""
        raise NotImplementedError

    def reachable(self, i: int, j: int) -> bool:
        """Whether node index ``j`` can be reached from ``i``."""
        return bool(np.isfinite(self.row(int(i))[0][j]))

    def path(self, i: int, j: int) -> list[int]:
        """Node indices of a shortest path ``i .. j`` inclusive (``[i]`` when ``i == j``).

        Raises ``ValueError`` when ``j`` cannot be reached from ``i``.
        """
        if i == j:
            return [int(i)]
        dist, pred = self.row(int(i))
        if not np.isfinite(dist[j]):
            raise ValueError(f"node index {j} cannot be reached from node index {i}")
        return trace_path(pred, int(i), int(j))

    def walk(self, sequence: Sequence[int]) -> list[int]:
        """Concatenate shortest paths through ``sequence`` (junctions appear once).

        This is how an order of mandatory nodes becomes a solution path (thesis
        §3.3.4).  An empty sequence gives an empty walk.
        """
        if len(sequence) == 0:
            return []
        nodes = [int(sequence[0])]
        for a, b in itertools.pairwise(sequence):
            nodes.extend(self.path(int(a), int(b))[1:])
        return nodes

    def walk_cost(self, sequence: Sequence[int]) -> float:
        """Summed shortest-path costs along ``sequence``."""
        seq = np.asarray(sequence, dtype=np.int64)
        if seq.size < 2:
            return 0.0
        legs = np.array([self.row(int(a))[0][b] for a, b in itertools.pairwise(seq.tolist())],
                        dtype=np.float64)
        return float(legs.sum())
