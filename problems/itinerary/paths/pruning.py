"""Arcs on no shortest path, found from a few rows and dropped (thesis §3.3.4).

A mission with hundreds of terminals on a dense graph runs hundreds of Dijkstra
rows, and on such a graph most arcs lie on no shortest path at all: with integer
weights ``1..100`` and ``p = 0.1`` on 1000 nodes, about 90 % of them.  An arc ``u -> v``
of weight ``w`` is on no shortest path when some walk from ``u`` to ``v`` is
strictly shorter than ``w`` (a subpath of a shortest path is a shortest path), and
the rows of a few sources ``s`` already hold such walks: ``u -> s -> v`` costs
``d(u, s) + d(s, v)``.  Dropping every arc beaten that way leaves every shortest
path of the graph in place, so every later row has the same distances on the
smaller graph and runs several times faster (its predecessors may pick another
shortest path among equal-cost ones).  Only *strictly* beaten arcs go: two arcs
that tie could each be "beaten" through the other.

Floating-point sums are not exact, so "strictly" carries a margin: an arc goes only
when it loses by more than the rounding of any sum along a path of at most ``n``
arcs could account for (:func:`rounding_margin`).  Then no path Dijkstra could
return in floating point (the least rounded sum over all paths) uses a dropped arc,
and the distances are the same down to the last bit, which the row memo and the
all-pairs table rely on.  With integer weights the margin is far below 1 and the
rule is the exact one.

Undirected graphs get ``d(u, s)`` from the forward row of ``s``; directed graphs
need backward rows (the caller runs them on the reversed graph).  A bound from more
rows drops more arcs, and rows run on the kept arcs are the whole graph's, so
:func:`prune` may run again over what an earlier pruning kept.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import scipy.sparse

from maneuver.problems.itinerary.model import Graph

__all__ = ["PRUNE_MAX_KEPT", "PRUNE_MIN_DEGREE", "PRUNE_MIN_ROWS", "PRUNE_SOURCES",
           "REPRUNE_ROWS", "KeptArcs", "beaten_bound", "prune", "rounding_margin",
           "worth_pruning", "worth_using"]

#: Rows the first bound is taken from.  On the dense 1000-node graph 8 rows keep
#: 15.8 % of the arcs, 16 rows about 15 %, 64 rows 11.9 % (all rows: 10.4 %); these
#: rows run on the whole graph, at several times the cost of a later one, so few are
#: taken, and the second pruning (:data:`REPRUNE_ROWS`) gets more rows for free.
PRUNE_SOURCES = 16
#: Arcs per node below which no pruning is tried.  Road and terrain graphs (2 to 6
#: arcs per node) keep over 98 % of their arcs, random graphs with 7 keep 98 %,
#: with 12 between 75 and 98 %, with 32 about a third.
PRUNE_MIN_DEGREE = 10
#: Rows still to run, beyond the :data:`PRUNE_SOURCES` ones, below which the pruning
#: is not tried: on the dense 1000-node graph the bound costs about as much as 10
#: rows and saves about 60 % of each later one; on a graph where it saves nothing
#: (:data:`PRUNE_MAX_KEPT`) its cost stays a few per cent of the rows it was tried for.
PRUNE_MIN_ROWS = 4 * PRUNE_SOURCES
#: Largest share of the arcs the smaller graph may keep to be used: above it the
#: later rows would barely get faster.
PRUNE_MAX_KEPT = 0.8
#: Rows held when an undirected graph is pruned once more, from all of them, over the
#: arcs kept: on the dense 1000-node graph 128 rows take the arcs from 15.0 % down to
#: 11.7 %, and the later rows run about 10 % faster, for a few milliseconds.
REPRUNE_ROWS = 8 * PRUNE_SOURCES


def worth_pruning(graph: Graph, remaining: int) -> bool:
    """Whether to drop arcs before ``remaining`` more rows run (the rows the bound is
    taken from not counted)."""
    arcs = graph.out_indices.size
    return graph.n > 0 and arcs >= PRUNE_MIN_DEGREE * graph.n and remaining >= PRUNE_MIN_ROWS


def rounding_margin(n: int) -> float:
    """Relative slack an arc must lose by to be dropped on an ``n``-node graph.

    The rounded sum along a path of ``L <= n`` arcs (nonnegative weights) is within
    ``L·u·c`` of its exact cost ``c`` (``u = eps / 2``, the unit roundoff).  Replacing
    a dropped arc on a path ``P`` by the walk that beats it gives a walk of up to
    ``2n`` arcs that is exactly cheaper by the arc's loss; when the loss exceeds
    ``3n·u`` times the cost of ``P`` plus the rounding of the bound itself, the
    replacement's rounded sum is strictly below ``P``'s, so ``P`` is never the one
    Dijkstra returns.  Four times ``(n + 1)·eps`` covers all of it with room left.
    """
    return 4.0 * (n + 1) * float(np.finfo(np.float64).eps)


def _largest_finite(rows: Sequence[np.ndarray]) -> float:
    largest = 0.0
    for row in rows:
        finite = row[np.isfinite(row)]
        if finite.size:
            largest = max(largest, float(finite.max()))
    return largest


def beaten_bound(tails: np.ndarray, heads: np.ndarray, into: Sequence[np.ndarray],
                 out_of: Sequence[np.ndarray]) -> np.ndarray:
    """``min over s of into_s[tail] + out_of_s[head]`` per arc: the cost of the
    cheapest walk ``tail -> s -> head`` (``into_s[u] = d(u, s)``, ``out_of_s[v] = d(s, v)``).

    One source at a time, so memory stays at a few arrays of one entry per arc."""
    bound = np.full(tails.size, np.inf)
    through = np.empty(tails.size)
    for back, forward in zip(into, out_of, strict=True):
        np.add(back[tails], forward[heads], out=through)
        np.minimum(bound, through, out=bound)
    return bound


@dataclass(frozen=True)
class KeptArcs:
    """The arcs left after pruning, as edges (each undirected edge once, like
    :attr:`Graph.edge_tails <maneuver.problems.itinerary.model.Graph.edge_tails>`)."""

    n: int
    directed: bool
    tails: np.ndarray
    heads: np.ndarray
    weights: np.ndarray

    @property
    def count(self) -> int:
        """Arcs (both directions of an undirected edge)."""
        return int(self.tails.size * (1 if self.directed else 2))

    def matrix(self) -> scipy.sparse.csr_array:
        """The ``n x n`` arc matrix, laid out like ``Graph.adjacency_matrix`` (zero
        weights as explicit entries, which ``scipy.sparse.csgraph`` reads as arcs)."""
        tails, heads, weights = self.tails, self.heads, self.weights
        if not self.directed:
            tails, heads = np.concatenate([tails, heads]), np.concatenate([heads, tails])
            weights = np.concatenate([weights, weights])
        order = np.lexsort((heads, tails))
        indptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(np.bincount(tails, minlength=self.n), out=indptr[1:])
        return scipy.sparse.csr_array((weights[order], heads[order], indptr),
                                      shape=(self.n, self.n))


def prune(graph: Graph, into: Sequence[np.ndarray], out_of: Sequence[np.ndarray],
          within: KeptArcs | None = None) -> KeptArcs:
    """The arcs of ``within`` (the whole graph when ``None``) that no walk through a
    source beats.

    ``into[i]``/``out_of[i]``: the graph's distances to and from source ``i`` (the same
    forward row twice on an undirected graph).  The rows must be the whole graph's
    (rows computed on kept arcs are: they have the same distances), so an arc beaten
    once stays beaten and a second pruning with more rows only drops more.
    """
    if within is None:
        tails, heads, weights = graph.edge_tails, graph.edge_heads, graph.edge_weights
    else:
        tails, heads, weights = within.tails, within.heads, within.weights
    bound = beaten_bound(tails, heads, into, out_of)
    reach = _largest_finite(into) + _largest_finite(out_of)
    keep = ~(weights > bound + rounding_margin(graph.n) * (bound + reach))  # inf: kept
    return KeptArcs(graph.n, graph.directed, tails[keep], heads[keep], weights[keep])


def worth_using(graph: Graph, kept: KeptArcs) -> bool:
    """Whether the later rows should run on ``kept`` (:data:`PRUNE_MAX_KEPT`)."""
    return kept.count <= PRUNE_MAX_KEPT * graph.out_indices.size
