"""All-pairs shortest paths, computed once per graph and cached (thesis §3.3.4).

Every order-based solver sees only shortest-path costs between terminals, and a
mission in the online phase must not redo per-graph work (ARCHITECTURE.md,
"Performance rules"), so the ``n x n`` distance and predecessor matrices are
computed once with ``scipy.sparse.csgraph.dijkstra`` (weights are ``>= 0``) and
kept in a small in-memory LRU keyed by the graph fingerprint, and optionally on disk
as ``<fingerprint>.npz``.  A disk file is verified before use (keys, shapes, dtypes,
the fingerprint stored inside, predecessor range) and recomputed when anything is
off: a cache must never be trusted blindly.
"""

from __future__ import annotations

import itertools
import os
import tempfile
import threading
import zipfile
from collections import OrderedDict
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import dijkstra

from maneuver.problems.itinerary.model import Graph

NO_PREDECESSOR = -9999
"""scipy's marker in ``pred`` for "no predecessor" (``i == j`` or unreachable)."""

CACHE_FORMAT_VERSION = 1
MEMORY_CACHE_SIZE = 8

_memory: OrderedDict[str, ShortestPaths] = OrderedDict()
_lock = threading.Lock()


class ShortestPaths:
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

    def reachable(self, i: int, j: int) -> bool:
        """Whether node index ``j`` can be reached from ``i``."""
        return bool(np.isfinite(self.dist[i, j]))

    def path(self, i: int, j: int) -> list[int]:
        """Node indices of a shortest path ``i .. j`` inclusive (``[i]`` when ``i == j``).

        Raises ``ValueError`` when ``j`` cannot be reached from ``i``.
        """
        if i == j:
            return [int(i)]
        if not np.isfinite(self.dist[i, j]):
            raise ValueError(f"node index {j} cannot be reached from node index {i}")
        row = self.pred[i]
        nodes = [int(j)]
        current = int(j)
        for _ in range(self.n):
            current = int(row[current])
            nodes.append(current)
            if current == i:
                nodes.reverse()
                return nodes
        raise RuntimeError(f"predecessor matrix has a cycle on the path {i} -> {j}")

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
        return float(self.dist[seq[:-1], seq[1:]].sum()) if seq.size > 1 else 0.0


def compute_shortest_paths(graph: Graph) -> ShortestPaths:
    """Run all-pairs Dijkstra on ``graph`` (no caching)."""
    if graph.n == 0:
        return ShortestPaths(np.zeros((0, 0)), np.zeros((0, 0), dtype=np.int32),
                             graph.fingerprint())
    dist, pred = dijkstra(graph.adjacency_matrix(), directed=True, return_predecessors=True)
    return ShortestPaths(dist, pred.astype(np.int32, copy=False), graph.fingerprint())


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
    return ShortestPaths(dist, pred, graph.fingerprint())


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


def shortest_paths(graph: Graph, cache_dir: Path | str | None = None) -> ShortestPaths:
    """All-pairs shortest paths of ``graph``, from the caches when possible.

    Looks in memory (keyed by :meth:`Graph.fingerprint`), then in ``cache_dir`` when
    given, and computes otherwise, filling both caches.  A cache file that fails
    verification is recomputed and overwritten.
    """
    key = graph.fingerprint()
    with _lock:
        found = _memory.get(key)
        if found is not None:
            _memory.move_to_end(key)
    if found is None and cache_dir is not None:
        found = _load(cache_file(graph, Path(cache_dir)), graph)
    if found is None:
        found = compute_shortest_paths(graph)
        if cache_dir is not None:
            _save(cache_file(graph, Path(cache_dir)), found)
    elif cache_dir is not None and not cache_file(graph, Path(cache_dir)).exists():
        _save(cache_file(graph, Path(cache_dir)), found)
    with _lock:
        _memory[key] = found
        _memory.move_to_end(key)
        while len(_memory) > MEMORY_CACHE_SIZE:
            _memory.popitem(last=False)
    return found


def clear_memory_cache() -> None:
    """Forget every in-memory result (tests, or to free memory)."""
    with _lock:
        _memory.clear()
