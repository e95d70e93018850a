"""Exact shortest paths for a sparse set of terminal pairs: the terminal matrix at
scale (thesis §3.3.4).

The order search of §3.3.4 reads the ``(k + 2)²`` terminal matrix ``C``, one
Dijkstra row per terminal.  With thousands of terminals on a graph of tens of
thousands of nodes those rows alone outlast the budget (docs/benchmarks.md, "Past
the thesis' sizes"), yet a good walk joins each terminal to one of its few nearest
terminals almost everywhere.  This module computes what such a walk needs:

1. the terminals' regions (:func:`terminal_regions`): one multi-source Dijkstra
   from all terminals at once gives every node's nearest terminal and its distance
   (the graph's Voronoi partition, Mehlhorn 1988); an edge between two regions is a
   real walk between their terminals, and the region neighbours of a terminal are
   the pairs the cheapest tours and spanning trees are made of
   (:mod:`~maneuver.problems.itinerary.solvers.region_bound`);
2. radius-limited Dijkstra rows (:func:`candidate_legs`): each terminal's row stops
   at the farthest of those walks to its region neighbours (cut at
   :data:`OUTLYING_RADIUS` times the median, :func:`_radii`), so every region
   neighbour and every other terminal within that radius gets its *exact* distance
   and its predecessors (the candidate legs: up to
   :data:`MAX_CANDIDATES_PER_TERMINAL` nearest and the region neighbours, about 9
   pairs per terminal on a Delaunay terrain);
3. :class:`CandidatePaths`, the :class:`~maneuver.problems.itinerary.paths.path_table.PathTable`
   that expands an order into its walk: a candidate leg from the stored ball, any
   other leg by a Dijkstra row run when it is read (counted in ``on_demand``).

Only undirected graphs: a region partition bounds the distance network of an
undirected graph only.  The exact solvers never see these tables (they read the
full matrix of :func:`~maneuver.problems.itinerary.paths.prepared.prepare`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse
from scipy.sparse.csgraph import depth_first_order, dijkstra

from maneuver.budget import Deadline
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.path_table import PathTable, check_deadline

__all__ = ["CandidatePaths", "Legs", "TerminalRegions", "candidate_legs", "terminal_regions"]

#: Rows of one radius-limited ``dijkstra`` call (on the subgraph its radius covers:
#: scipy fills ``rows x nodes`` distances and predecessors before it starts).
CANDIDATE_BATCH_ROWS = 32
#: At most this many nearest terminals of a row are kept as its candidate legs
#: (besides its region neighbours, always kept): more only slows the order search.
MAX_CANDIDATES_PER_TERMINAL = 16
#: A row's radius is cut to this many times the median one (:func:`_radii`); a
#: terminal whose nearest region neighbour lies farther is batched apart: one in a
#: batch of nearby terminals would widen the whole batch's subgraph.
OUTLYING_RADIUS = 3.0


@dataclass(frozen=True)
class TerminalRegions:
    """The graph's partition by nearest terminal: ``owner[u]`` the terminal index
    (``0..t-1``, ``-1``: unreachable) whose source is nearest to node ``u``,
    ``distance[u]`` that distance; ``pairs`` (``p x 2`` terminal indices, ``i < j``)
    and ``weights``: for each pair of adjacent regions the cheapest walk
    ``source_i .. u - v .. source_j`` over an edge ``(u, v)`` between them."""

    owner: np.ndarray
    distance: np.ndarray
    pairs: np.ndarray
    weights: np.ndarray


def terminal_regions(graph: Graph, terminals: np.ndarray,
                     penalties: np.ndarray | None = None) -> TerminalRegions:
    """One multi-source Dijkstra from every terminal (``O(m log n)``, the cost of one
    row), each terminal ``i`` starting at ``penalties[i] >= 0`` (0 when ``None``).

    Each terminal's source is a leaf hung at it by a pendant edge of its penalty's
    length (a terminal listed twice, ``start == dest``, gets two leaves and keeps
    both its indices): the distances between the leaves are then
    ``penalties[i] + d(i, j) + penalties[j]``, the matrix the Held-Karp ascent of
    :mod:`~maneuver.problems.itinerary.solvers.region_bound` penalises."""
    terminals = np.asarray(terminals, dtype=np.int64)
    count, n = terminals.size, graph.n
    size = n + count
    leaves = np.arange(n, size, dtype=np.int64)
    lengths = np.zeros(count) if penalties is None else np.asarray(penalties, np.float64)
    tails = np.concatenate([graph.edge_tails, leaves])
    heads = np.concatenate([graph.edge_heads, terminals])
    weights = np.concatenate([graph.edge_weights, lengths])
    arcs = graph.adjacency_matrix()  # both directions; a leaf row holds its pendant arc
    matrix = scipy.sparse.csr_array(
        (np.concatenate([arcs.data, lengths]), np.concatenate([arcs.indices, terminals]),
         np.concatenate([arcs.indptr, arcs.indptr[-1] + np.arange(1, count + 1)])),
        shape=(size, size))  # zero lengths stay explicit: scipy keeps them as arcs
    distance, _, nearest = dijkstra(matrix, directed=True, indices=leaves, min_only=True,
                                    return_predecessors=True)
    index_of = np.full(size, -1, dtype=np.int64)
    index_of[leaves] = np.arange(count)
    owner = np.where(nearest >= 0, index_of[np.maximum(nearest, 0)], -1)
    a, b = owner[tails], owner[heads]
    across = (a != b) & (a >= 0) & (b >= 0)
    walk = distance[tails[across]] + weights[across] + distance[heads[across]]
    low, high = np.minimum(a[across], b[across]), np.maximum(a[across], b[across])
    key = low * count + high
    order = np.lexsort((walk, key))
    key, walk = key[order], walk[order]
    first = np.ones(key.size, dtype=bool)
    first[1:] = key[1:] != key[:-1]
    pairs = np.stack([key[first] // count, key[first] % count], axis=1)
    return TerminalRegions(owner[:n], distance[:n], pairs, walk[first])


def _radii(regions: TerminalRegions, count: int) -> np.ndarray:
    """Per terminal, the longest walk to a region neighbour (a row run to it reaches
    every region neighbour, whose exact distance is at most that walk), cut down to
    :data:`OUTLYING_RADIUS` times the median but never below the walk to its nearest
    region neighbour: a terminal beside a long corridor would otherwise run a row
    over most of the graph, for legs no good walk takes."""
    longest = np.zeros(count)
    np.maximum.at(longest, regions.pairs[:, 0], regions.weights)
    np.maximum.at(longest, regions.pairs[:, 1], regions.weights)
    nearest = np.full(count, np.inf)
    np.minimum.at(nearest, regions.pairs[:, 0], regions.weights)
    np.minimum.at(nearest, regions.pairs[:, 1], regions.weights)
    nearest[~np.isfinite(nearest)] = 0.0
    cap = OUTLYING_RADIUS * float(np.median(longest)) if count else 0.0
    return np.maximum(np.minimum(longest, cap), nearest)


@dataclass
class _Ball:
    """What one radius-limited row keeps: the nodes it reached (sorted), their
    predecessors on the row's shortest-path tree."""

    nodes: np.ndarray
    pred: np.ndarray


