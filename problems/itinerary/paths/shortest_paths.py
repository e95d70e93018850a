"""All-pairs shortest paths, computed once per graph and cached (thesis §3.3.4).

Every order-based solver sees only shortest-path costs between terminals, and a
mission in the online phase must not redo per-graph work (ARCHITECTURE.md,
"Performance rules"), so on a small graph the ``n x n`` distance and predecessor
matrices are computed once with ``scipy.sparse.csgraph.dijkstra`` (weights are
``>= 0``) and kept in a small in-memory LRU keyed by the graph fingerprint, and
optionally on disk as ``<fingerprint>.npz``.  A disk file is verified before use
(keys, shapes, dtypes, the fingerprint stored inside, predecessor range) and
recomputed when anything is off: a cache must never be trusted blindly.

The matrices take ``12 n²`` bytes, so a solve uses them only up to
:data:`ALL_PAIRS_MAX_NODES` nodes (see :mod:`~maneuver.problems.itinerary.paths.mission_paths`);
above it a mission gets single-source rows instead
(:mod:`~maneuver.problems.itinerary.paths.terminal_paths`).  The generators of training
data keep calling :func:`shortest_paths` on their (small) graphs directly.
"""

from __future__ import annotations

import os
import sys
import tempfile
import threading
import time
import zipfile
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import dijkstra

from maneuver.budget import Deadline
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.path_table import (
    NO_PREDECESSOR,
    PathTable,
    check_deadline,
)

__all__ = ["ALL_PAIRS_MAX_NODES", "CACHE_FORMAT_VERSION", "MEMORY_CACHE_BYTES",
           "MEMORY_CACHE_SIZE",
           "NO_PREDECESSOR", "ShortestPaths", "cache_file", "cached_shortest_paths",
           "clear_memory_cache", "compute_shortest_paths", "load_cached", "shortest_paths"]

CACHE_FORMAT_VERSION = 1
#: The in-memory cache keeps at least this many graphs' matrices, and more while they
#: fit in :data:`MEMORY_CACHE_BYTES`: training on dozens of small graphs, or a service
#: answering missions on several terrains, must not recompute them for every batch.
MEMORY_CACHE_SIZE = 8
MEMORY_CACHE_BYTES = 256 * 1024 * 1024

#: Largest graph (nodes) whose all-pairs matrices a solve computes and caches.  At
#: 2000 nodes they take 48 MB and about a second on a sparse road-like graph, which
#: the next missions on the graph get back at no cost; at 4000 nodes they already
#: take 192 MB and about 6 s, against about 1 ms per single-source row.  Read at
#: call time, so tests may monkeypatch it.
ALL_PAIRS_MAX_NODES = 2000

#: Matrix entries (rows x n) per Dijkstra call when the all-pairs matrices are computed
#: under a deadline: it is checked between chunks, so they overrun it by one chunk at most.
_CHUNK_ENTRIES = 1 << 20

_memory: OrderedDict[str, ShortestPaths] = OrderedDict()
_lock = threading.Lock()


