"""A certified lower bound on the walk without the terminal matrix (Mehlhorn 1988).

The path Held-Karp bound of :mod:`~maneuver.problems.itinerary.solvers.path_lagrangian`
needs the ``(k + 2)²`` terminal matrix (thesis §3.3.4).  On an undirected graph the
same spanning trees come from the graph itself: one multi-source Dijkstra from all
terminals partitions the nodes by nearest terminal ``s(u)`` at distance ``d(u)``
(:func:`~maneuver.problems.itinerary.paths.candidate_legs.terminal_regions`), and each
edge ``(u, v)`` with ``s(u) != s(v)`` joins two terminals at weight
``d(u) + w(u, v) + d(v)``.  Call ``G'`` the graph of those joins.

**Claim: ``MST(G') <= MST(D)``**, ``D`` the complete distance network of the
terminals.  Take terminals ``s, t`` and a shortest path ``P = p_0 .. p_m`` between
them.  Where ``P`` steps from region ``s(p_a)`` into another one ``s(p_{a+1})``,
``G'`` holds a join of weight at most
``d(p_a) + w + d(p_{a+1}) <= d(s, p_a) + w + d(p_{a+1}, t) = d(s, t)`` (``d(u)`` is
the distance to the *nearest* terminal; sub-paths of a shortest path are shortest).
So ``s`` and ``t`` are linked in ``G'`` by joins no heavier than ``d(s, t)``: for
every ``x``, the joins below ``x`` connect at least what the edges of ``D`` below
``x`` connect, and a minimum spanning tree weighs ``∫ (components(x) - 1) dx``.  (The
converse also holds, every join being a real walk, so the two are equal: Mehlhorn's
theorem; only this direction is needed.)  A start-to-destination walk through every
terminal costs at least a Hamiltonian path of ``D``, a spanning tree of ``D``:
``MST(G') <= optimum``.

**Held-Karp ascent.**  For penalties ``π`` (any sign), with ``b = (1, 2, .., 2, 1)``,
``L(π) = MST(d_ij + π_i + π_j) - Σ b_i π_i <= optimum`` (the path is a tree paying
``Σ b_i π_i``).  ``L`` is unchanged when a constant is added to every ``π_i`` (a tree
has ``k + 1`` edges, ``Σ b_i = 2 (k + 1)``), so ``π`` is shifted to a minimum of 0;
then ``d_ij + π_i + π_j`` is the distance network of the graph with a pendant edge of
length ``π_i`` hung at each terminal (a leaf: no shortest path runs through it), and
the claim applied to that graph gives ``MST(G'_π) - Σ b_i π_i <= L(π) <= optimum``.
Each step is one multi-source Dijkstra and a spanning tree of ``G'_π``'s ``O(k)``
joins, instead of the ``O(k²)`` tree on the matrix.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np
from scipy.sparse import coo_array
from scipy.sparse.csgraph import minimum_spanning_tree

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.paths.candidate_legs import (
    Legs,
    TerminalRegions,
    terminal_regions,
)
from maneuver.problems.itinerary.solvers.path_lagrangian import (
    LagrangianBound,
    subgradient_ascent,
)

__all__ = ["legs_tree", "region_held_karp_bound", "region_tree"]

#: With candidate legs, the share of the bound's time their ascent takes: the rest
#: prices its penalties by a region tree (one multi-source Dijkstra).
LEGS_ASCENT_SHARE = 0.9
#: The legs' ascent may take this many times ``max_steps`` (its steps are cheap).
LEGS_STEPS_PER_REGION_STEP = 5


def region_tree(regions: TerminalRegions, count: int) -> tuple[float, np.ndarray]:
    """Weight and terminal degrees of a minimum spanning tree of ``G'`` (the joins of
    ``regions``); ``inf`` when they do not connect the ``count`` terminals.

    scipy drops zero weights as "no edge": every join is raised by one unit of its
    own scale for the tree and the ``count - 1`` units are taken off again (every
    spanning tree has that many edges, so the tree is the same)."""
    degrees = np.zeros(count, dtype=np.int64)
    if count <= 1:
        return 0.0, degrees
    if regions.weights.size == 0:
        return math.inf, degrees
    unit = max(1.0, float(regions.weights.max()))
    graph = coo_array((regions.weights + unit, (regions.pairs[:, 0], regions.pairs[:, 1])),
                      shape=(count, count)).tocsr()
    tree = minimum_spanning_tree(graph).tocoo()
    if tree.nnz != count - 1:
        return math.inf, degrees
    weights = regions.weights[_pair_index(regions, count, tree.row, tree.col)]
    np.add.at(degrees, tree.row, 1)
    np.add.at(degrees, tree.col, 1)
    return float(weights.sum()), degrees


def _pair_index(regions: TerminalRegions, count: int, rows: np.ndarray,
                cols: np.ndarray) -> np.ndarray:
    """Index in ``regions.pairs`` of each tree edge (the exact join weight, not the
    raised one: no rounding from the unit)."""
    keys = regions.pairs[:, 0] * count + regions.pairs[:, 1]
    wanted = np.minimum(rows, cols).astype(np.int64) * count + np.maximum(rows, cols)
    return np.searchsorted(keys, wanted)


def legs_tree(legs: Legs, penalties: np.ndarray) -> tuple[float, np.ndarray]:
    """Weight and degrees of a minimum spanning tree of the candidate legs under
    ``cost + π_i + π_j`` (``inf`` when the legs do not connect the terminals).

    No bound by itself (the legs are a subset of the matrix's edges, so this tree may
    weigh more than the matrix's): it only steers the ascent of
    :func:`region_held_karp_bound`, at a few milliseconds a step."""
    count = legs.indptr.size - 1
    tails = np.repeat(np.arange(count), np.diff(legs.indptr))
    upper = tails < legs.heads
    tails, heads, costs = tails[upper], legs.heads[upper], legs.costs[upper]
    weights = costs + penalties[tails] + penalties[heads]
    unit = max(1.0, float(np.abs(weights).max(initial=0.0)))
    graph = coo_array((weights + unit, (tails, heads)), shape=(count, count)).tocsr()
    tree = minimum_spanning_tree(graph).tocoo()
    degrees = np.zeros(count, dtype=np.int64)
    if tree.nnz != count - 1:
        return math.inf, degrees
    np.add.at(degrees, tree.row, 1)
    np.add.at(degrees, tree.col, 1)
    return float(tree.data.sum() - unit * (count - 1)), degrees


def _ascent(tree: Callable[[np.ndarray], tuple[float, np.ndarray]], count: int,
            upper: float, deadline: Deadline, max_steps: int) -> LagrangianBound:
    """The subgradient ascent of :mod:`~maneuver.problems.itinerary.solvers.path_lagrangian`
    over the penalised trees ``tree(π)``, ``π`` shifted to a minimum of 0 (module
    docstring)."""
    return subgradient_ascent(tree, count, upper, deadline, max_steps, shift=True)


def _region_value(graph: Graph, terminals: np.ndarray, penalties: np.ndarray) -> float:
    """``MST(G'_π) - Σ b_i π_i``: a lower bound for any ``π >= 0`` (module docstring)."""
    count = terminals.size
    weight, _ = region_tree(terminal_regions(graph, terminals, penalties), count)
    target = np.full(count, 2.0)
    target[0] = target[-1] = 1.0
    return weight - float(target @ penalties)


def region_held_karp_bound(graph: Graph, terminals: np.ndarray, upper: float,
                           deadline: Deadline, regions: TerminalRegions | None = None,
                           legs: Legs | None = None,
                           max_steps: int = 1000) -> LagrangianBound:
    """A lower bound on the start-to-destination walk through ``terminals`` (start
    first, destination last) by the ascent of the module docstring, within
    ``deadline``; ``upper``: a known walk's cost, for the Polyak step only.

    Without ``legs`` every step is the region tree (one multi-source Dijkstra).  With
    the candidate legs the ascent runs on their spanning trees (milliseconds a step)
    and only its best penalties are priced by the region tree, with those of the
    unpenalised one (``regions``, when given): the bound is the best such price, so
    each value reported is a region tree's, valid whatever steered the penalties.
    Undirected graphs only."""
    if graph.directed:
        raise ValueError("the region bound needs an undirected graph")
    terminals = np.asarray(terminals, dtype=np.int64)
    count = terminals.size
    unpenalised = [regions]  # the first step's partition, when the caller has it

    def by_regions(penalties: np.ndarray) -> tuple[float, np.ndarray]:
        found = unpenalised.pop() if unpenalised else None
        if found is None:
            found = terminal_regions(graph, terminals, penalties)
        return region_tree(found, count)

    if legs is None:
        return _ascent(by_regions, count, upper, deadline, max_steps)
    started = time.perf_counter()
    guide_deadline = _share(deadline, LEGS_ASCENT_SHARE)
    guided = _ascent(lambda penalties: legs_tree(legs, penalties), count, upper,
                     guide_deadline, max_steps * LEGS_STEPS_PER_REGION_STEP)
    plain = region_tree(regions, count)[0] if regions is not None else -math.inf
    best = LagrangianBound(plain, penalties=np.zeros(count))
    if guided.penalties is not None:
        value = _region_value(graph, terminals, guided.penalties)
        if value > best.bound:
            best = LagrangianBound(value, penalties=guided.penalties)
    best.stats = {"steps": guided.stats.get("steps", 0), "region_trees": 1 + (regions is not None),
                  "guide_bound": guided.bound, "step_factor": guided.stats.get("step_factor"),
                  "seconds": time.perf_counter() - started}
    return best


def _share(deadline: Deadline, share: float) -> Deadline:
    """A deadline ``share`` of the way to ``deadline`` (all of it when unlimited)."""
    remaining = deadline.remaining()
    if not math.isfinite(remaining):
        return deadline
    return Budget(time_limit=max(1e-3, share * remaining)).start()
