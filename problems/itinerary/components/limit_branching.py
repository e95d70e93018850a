"""Walks within crossing limits, exactly: branching on the edges a walk crosses too
often, with the terminal ordering of thesis §3.3.4 as the relaxation.

Why: crossing limits (route constraints, §7.2) cannot be expressed on the terminal
matrix, and the flow model (§3.2.1.2) that expresses them finds no walk within
seconds on 1,000-node terrains.  But the closure optimum is a lower bound, and when
its walk breaks a limit it does so on a few edges.  A node of this search says, for
some edges, how often and which way the walk crosses them (``uses``; each crossing
``u -> v`` becomes a terminal entered at ``u``, left at ``v``, costing the edge) and
that it crosses them nowhere else (the edges are removed from the graph the
shortest paths run on).  Its relaxation, the ordering of the mandatory nodes and
those crossings on that graph (Held-Karp, or the closure MILP above 12 terminals),
is exact for the walks of the node with every other limit dropped: a lower bound.
Branching on an edge ``e`` the node's walk crosses too often makes one child per
multiset of at most ``limit(e)`` oriented crossings, which together hold every walk
within the limits, each exactly once.  Best first, the first node whose walk keeps
every limit is optimal; out of time, the best such walk seen is returned with the
least bound still open.  Edges with a limit above :data:`MOST_BRANCHED_LIMIT` are
not branched on (their children multiply): the caller then falls back to the flow
model.
"""

from __future__ import annotations

import heapq
import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from maneuver.budget import Deadline
from maneuver.plugins.backends.milp import MilpBackend
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.path_table import OutOfTime
from maneuver.problems.itinerary.paths.terminal_paths import TerminalPaths
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.problems.itinerary.solvers.held_karp import held_karp

__all__ = ["LimitOutcome", "solve_within_limits"]

#: Largest limit of an edge this search branches on (1 or 2 crossings).
MOST_BRANCHED_LIMIT = 2
#: Largest number of ordered terminals solved by Held-Karp in a relaxation.
EXACT_ORDER_UP_TO = 12


@dataclass
class LimitOutcome:
    """``path`` (node indices of the routing graph) within every limit, or ``None``;
    ``cost``; ``proven_optimal``; ``bound`` (every walk within the limits costs at
    least this; ``inf``: none exists); ``unsupported``: an edge's limit was above
    :data:`MOST_BRANCHED_LIMIT` (nothing proven); ``nodes``: relaxations solved."""

    path: list[int] | None
    cost: float
    proven_optimal: bool
    bound: float
    unsupported: bool = False
    nodes: int = 0


@dataclass(order=True)
class _Node:
    bound: float
    serial: int
    removed: frozenset[int] = field(compare=False)
    uses: tuple[tuple[int, bool], ...] = field(compare=False)
    walk: list[int] = field(compare=False)