class ShortestPaths(PathTable):
    """Distances and predecessors between every pair of node indices.

    ``dist[i, j]`` is the cost of a shortest path from ``i`` to ``j`` (``inf`` when
    unreachable); ``pred[i, j]`` is the node before ``j`` on that path
    (:data:`NO_PREDECESSOR` when ``i == j`` or unreachable).  Both are read-only.
    """

    __slots__ = ("dist", "fingerprint", "pred")

    def __init__(self, dist: np.ndarray, pred: np.ndarray, fingerprint: str) -> None:
        dist = np.asarray(dist, dtype=np.float64)
        pred = np.asarray(pred, dtype=np.int32)
        if dist.ndim != 2 or dist.shape[0] != dist.shape[1] or pred.shape != dist.shape:
            raise ValueError("dist and pred must be square matrices of the same shape")
        dist.setflags(write=False)
        pred.setflags(write=False)
        self.dist = dist
        self.pred = pred
        self.fingerprint = fingerprint

    @property
    def n(self) -> int:
        """Number of nodes."""
        return int(self.dist.shape[0])

    def row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(dist[i], pred[i])``."""
        return self.dist[i], self.pred[i]

    def costs(self, sources: Sequence[int] | np.ndarray,
              targets: Sequence[int] | np.ndarray) -> np.ndarray:
        """``dist[np.ix_(sources, targets)]``."""
        return self.dist[np.ix_(np.asarray(sources, dtype=np.int64),
                                np.asarray(targets, dtype=np.int64))]

    def distances_to(self, targets: Sequence[int] | np.ndarray,
                     deadline: Deadline | None = None) -> np.ndarray:
        """``dist[:, targets]`` (a copy: ``n x len(targets)``)."""
        return self.dist[:, np.asarray(targets, dtype=np.int64)]

    def walk_cost(self, sequence: Sequence[int]) -> float:
        """Summed shortest-path costs along ``sequence``."""
        seq = np.asarray(sequence, dtype=np.int64)
        return float(self.dist[seq[:-1], seq[1:]].sum()) if seq.size > 1 else 0.0


def compute_shortest_paths(graph: Graph, deadline: Deadline | None = None,
                           known: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None,
                           ) -> ShortestPaths:
    """Run all-pairs Dijkstra on ``graph`` (no caching).

    With a ``deadline`` the sources run in chunks and
    :class:`~maneuver.problems.itinerary.paths.path_table.OutOfTime` is raised between two
    chunks once it has passed.  ``known`` maps sources to rows already computed
    (``(dist, pred)``, e.g. a mission's terminals), which are copied, not rerun.
    """
    n = graph.n
    if n == 0:
        return ShortestPaths(np.zeros((0, 0)), np.zeros((0, 0), dtype=np.int32),
                             graph.fingerprint())
    matrix = graph.adjacency_matrix()
    if deadline is None and not known:
        dist, pred = dijkstra(matrix, directed=True, return_predecessors=True)
        return ShortestPaths(dist, pred.astype(np.int32, copy=False), graph.fingerprint())
    started = time.perf_counter()
    dist = np.empty((n, n), dtype=np.float64)
    pred = np.empty((n, n), dtype=np.int32)
    todo = np.ones(n, dtype=bool)
    for source, (dist_row, pred_row) in (known or {}).items():
        dist[source] = dist_row
        pred[source] = pred_row
        todo[source] = False
    sources = np.flatnonzero(todo)
    chunk = max(1, _CHUNK_ENTRIES // n)
    for begin in range(0, sources.size, chunk):
        check_deadline(deadline, started, time.perf_counter())
        rows = sources[begin:begin + chunk]
        dist[rows], chunk_pred = dijkstra(matrix, directed=True, indices=rows,
                                          return_predecessors=True)
        pred[rows] = chunk_pred
    return ShortestPaths(dist, pred, graph.fingerprint())


def cache_file(graph: Graph, cache_dir: Path) -> Path:
    """Where :func:`shortest_paths` keeps ``graph``'s matrices under ``cache_dir``."""
    return Path(cache_dir) / f"{graph.fingerprint()}.npz"


def _load(path: Path, graph: Graph) -> ShortestPaths | None:
    """Read and verify a cache file; ``None`` when absent, corrupt or for another graph."""
    n = graph.n
    try:
        with np.load(path, allow_pickle=False) as data:
            if set(data.files) != {"dist", "pred", "fingerprint", "version"}:
                return None
            if int(data["version"]) != CACHE_FORMAT_VERSION:
                return None
            if str(data["fingerprint"]) != graph.fingerprint():
                return None
            dist = data["dist"]
            pred = data["pred"]
    except (OSError, ValueError, EOFError, KeyError, TypeError, zipfile.BadZipFile):
        return None
    if dist.dtype != np.float64 or pred.dtype != np.int32:
        return None
    if dist.shape != (n, n) or pred.shape != (n, n):
        return None
    if n and (np.any(np.diagonal(dist) != 0) or np.isnan(dist).any() or (dist < 0).any()):
        return None
    if n and not ((pred == NO_PREDECESSOR) | ((pred >= 0) & (pred < n))).all():
        return None
    problem = shortest_path_problem(graph, dist, pred)
    if problem is not None:
        print(f"maneuver: warning: the shortest-path cache {path} does not hold this "
              f"graph's shortest paths ({problem}): recomputed", file=sys.stderr)
        return None
    return ShortestPaths(dist, pred, graph.fingerprint())


#: Matrix entries compared per block when a cache file is verified (memory bound).
_VERIFY_BLOCK = 1 << 22


def shortest_path_problem(graph: Graph, dist: np.ndarray, pred: np.ndarray) -> str | None:
    """Why ``dist``/``pred`` are not ``graph``'s all-pairs shortest paths, or ``None``.

    Why verify a file whose fingerprint matches: the fingerprint says which graph the
    file claims to be for, not that its numbers are right (a damaged or edited file
    keeps it).  Two conditions certify exact distances, and both are checked on
    every entry: each finite ``dist[s, v]`` is ``dist[s, p] + w(p, v)`` for its
    predecessor ``p`` over an arc of the graph (so it is the length of a real walk,
    never shorter than the true distance), and no arc ``u -> v`` offers a shortcut,
    ``dist[s, v] <= dist[s, u] + w(u, v)`` (so it is never longer).  The first holds
    exactly when the predecessors form trees; a loop of predecessors over arcs of
    weight 0 could pass it, which the solve's own check of every answer's cost
    against the graph still catches.
    """
    n = graph.n
    weights = np.full((n, n), np.inf)
    tails = np.asarray(graph.arc_tails, dtype=np.int64)
    heads = np.asarray(graph.arc_heads, dtype=np.int64)
    arc_weights = np.asarray(graph.arc_weights, dtype=np.float64)
    np.minimum.at(weights, (tails, heads), arc_weights)
    off_diagonal = ~np.eye(n, dtype=bool)
    if not np.array_equal(np.isfinite(dist) & off_diagonal, (pred != NO_PREDECESSOR)):
        return "reachable pairs without a predecessor, or the other way round"
    sources, targets = np.nonzero(pred != NO_PREDECESSOR)
    before = pred[sources, targets].astype(np.int64)
    walked = dist[sources, before] + weights[before, targets]
    if not np.allclose(walked, dist[sources, targets], rtol=1e-9, atol=0.0):
        return "a distance that is not its predecessor's plus an arc"
    into = np.ascontiguousarray(dist.T)  # into[v, s] = dist[s, v]: rows gather fast
    step = max(1, _VERIFY_BLOCK // max(n, 1))
    for start in range(0, tails.size, step):
        u, v = tails[start:start + step], heads[start:start + step]
        through = into[u] + arc_weights[start:start + step, None]
        if (into[v] > through * (1 + 1e-9)).any():
            return "an arc that shortens a distance"
    return None


def _save(path: Path, paths: ShortestPaths) -> None:
    """Write atomically (temp file + rename) so a crash never leaves half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(dir=path.parent, prefix=".sp-", suffix=".npz")
    try:
        with os.fdopen(handle, "wb") as stream:
            np.savez(stream, dist=paths.dist, pred=paths.pred,
                     fingerprint=np.array(paths.fingerprint),
                     version=np.array(CACHE_FORMAT_VERSION))
        os.replace(temp, path)
    except BaseException:
        Path(temp).unlink(missing_ok=True)
        raise


def cached_shortest_paths(graph: Graph) -> ShortestPaths | None:
    """The all-pairs matrices of ``graph`` if the memory cache holds them, else ``None``."""
    with _lock:
        found = _memory.get(graph.fingerprint())
        if found is not None:
            _memory.move_to_end(graph.fingerprint())
    return found


def _remember(key: str, found: ShortestPaths) -> None:
    with _lock:
        _memory[key] = found
        _memory.move_to_end(key)
        total = sum(_bytes(entry) for entry in _memory.values())
        while len(_memory) > MEMORY_CACHE_SIZE and total > MEMORY_CACHE_BYTES:
            _, dropped = _memory.popitem(last=False)
            total -= _bytes(dropped)


def _bytes(paths: ShortestPaths) -> int:
    return int(paths.dist.nbytes + paths.pred.nbytes)


def load_cached(graph: Graph, cache_dir: Path | str) -> ShortestPaths | None:
    """The verified matrices of ``graph`` from ``cache_dir`` (kept in memory too), or
    ``None`` when no valid file is there; computes nothing."""
    found = _load(cache_file(graph, Path(cache_dir)), graph)
    if found is not None:
        _remember(graph.fingerprint(), found)
    return found


def shortest_paths(graph: Graph, cache_dir: Path | str | None = None,
                   deadline: Deadline | None = None,
                   known: Mapping[int, tuple[np.ndarray, np.ndarray]] | None = None,
                   ) -> ShortestPaths:
    """All-pairs shortest paths of ``graph``, from the caches when possible.

    Looks in memory (keyed by :meth:`Graph.fingerprint`), then in ``cache_dir`` when
    given, and computes otherwise (``deadline`` and ``known``: see
    :func:`compute_shortest_paths`), filling both caches.  A cache file that fails
    verification is recomputed and overwritten.  This needs ``12 n²`` bytes: a solve
    calls it only up to :data:`ALL_PAIRS_MAX_NODES` nodes.
    """
    key = graph.fingerprint()
    found = cached_shortest_paths(graph)
    if found is None and cache_dir is not None:
        found = _load(cache_file(graph, Path(cache_dir)), graph)
    if found is None:
        found = (compute_shortest_paths(graph) if deadline is None and not known
                 else compute_shortest_paths(graph, deadline, known))
        if cache_dir is not None:
            _save(cache_file(graph, Path(cache_dir)), found)
    elif cache_dir is not None and not cache_file(graph, Path(cache_dir)).exists():
        _save(cache_file(graph, Path(cache_dir)), found)
    _remember(key, found)
    return found


def clear_memory_cache() -> None:
    """Forget every in-memory result (tests, or to free memory)."""
    with _lock:
        _memory.clear()
