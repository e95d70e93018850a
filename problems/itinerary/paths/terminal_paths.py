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

A mission with hundreds of terminals on a dense graph would spend most of those runs
relaxing arcs that lie on no shortest path: once a few rows are in, those arcs are
dropped (:mod:`~maneuver.problems.itinerary.paths.pruning`) and the remaining rows run
on the smaller graph, with the same distances bit for bit, so the memo holds the same
rows whichever graph computed them.  Among equal-cost shortest paths the predecessors
may then pick another one: costs never differ, walks may.
"""

from __future__ import annotations

import itertools
import threading
import time
from collections import OrderedDict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import dijkstra

from maneuver.budget import Deadline
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.path_table import PathTable, check_deadline
from maneuver.problems.itinerary.paths.pruning import (
    PRUNE_MIN_ROWS,
    PRUNE_SOURCES,
    REPRUNE_ROWS,
    KeptArcs,
    prune,
    worth_pruning,
    worth_using,
)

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
_PRUNED = "pruned"  # the forward arcs less those on no shortest path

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
    a deadline.  No array held here is larger than ``n`` (one row per source); the
    arc matrices hold at most the graph's arcs.

    On a dense graph with many sources to run, the first :data:`PRUNE_SOURCES` rows
    (and their backward rows on a directed graph) serve to drop the arcs that lie on
    no shortest path (:mod:`~maneuver.problems.itinerary.paths.pruning`), and every
    later row, this mission's and any read after it, runs on the smaller graph: the
    same distances, several times faster.  An undirected graph is pruned once more
    from the first :data:`REPRUNE_ROWS` rows.
    """

    __slots__ = ("_backward", "_forward", "_kept", "_matrices", "_prune_pending", "fingerprint",
                 "graph", "kept_arcs", "prunings", "row_seconds", "run_seconds", "runs")

    def __init__(self, graph: Graph) -> None:
        self.graph = graph
        self.fingerprint = graph.fingerprint()
        self._forward: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._backward: dict[int, np.ndarray] = {}
        self._matrices: dict[str, scipy.sparse.csr_array] = {}
        self._prune_pending = False
        self._kept: KeptArcs | None = None
        self.runs = 0
        """Dijkstra runs this table made (rows found in the memo excluded)."""
        self.run_seconds = 0.0
        """Seconds those runs took."""
        self.row_seconds: float | None = None
        """Seconds per row of the latest Dijkstra call (on the arcs later rows use)."""
        self.kept_arcs: int | None = None
        """Arcs left after pruning (``None`` until tried; :attr:`pruned` says whether
        the later rows run on them)."""
        self.prunings = 0
        """Times the arcs were pruned (up to two: see :meth:`_next_pruning`)."""

    @property
    def n(self) -> int:
        """Number of nodes."""
        return self.graph.n

    @property
    def pruned(self) -> bool:
        """Whether the rows now run on the graph less the arcs on no shortest path."""
        return self._kept is not None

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
            matrix = self._matrices.get(_PRUNED)
            if matrix is None:
                matrix = self.graph.adjacency_matrix()
            if direction == _BACKWARD:
                # explicit zeros (zero-weight arcs) survive the transpose: csgraph keeps them
                matrix = scipy.sparse.csr_array(matrix.T)
            self._matrices[direction] = matrix
        return matrix

    def _missing(self, sources: Iterable[int], direction: str) -> list[int]:
        """``sources`` (deduplicated) whose rows are neither held nor memoized; the
        memoized ones become held."""
        held: dict[int, Any] = self._forward if direction == _FORWARD else self._backward
        todo = []
        for source in dict.fromkeys(int(s) for s in sources):
            if source in held:
                continue
            found = _cached((self.fingerprint, direction, source))
            if found is None or (direction == _FORWARD and found[1] is None):
                todo.append(source)
            elif direction == _FORWARD:
                held[source] = (found[0], found[1])
            else:
                held[source] = found[0]
        return todo

    def compute(self, sources: Iterable[int], deadline: Deadline | None = None, *,
                memoize: bool = True) -> None:
        """Forward rows of ``sources``, stopping between two Dijkstra calls once
        ``deadline`` has passed (:class:`OutOfTime`).  ``memoize=False`` keeps the
        fresh rows out of the memo (rows that go into an all-pairs table, cached on
        their own, would only evict other graphs' rows).

        Sources go in batches, one ``dijkstra`` call each: a call costs a fixed
        validation of the whole graph on top of its runs, which on a dense graph is
        about half of a run, so one source per call wastes a third of the budget.  The
        first call of a table runs one source; later batches are sized from the
        measured time per row to take about :data:`BATCH_SECONDS` (so the deadline is
        overrun by that at most) and :data:`BATCH_ENTRIES` entries of memory.  When
        enough rows are left on a dense graph (:func:`worth_pruning`), the batches stop
        at :data:`PRUNE_SOURCES` rows held, the arcs on no shortest path are dropped,
        and the rest run on the smaller graph."""
        started = time.perf_counter()
        todo = self._missing(sources, _FORWARD)
        bound_rows = max(0, PRUNE_SOURCES - len(self._forward))
        self._prune_pending = (self.kept_arcs is None
                               and worth_pruning(self.graph, len(todo) - bound_rows))
        try:
            self._run_all(todo, _FORWARD, deadline, started, "shortest paths", memoize)
        finally:
            self._prune_pending = False

    def _run_all(self, todo: list[int], direction: str, deadline: Deadline | None,
                 started: float, what: str, memoize: bool = True) -> None:
        """Rows of ``todo`` (none held), one batched call at a time, checking
        ``deadline`` before each (and pruning first when it is due)."""
        position = 0
        while position < len(todo):
            check_deadline(deadline, started, time.perf_counter(), what)
            size = self._batch_size()
            if direction == _FORWARD:
                stop = self._next_pruning(len(todo) - position)
                if stop == 0:
                    self._prune(deadline, started)
                    continue  # the deadline again: the pruning took a batch's time
                size = min(size, stop)
            batch = todo[position:position + size]
            self._run_batch(batch, direction, memoize)
            position += len(batch)

    def _batch_size(self) -> int:
        """Sources in the next call: one until a row has been timed, then about
        :data:`BATCH_SECONDS` of rows within :data:`BATCH_ENTRIES` entries."""
        if self.row_seconds is None:
            return 1
        most = max(1, BATCH_ENTRIES // max(1, self.n))
        return max(1, min(most, int(BATCH_SECONDS / max(self.row_seconds, 1e-6))))

    def _next_pruning(self, remaining: int) -> int:
        """Rows to hold before the next pruning, with ``remaining`` rows to run: ``0``
        to prune now, a large number when none is due.

        The first pruning (when :meth:`compute` found it worth it) takes the first
        :data:`PRUNE_SOURCES` rows; on an undirected graph a second one takes the first
        :data:`REPRUNE_ROWS` over the arcs kept (a directed graph would need as many
        backward rows)."""
        held = len(self._forward)
        if self._prune_pending:
            return max(0, PRUNE_SOURCES - held)
        if (self._kept is None or self.prunings > 1 or self.graph.directed
                or remaining < PRUNE_MIN_ROWS + max(0, REPRUNE_ROWS - held)):
            return 1 << 62
        return max(0, REPRUNE_ROWS - held)

    def _prune(self, deadline: Deadline | None, started: float) -> None:
        """Drop the arcs a walk through one of the first sources beats (:func:`prune`);
        for the first pruning, a directed graph first runs its sources' backward rows
        (distances to them), which :meth:`distances_to` reuses."""
        if not self._prune_pending:  # the second one, over the arcs kept
            rows = [dist for dist, _ in itertools.islice(self._forward.values(), REPRUNE_ROWS)]
            self._use(prune(self.graph, rows, rows, self._kept))
            return
        self._prune_pending = False
        sources = list(self._forward)[:PRUNE_SOURCES]
        out_of = [self._forward[s][0] for s in sources]
        into = out_of
        if self.graph.directed:
            self._run_all(self._missing(sources, _BACKWARD), _BACKWARD, deadline, started,
                          "shortest paths")
            into = [self._backward[s] for s in sources]
        self._use(prune(self.graph, into, out_of))

    def _use(self, kept: KeptArcs) -> None:
        """Run the later rows on ``kept`` when it drops enough arcs (:func:`worth_using`)."""
        self.kept_arcs = kept.count
        self.prunings += 1
        if worth_using(self.graph, kept):
            self._kept = kept
            self._matrices = {_PRUNED: kept.matrix()}

    def _run_batch(self, sources: list[int], direction: str, memoize: bool = True) -> None:
        """One ``dijkstra`` call for ``sources`` (none held): rows held (and memoized)."""
        begun = time.perf_counter()
        matrix = self._matrix(direction)
        if direction == _FORWARD:
            dist, pred = dijkstra(matrix, directed=True, indices=sources,
                                  return_predecessors=True)
            pred = pred.astype(np.int32, copy=False)
        else:
            dist, pred = dijkstra(matrix, directed=True, indices=sources), None
        for index, source in enumerate(sources):
            # a memoized row gets its own buffer, so that dropping it frees its bytes
            row = _readonly(dist[index].copy() if memoize else dist[index])
            found = (row, None if pred is None else
                     _readonly(pred[index].copy() if memoize else pred[index]))
            if memoize:
                _store((self.fingerprint, direction, source), found)
            if found[1] is None:
                self._backward[source] = row
            else:
                self._forward[source] = (row, found[1])
        seconds = time.perf_counter() - begun
        self.runs += len(sources)
        self.run_seconds += seconds
        self.row_seconds = seconds / len(sources)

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
        Directed: one Dijkstra row per target on the reversed graph (batched like
        :meth:`compute`, under ``deadline``).
        """
        targets = [int(t) for t in np.asarray(targets, dtype=np.int64).tolist()]
        if not self.graph.directed:
            self.compute(targets, deadline)
            columns = [self._forward[t][0] for t in targets]
        else:
            self._run_all(self._missing(targets, _BACKWARD), _BACKWARD, deadline,
                          time.perf_counter(), "distances to the terminals")
            columns = [self._backward[t] for t in targets]
        if not columns:
            return np.zeros((self.n, 0))
        return np.stack(columns, axis=1)