@dataclass(frozen=True)
class Legs:
    """Candidate legs in compressed rows: the legs of terminal ``i`` go to
    ``heads[indptr[i]:indptr[i + 1]]`` (sorted) at exact costs ``costs[...]``."""

    indptr: np.ndarray
    heads: np.ndarray
    costs: np.ndarray

    @classmethod
    def of_pairs(cls, tails: np.ndarray, heads: np.ndarray, costs: np.ndarray,
                 count: int) -> Legs:
        """Both directions of every pair, each pair once (zero costs kept)."""
        tails, heads = np.concatenate([tails, heads]), np.concatenate([heads, tails])
        costs = np.concatenate([costs, costs])
        order = np.lexsort((heads, tails))
        tails, heads, costs = tails[order], heads[order], costs[order]
        first = np.ones(tails.size, dtype=bool)
        first[1:] = (tails[1:] != tails[:-1]) | (heads[1:] != heads[:-1])
        tails, heads, costs = tails[first], heads[first], costs[first]
        indptr = np.concatenate([[0], np.cumsum(np.bincount(tails, minlength=count))])
        return cls(indptr, heads, costs)

    @property
    def count(self) -> int:
        """Number of legs, both directions counted."""
        return int(self.heads.size)

    def cost(self, a: int, b: int) -> float | None:
        """Exact cost between terminal indices ``a`` and ``b`` when a candidate."""
        lo, hi = int(self.indptr[a]), int(self.indptr[a + 1])
        at = lo + int(np.searchsorted(self.heads[lo:hi], b))
        return float(self.costs[at]) if at < hi and self.heads[at] == b else None


