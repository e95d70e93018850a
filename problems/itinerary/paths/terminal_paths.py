"""Single-source shortest paths for the terminals of a mission (road-map graphs).

A solve reads shortest paths only from its terminals (start, mandatory nodes,
destination; thesis §3.3.4), so on a graph too large for the all-pairs matrices
(:data:`~maneuver.problems.itinerary.paths.shortest_paths.ALL_PAIRS_MAX_NODES`) a mission
gets one Dijkstra run per terminal: ``O(k·m log n)`` time and ``12 n`` bytes per
terminal instead of ``12 n²``.  A* also needs the distances from every node to the
terminals: the forward rows transposed on an undirected graph, one Dijkstra run per
terminal on the reversed graph for a directed one.

Rows are memoized per ``(graph fingerprint, direction, source)`` in an in-memory LRU
bounded by bytes (:data:`ROW_CACHE_BYTES`), so the next mission on the same graph
reruns only the terminals it does not share with the previous ones.  Runs go in
small batches (one ``dijkstra`` call each, sized from the measured time per row) and
stop between two batches once the solve's deadline has passed
(:class:`~maneuver.problems.itinerary.paths.path_table.OutOfTime`).
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict
from collections.abc import Iterable, Sequence

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import dijkstra

from maneuver.budget import Deadline
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.path_table import PathTable, check_deadline

__all__ = ["BATCH_ENTRIES", "BATCH_SECONDS", "ROW_CACHE_BYTES", "TerminalPaths", "clear_row_cache"]

#: Bytes of rows the in-memory cache keeps across missions (least recently used
#: dropped first): about 100 forward rows of a 200 000-node graph.
ROW_CACHE_BYTES = 256 * 2**20

#: Seconds one batched ``dijkstra`` call of :meth:`TerminalPaths.compute` aims at:
#: the deadline is checked between calls, so it is overrun by about this much.
BATCH_SECONDS = 0.05
#: Distance entries (sources x nodes) one batched call may hold before its rows are
#: copied out: 12 MB of distances and predecessors.
BATCH_ENTRIES = 1 << 20

_FORWARD, _BACKWARD = "forward", "backward"

_rows: OrderedDict[tuple[str, str, int], tuple[np.ndarray, np.ndarray | None]] = OrderedDict()
_row_bytes = 0
_lock = threading.Lock()


def _cached(key: tuple[str, str, int]) -> tuple[np.ndarray, np.ndarray | None] | None:
    with _lock:
        found = _rows.get(key)
        if found is not None:
            _rows.move_to_end(key)
        return found


def _store(key: tuple[str, str, int], value: tuple[np.ndarray, np.ndarray | None]) -> None:
    global _row_bytes
    size = sum(a.nbytes for a in value if a is not None)
    with _lock:
        if key in _rows:
            return
        _rows[key] = value
        _row_bytes += size
        while _row_bytes > ROW_CACHE_BYTES and len(_rows) > 1:
            _, dropped = _rows.popitem(last=False)
            _row_bytes -= sum(a.nbytes for a in dropped if a is not None)


def clear_row_cache() -> None:
    """Forget every memoized row (tests, or to free memory)."""
    global _row_bytes
    with _lock:
        _rows.clear()
        _row_bytes = 0


def _readonly(array: np.ndarray) -> np.ndarray:
    array.setflags(write=False)
    return array


class TerminalPaths(PathTable):
    """Shortest paths from a few sources of one graph, computed on demand.

    :meth:`compute` runs the sources a mission needs under its deadline; any other
    read (:meth:`row` of a new source) runs Dijkstra from that source then, without
    a deadline.  No array held here is larger than ``n`` (one row per source).
    """

    __slots__ = ("_backward", "_forward", "_matrices", "fingerprint", "graph", "run_seconds",
                 "runs")

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        self.fingerprint = graph.fingerprint()
        self._forward: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._backward: dict[int, np.ndarray] = {}
        self._matrices: dict[str, scipy.sparse.csr_array] = {}
        self.runs = 0
        """Dijkstra runs this table made (rows found in the memo excluded)."""
        self.run_seconds = 0.0
        """Seconds those runs took."""

    @property
    def n(self) -> int:
        """Number of nodes."""
        return self.graph.n

    @property
    def sources(self) -> tuple[int, ...]:
        """Node indices whose forward rows this table holds."""
        return tuple(self._forward)

    def forward_rows(self) -> dict[int, tuple[np.ndarray, np.ndarray]]:
        """Source -> ``(dist, pred)`` rows held (the all-pairs computation reuses them)."""
        return dict(self._forward)

    def arrays(self) -> Iterable[np.ndarray]:
        """Every array this table holds (to check its memory)."""
        for dist, pred in self._forward.values():
            yield dist
            yield pred
        yield from self._backward.values()

    def _matrix(self, direction: str) -> scipy.sparse.csr_array:
        matrix = self._matrices.get(direction)
        if matrix is None:
            matrix = self.graph.adjacency_matrix()
            if direction == _BACKWARD:
                # explicit zeros (zero-weight arcs) survive the transpose: csgraph keeps them
                matrix = scipy.sparse.csr_array(matrix.T)
            self._matrices[direction] = matrix
        return matrix

    def _run(self, source: int, direction: str) -> tuple[np.ndarray, np.ndarray | None]:
        key = (self.fingerprint, direction, int(source))
        found = _cached(key)
        if found is None:
            started = time.perf_counter()
            if direction == _FORWARD:
                dist, pred = dijkstra(self._matrix(direction), directed=True, indices=[source],
                                      return_predecessors=True)
                found = (_readonly(dist[0]), _readonly(pred[0].astype(np.int32, copy=False)))
            else:
                dist = dijkstra(self._matrix(direction), directed=True, indices=[source])
                found = (_readonly(dist[0]), None)
            _store(key, found)
            self.runs += 1
            self.run_seconds += time.perf_counter() - started
        return found

    def compute(self, sources: Iterable[int], deadline: Deadline | None = None) -> None:
        """Forward rows of ``sources``, stopping between two Dijkstra calls once
        ``deadline`` has passed (:class:`OutOfTime`).

        Sources go in batches, one ``dijkstra`` call each: a call costs a fixed
        validation of the whole graph on top of its runs, which on a dense graph is
        about half of a run, so one source per call wastes a third of the budget.  The
        first call runs one source; later batches are sized from the measured time
        per row to take about :data:`BATCH_SECONDS` (so the deadline is overrun by
        that at most) and :data:`BATCH_ENTRIES` entries of memory."""
        started = time.perf_counter()
        todo = []
        for source in dict.fromkeys(int(s) for s in sources):
            if source in self._forward:
                continue
            found = _cached((self.fingerprint, _FORWARD, source))
            if found is not None and found[1] is not None:
                self._forward[source] = (found[0], found[1])
            else:
                todo.append(source)
        batch, position = 1, 0
        most = max(1, BATCH_ENTRIES // max(1, self.n))
        while position < len(todo):
            check_deadline(deadline, started, time.perf_counter())
            sources_now = todo[position:position + batch]
            seconds = self._run_forward(sources_now)
            position += len(sources_now)
            per_row = seconds / len(sources_now)
            batch = max(1, min(most, int(BATCH_SECONDS / max(per_row, 1e-6))))

    def _run_forward(self, sources: list[int]) -> float:
        """One ``dijkstra`` call for ``sources`` (none held or memoized); its seconds."""
        begun = time.perf_counter()
        dist, pred = dijkstra(self._matrix(_FORWARD), directed=True, indices=sources,
                              return_predecessors=True)
        pred = pred.astype(np.int32, copy=False)
        for index, source in enumerate(sources):
            found = (_readonly(dist[index].copy()), _readonly(pred[index].copy()))
            _store((self.fingerprint, _FORWARD, source), found)
            self._forward[source] = found
        seconds = time.perf_counter() - begun
        self.runs += len(sources)
        self.run_seconds += seconds
        return seconds

    def row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(dist, pred)`` from node index ``i`` (computed now if not held)."""
        found = self._forward.get(int(i))
        if found is None:
            self.compute([i])
            found = self._forward[int(i)]
        return found

    def distances_to(self, targets: Sequence[int] | np.ndarray,
                     deadline: Deadline | None = None) -> np.ndarray:
        """``n x len(targets)`` costs from every node to each target.

        Undirected: the targets' forward rows (a path reversed costs the same).
        Directed: one Dijkstra run per target on the reversed graph, under ``deadline``.
        """
        targets = [int(t) for t in np.asarray(targets, dtype=np.int64).tolist()]
        if not self.graph.directed:
            self.compute(targets, deadline)
            columns = [self._forward[t][0] for t in targets]
        else:
            started = time.perf_counter()
            for target in dict.fromkeys(targets):
                if target not in self._backward:
                    if _cached((self.fingerprint, _BACKWARD, target)) is None:
                        check_deadline(deadline, started, time.perf_counter(),
                                       "distances to the terminals")
                    self._backward[target] = self._run(target, _BACKWARD)[0]
            columns = [self._backward[t] for t in targets]
        if not columns:
            return np.zeros((self.n, 0))
        return np.stack(columns, axis=1)