class _Search:
    """One mission's search: its routing graph, limits, terminals and budget."""

    def __init__(self, mission: Mission, deadline: Deadline, backend: MilpBackend) -> None:
        self.routing = mission.routing
        self.graph = mission.routing.graph
        self.limits = mission.routing.edge_limits
        self.start, self.dest = mission.start_index, mission.dest_index
        self.required = [int(v) for v in mission.required_indices]
        self.deadline, self.backend = deadline, backend
        self.serial = itertools.count()
        self.nodes = 0
        self.incomplete = False
        """A relaxation was cut short by the budget: nothing may be claimed proven."""

    def relax(self, removed: frozenset[int], uses: tuple[tuple[int, bool], ...]
              ) -> _Node | None:
        """The node's relaxation; ``None`` when it holds no walk (or time ran out)."""
        graph = self.graph
        keep = np.ones(graph.m, dtype=bool)
        keep[list(removed)] = False
        rest = Graph.from_arrays(graph.node_ids, graph.edge_tails[keep],
                                 graph.edge_heads[keep], graph.edge_weights[keep],
                                 directed=graph.directed)
        ends = [(int(graph.edge_tails[e]), int(graph.edge_heads[e])) if forward
                else (int(graph.edge_heads[e]), int(graph.edge_tails[e]))
                for e, forward in uses]
        entries = [self.start, *self.required, *(a for a, _ in ends), self.dest]
        exits = [self.start, *self.required, *(b for _, b in ends), self.dest]
        extra = np.zeros(len(entries))
        extra[1 + len(self.required):-1] = [float(graph.edge_weights[e]) for e, _ in uses]
        table = TerminalPaths(rest)
        try:
            table.compute(sorted(set(exits)), self.deadline)
        except OutOfTime:
            self.incomplete = True
            return None
        costs = table.costs(np.array(exits), np.array(entries)) + extra[None, :]
        np.fill_diagonal(costs, 0.0)
        self.nodes += 1
        order, bound = self._order(costs)
        if order is None or not math.isfinite(bound):
            return None
        walk, at = [self.start], self.start
        for terminal in (*order, len(entries) - 1):
            walk.extend(table.path(at, entries[terminal])[1:])
            if exits[terminal] != entries[terminal]:  # an oriented crossing of an edge
                walk.append(exits[terminal])
            at = exits[terminal]
        return _Node(bound, next(self.serial), removed, uses, walk)

    def _order(self, costs: np.ndarray) -> tuple[tuple[int, ...] | None, float]:
        """An optimal order of the terminals of ``costs`` and its cost (``None``: no
        proven optimum within the budget)."""
        finite = np.isfinite(costs)
        if not finite[0].any() or not finite[:, -1].any():
            return None, math.inf
        # the solvers take finite matrices: an unreachable pair costs more than any
        # order of reachable ones, so an optimum that uses one means there is none
        unreachable = float(np.abs(costs[finite]).max(initial=0.0)) * costs.shape[0] + 1.0
        matrix = np.where(finite, costs, unreachable)
        if matrix.shape[0] - 2 <= EXACT_ORDER_UP_TO:
            solution = held_karp(matrix, self.deadline)
        else:
            solution = solve_closure_milp(matrix, self.deadline, self.backend)
        if not solution.proven_optimal:
            self.incomplete = True
            return None, math.inf
        if solution.cost >= unreachable:
            return None, math.inf
        return tuple(solution.order), float(solution.cost)

    def children(self, node: _Node, edge: int) -> list[_Node]:
        """One child per multiset of at most ``limit(edge)`` oriented crossings."""
        limit = int(self.limits[edge])
        ways = (True,) if self.graph.directed else (True, False)
        found = []
        for count in range(limit + 1):
            for chosen in itertools.combinations_with_replacement(ways, count):
                child = self.relax(node.removed | {edge},
                                   node.uses + tuple((edge, way) for way in chosen))
                if child is not None:
                    found.append(child)
        return found


def solve_within_limits(mission: Mission, deadline: Deadline, backend: MilpBackend,
                        root_walk: list[int], root_bound: float) -> LimitOutcome:
    """The cheapest walk of ``mission`` within its crossing limits, by best-first
    branching from the closure optimum (``root_walk``, ``root_bound``: its walk and
    cost, the root relaxation already solved by the caller)."""
    search = _Search(mission, deadline, backend)
    limits = search.limits
    heap = [_Node(root_bound, next(search.serial), frozenset(), (), root_walk)]
    best: tuple[list[int], float] | None = None
    while heap:
        node = heap[0]
        if best is not None and best[1] <= node.bound + 1e-9 * max(1.0, abs(best[1])):
            break
        if deadline.expired():
            break
        heapq.heappop(heap)
        counts = search.routing.crossing_counts(node.walk)
        over = np.flatnonzero(counts > limits)
        if over.size == 0:
            cost = float(counts @ search.graph.edge_weights)
            if best is None or cost < best[1]:
                best = (node.walk, cost)
            continue
        edge = int(over[np.argmax(counts[over] - limits[over])])
        if limits[edge] > MOST_BRANCHED_LIMIT:
            return LimitOutcome(None, math.inf, False, node.bound, True, search.nodes)
        for child in search.children(node, edge):
            heapq.heappush(heap, child)
    return _outcome(search, heap, best)


def _outcome(search: _Search, heap: list[_Node],
             best: tuple[list[int], float] | None) -> LimitOutcome:
    """What the search proved: the least open bound, the best walk within the limits;
    nothing proven when a relaxation was cut short by the budget."""
    complete = not search.incomplete
    bound = heap[0].bound if heap else math.inf
    if best is None:
        infeasible = complete and not heap
        return LimitOutcome(None, math.inf, infeasible, bound if complete else -math.inf,
                            nodes=search.nodes)
    proven = complete and best[1] <= bound + 1e-9 * max(1.0, abs(best[1]))
    return LimitOutcome(best[0], best[1], proven,
                        min(bound, best[1]) if complete else -math.inf, nodes=search.nodes)