class CandidatePaths(PathTable):
    """Exact shortest paths between the candidate pairs of terminals, any other pair
    on demand (module docstring).  ``legs``: the exact candidate costs between
    terminal indices; ``on_demand``: rows run for other legs."""

    def __init__(self, graph: Graph, terminals: np.ndarray, legs: Legs,
                 balls: list[_Ball]) -> None:
        self.graph = graph
        self.fingerprint = graph.fingerprint()
        self.terminals = terminals
        self.legs = legs
        self._balls = {int(terminals[i]): ball for i, ball in enumerate(balls)}
        self._matrix = graph.adjacency_matrix()
        self._rows: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    @property
    def n(self) -> int:
        return self.graph.n

    @property
    def on_demand(self) -> int:
        """Full rows run for legs that are no candidate."""
        return len(self._rows)

    def row(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """A full Dijkstra row from node index ``i``, run when first read (an order
        has few legs that are no candidate: these rows are kept for its walk)."""
        found = self._rows.get(int(i))
        if found is None:
            found = dijkstra(self._matrix, directed=True, indices=int(i),
                             return_predecessors=True)
            self._rows[int(i)] = found
        return found

    def path(self, i: int, j: int) -> list[int]:
        """From the stored ball of ``i`` when it reached ``j``, else from that of
        ``j`` reversed (undirected: a leg is kept when either end's row found it),
        else a row run now."""
        if i != j:
            if _reached(self._balls.get(int(i)), int(j)):
                return _trace_ball(self._balls[int(i)], int(i), int(j))
            if _reached(self._balls.get(int(j)), int(i)):
                return _trace_ball(self._balls[int(j)], int(j), int(i))[::-1]
        return super().path(i, j)



def _reached(ball: _Ball | None, node: int) -> bool:
    if ball is None:
        return False
    at = int(np.searchsorted(ball.nodes, node))
    return at < ball.nodes.size and int(ball.nodes[at]) == node


def _trace_ball(ball: _Ball, i: int, j: int) -> list[int]:
    nodes = [j]
    current = j
    for _ in range(ball.nodes.size):
        current = int(ball.pred[int(np.searchsorted(ball.nodes, current))])
        nodes.append(current)
        if current == i:
            nodes.reverse()
            return nodes
    raise RuntimeError(f"the ball of node index {i} has no path to {j}")


def _batches(regions: TerminalRegions, radius: np.ndarray) -> list[np.ndarray]:
    """Terminals in batches of :data:`CANDIDATE_BATCH_ROWS` that lie close together
    (consecutive in a depth-first order of the region neighbours), so that the balls
    of a batch overlap and their union is small; the terminals of outlying radius
    (above :data:`OUTLYING_RADIUS` times the median) batched apart by radius."""
    count = radius.size
    adjacency = scipy.sparse.coo_array(
        (np.ones(regions.pairs.shape[0]), (regions.pairs[:, 0], regions.pairs[:, 1])),
        shape=(count, count)).tocsr()
    seen = np.zeros(count, dtype=bool)
    order = []
    for root in range(count):  # every component of the region graph
        if not seen[root]:
            found = depth_first_order(adjacency, root, directed=False,
                                      return_predecessors=False)
            seen[found] = True
            order.append(found)
    ordered = np.concatenate(order)
    outlying = radius[ordered] > OUTLYING_RADIUS * float(np.median(radius)) * (1 - 1e-9)
    usual, far = ordered[~outlying], ordered[outlying]
    far = far[np.argsort(radius[far], kind="stable")]
    step = CANDIDATE_BATCH_ROWS
    return [group[lo:lo + step] for group in (usual, far) for lo in range(0, group.size, step)]


def _local_rows(matrix: scipy.sparse.csr_array, sources: np.ndarray, limit: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows from ``sources`` up to ``limit``, run on the subgraph of the nodes within
    ``limit`` of some source: ``(nodes, dist, pred)`` with ``nodes`` the subgraph's
    (sorted) and ``pred`` in graph indices.  Exact up to ``limit``: a shortest path
    to a node within it only passes nodes within it."""
    near = dijkstra(matrix, directed=True, indices=sources, limit=limit, min_only=True)
    nodes = np.flatnonzero(np.isfinite(near))
    local = matrix[nodes][:, nodes]
    dist, pred = dijkstra(local, directed=True, indices=np.searchsorted(nodes, sources),
                          limit=limit, return_predecessors=True)
    return nodes, dist, np.where(pred >= 0, nodes[np.maximum(pred, 0)], -1)


def candidate_legs(graph: Graph, terminals: np.ndarray, regions: TerminalRegions,
                   deadline: Deadline | None = None) -> CandidatePaths:
    """The candidate legs of the terminals (module docstring): per terminal its
    :data:`MAX_CANDIDATES_PER_TERMINAL` nearest and its region neighbours, the rows
    run in batches of nearby terminals (:func:`_batches`), each on the subgraph its
    radius covers (:func:`_local_rows`), the deadline checked between batches."""
    started = time.perf_counter()
    terminals = np.asarray(terminals, dtype=np.int64)
    count = terminals.size
    radius = _radii(regions, count)
    neighbours = Legs.of_pairs(regions.pairs[:, 0], regions.pairs[:, 1],
                               regions.weights, count)
    position = np.full(graph.n, -1, dtype=np.int64)
    position[terminals] = np.arange(count)
    matrix = graph.adjacency_matrix()
    balls: list[_Ball] = [_Ball(np.empty(0, np.int64), np.empty(0, np.int64))] * count
    tails, heads, costs = [], [], []
    for batch in _batches(regions, radius):
        check_deadline(deadline, started, time.perf_counter(), "the candidate legs")
        limit = float(radius[batch].max()) * (1 + 1e-12)
        nodes, dist, pred = _local_rows(matrix, terminals[batch], limit)
        for r, source in enumerate(batch.tolist()):
            reached = np.flatnonzero(np.isfinite(dist[r]))
            balls[source] = _Ball(nodes[reached], pred[r, reached])
            found = position[nodes[reached]]
            hit = (found >= 0) & (found != source)
            near, near_cost = found[hit], dist[r, reached[hit]]
            kept = np.zeros(near.size, dtype=bool)
            kept[np.argsort(near_cost, kind="stable")[:MAX_CANDIDATES_PER_TERMINAL]] = True
            lo_n, hi_n = neighbours.indptr[source], neighbours.indptr[source + 1]
            kept |= np.isin(near, neighbours.heads[lo_n:hi_n])
            tails.append(np.full(int(kept.sum()), source))
            heads.append(near[kept])
            costs.append(near_cost[kept])
    legs = Legs.of_pairs(np.concatenate(tails), np.concatenate(heads),
                         np.concatenate(costs), count)
    return CandidatePaths(graph, terminals, legs, balls)
