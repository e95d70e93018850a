"""Subtour and blossom separation for the closure MILP (thesis §3.3.4).

The closure MILP (:mod:`maneuver.problems.itinerary.solvers.closure_milp`) adds
cuts only when violated; this module finds them on an LP or MIP solution: the
connected components of the support, exact minimum cuts (Stoer-Wagner), and
2-matching (blossom) cuts by the odd-component heuristic.  Rows are returned as
CSR arrays for any :class:`~maneuver.plugins.backends.milp.MilpModel`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from maneuver.budget import Deadline

__all__ = ["CUT_EPSILON", "SUPPORT_EPSILON", "TourGraph", "blossom_rows", "components",
           "stoer_wagner_cuts", "subtour_rows", "support_weights"]

SUPPORT_EPSILON = 1e-6
CUT_EPSILON = 1e-6


@dataclass
class TourGraph:
    """The working graph: ``size`` nodes, edge or arc variables, and the bookkeeping."""

    costs: np.ndarray  # size x size, dummy edge priced 0
    symmetric: bool
    closed_by_dummy: bool  # False when start == dest (a plain tour over 0..k)
    finite: np.ndarray  # size x size: False where the terminal matrix holds inf
    tails: np.ndarray = field(init=False)
    heads: np.ndarray = field(init=False)
    index: np.ndarray = field(init=False)  # size x size -> variable (or -1)

    def __post_init__(self) -> None:
        size = self.costs.shape[0]
        if self.symmetric:
            self.tails, self.heads = np.triu_indices(size, 1)
        else:
            grid_tails, grid_heads = np.nonzero(~np.eye(size, dtype=bool))
            self.tails, self.heads = grid_tails, grid_heads
        self.index = np.full((size, size), -1, dtype=np.int64)
        variables = np.arange(self.tails.size)
        self.index[self.tails, self.heads] = variables
        if self.symmetric:
            self.index[self.heads, self.tails] = variables

    @property
    def size(self) -> int:
        return int(self.costs.shape[0])

    @property
    def dest(self) -> int:
        return self.size - 1


def support_weights(tour: TourGraph, values: np.ndarray) -> np.ndarray:
    """Symmetric matrix of ``x_ij (+ x_ji)``: the graph cuts are separated on."""
    weights = np.zeros((tour.size, tour.size))
    np.add.at(weights, (tour.tails, tour.heads), values)
    return weights + weights.T


def components(weights: np.ndarray) -> list[np.ndarray]:
    count, labels = connected_components(csr_matrix(weights > SUPPORT_EPSILON), directed=False)
    return [np.flatnonzero(labels == label) for label in range(count)] if count > 1 else []


def stoer_wagner_cuts(weights: np.ndarray, threshold: float,
                      deadline: Deadline | None = None) -> list[np.ndarray]:
    """Node sets whose cut weight is below ``threshold`` (every Stoer-Wagner phase cut).

    Stoer-Wagner finds the global minimum cut, and each phase's cut is a genuine
    cut of the graph, so every phase cut under the threshold is a violated subtour
    cut: an exact separation that yields several cuts per call.  ``deadline``: stop
    between phases once it has passed, with the cuts found so far (a dense phase
    costs ``O(n^2)``; hundreds of them take a noticeable share of a 2 s budget).
    """
    size = weights.shape[0]
    work = weights.copy()
    members: list[list[int]] = [[v] for v in range(size)]
    alive = list(range(size))
    found: list[np.ndarray] = []
    while len(alive) > 1:
        if deadline is not None and len(alive) % 16 == 0 and deadline.expired():
            break
        active = np.array(alive)
        sub = work[np.ix_(active, active)]
        connection = sub[0].copy()
        taken = np.zeros(active.size, dtype=bool)
        taken[0] = True
        connection[0] = -np.inf
        previous, last = 0, 0
        for _ in range(active.size - 1):
            previous = last
            last = int(np.argmax(connection))
            cut_value = connection[last]
            taken[last] = True
            connection += sub[last]
            connection[taken] = -np.inf
        s, t = int(active[previous]), int(active[last])
        if cut_value < threshold - CUT_EPSILON:
            found.append(np.array(members[t]))
        work[s, :] += work[t, :]
        work[:, s] += work[:, t]
        work[s, s] = 0.0
        members[s].extend(members[t])
        alive.remove(t)
    return found


def blossom_rows(tour: TourGraph, values: np.ndarray, fixed_zero: np.ndarray):
    """Violated 2-matching (blossom) cuts by the odd-component heuristic (symmetric only).

    Each connected component ``H`` of the fractional edges, whose ``x = 1`` edges
    leaving it (the teeth ``F``) are disjoint and odd in number, violates
    ``x(E(H)) + x(F) <= |H| + (|F| - 1) / 2`` (Padberg and Hong).  These cuts close
    much of the subtour LP's gap on closures with many near-ties (terrain graphs).
    """
    size = tour.size
    fractional = (values > SUPPORT_EPSILON) & (values < 1 - SUPPORT_EPSILON)
    if not fractional.any():
        return None
    ones = np.flatnonzero(values >= 1 - SUPPORT_EPSILON)
    graph = csr_matrix((np.ones(int(fractional.sum())),
                        (tour.tails[fractional], tour.heads[fractional])), shape=(size, size))
    count, labels = connected_components(graph, directed=False)
    sizes = np.bincount(labels, minlength=count)
    starts, indices, upper, total = [], [], [], 0
    for label in np.flatnonzero(sizes >= 3):
        inside = labels == label
        teeth = ones[inside[tour.tails[ones]] != inside[tour.heads[ones]]]
        if teeth.size % 2 == 0 or teeth.size < 3:
            continue
        ends = np.concatenate([tour.tails[teeth], tour.heads[teeth]])
        if np.unique(ends).size != 2 * teeth.size:
            continue
        nodes = np.flatnonzero(inside)
        block = tour.index[np.ix_(nodes, nodes)]
        inner = block[np.triu_indices(nodes.size, 1)]
        inner = inner[~fixed_zero[inner]]
        row = np.concatenate([inner, teeth])
        bound = nodes.size + (teeth.size - 1) / 2
        if values[row].sum() <= bound + CUT_EPSILON:
            continue
        starts.append(total)
        indices.append(row)
        upper.append(bound)
        total += row.size
    if not starts:
        return None
    return np.array(upper), np.array(starts), np.concatenate(indices)


def shrunk_cuts(weights: np.ndarray, threshold: float,
                deadline: Deadline | None = None) -> list[np.ndarray]:
    """Phase cuts under ``threshold`` after contracting every edge with ``x >= 1``.

    The support graph of a near-tour has long paths of ``x = 1`` edges; contracting
    them leaves a few dozen super-nodes, where Stoer-Wagner is cheap.  Every set
    found is a real node set whose cut weight is what the contracted graph says, so
    each is a violated subtour cut.  And none is lost (Padberg and Rinaldi's first
    shrinking rule): with every degree at 2, a violated set ``S`` that splits an
    ``x = 1`` path can give that path's segment inside ``S`` to the other side
    (the segment's nodes have all their weight on the path, so the cut does not
    grow, and ``S`` cannot be the whole segment, whose cut is at least 2), until
    no such path is split: a violated set exists in the contracted graph whenever
    one exists in the support.
    """
    size = weights.shape[0]
    heavy = csr_matrix(np.triu(weights >= 1 - SUPPORT_EPSILON, 1))
    count, labels = connected_components(heavy, directed=False)
    if count <= 1 or count == size:
        return [] if count <= 1 else stoer_wagner_cuts(weights, threshold, deadline)
    groups = csr_matrix((np.ones(size), (labels, np.arange(size))), shape=(count, size))
    contracted = (groups @ csr_matrix(weights) @ groups.T).toarray()
    np.fill_diagonal(contracted, 0.0)
    members = [np.flatnonzero(labels == label) for label in range(count)]
    return [np.concatenate([members[g] for g in found])
            for found in stoer_wagner_cuts(contracted, threshold, deadline)]


def subtour_rows(tour: TourGraph, node_sets: list[np.ndarray], fixed_zero: np.ndarray):
    """CSR arrays of ``x(E(S)) <= |S| - 1`` for each set (written on its smaller side)."""
    seen: set[tuple[int, ...]] = set()
    starts, indices, upper = [], [], []
    count = 0
    everything = np.arange(tour.size)
    for nodes in node_sets:
        if nodes.size * 2 > tour.size:
            nodes = np.setdiff1d(everything, nodes)
        key = tuple(int(v) for v in np.sort(nodes))
        if len(nodes) < 2 or len(nodes) > tour.size - 2 or key in seen:
            continue
        seen.add(key)
        inner = tour.index[np.ix_(nodes, nodes)].ravel()
        inner = inner[inner >= 0]
        if tour.symmetric:
            inner = np.unique(inner)
        inner = inner[~fixed_zero[inner]]
        starts.append(count)
        indices.append(inner)
        upper.append(len(nodes) - 1.0)
        count += inner.size
    if not starts:
        return None
    return np.array(upper), np.array(starts), np.concatenate(indices)
