"""Tours of the closure MILP: reading, patching, greedy building, polishing.

Upper bounds are what make reduced-cost fixing remove edges (thesis §3.3.5: a
good incumbent prunes early); these helpers turn LP and MIP solutions of the
closure MILP into orders of the mandatory terminals.
"""

from __future__ import annotations

import math

import numpy as np

from maneuver.budget import Deadline
from maneuver.problems.itinerary.paths.terminals import order_cost
from maneuver.problems.itinerary.solvers.closure_cuts import TourGraph
from maneuver.problems.itinerary.solvers.heuristics import or_opt, two_opt
from maneuver.problems.itinerary.solvers.local_search import (
    LocalSearchSettings,
    iterated_local_search,
)

#: Above this many mandatory terminals :func:`polish` uses the neighbour-list descent
#: (``O(1)`` move prices) instead of the exhaustive ``O(k²)``-per-move 2-opt: at
#: |M| = 700 the exhaustive one took a sixth of a proof's time.
NEIGHBOUR_DESCENT_FROM = 100

__all__ = ["cycle_to_order", "cycles_of", "greedy_tour", "patch_cycles", "polish"]


def cycles_of(tour: TourGraph, values: np.ndarray) -> list[list[int]]:
    """The cycles of an integer solution, each as a node list in travel order."""
    chosen = np.flatnonzero(values > 0.5)
    successors: list[list[int]] = [[] for _ in range(tour.size)]
    for variable in chosen:
        tail, head = int(tour.tails[variable]), int(tour.heads[variable])
        successors[tail].append(head)
        if tour.symmetric:
            successors[head].append(tail)
    seen = np.zeros(tour.size, dtype=bool)
    cycles = []
    for begin in range(tour.size):
        if seen[begin]:
            continue
        cycle, previous, node = [begin], -1, begin
        seen[begin] = True
        while True:
            options = [n for n in successors[node] if n != previous] or successors[node]
            following = options[0]
            if following == begin or seen[following]:
                break
            cycle.append(following)
            seen[following] = True
            previous, node = node, following
        cycles.append(cycle)
    return cycles


def cycle_to_order(tour: TourGraph, cycle: list[int]) -> tuple[int, ...]:
    """Read the mandatory order off a single tour (starting after terminal 0)."""
    position = cycle.index(0)
    rotated = cycle[position:] + cycle[:position]
    if tour.closed_by_dummy and rotated[1] == tour.dest:
        rotated = [0, *rotated[1:][::-1]]
    if tour.closed_by_dummy:
        return tuple(rotated[1:-1])
    return tuple(rotated[1:])


def patch_cycles(tour: TourGraph, cycles: list[list[int]]) -> list[int]:
    """Merge cycles into one tour by the cheapest 2-exchanges (never drops the dummy)."""
    costs = tour.costs
    pieces = [list(c) for c in cycles]
    while len(pieces) > 1:
        pieces.sort(key=len)
        small = np.array(pieces[0])
        best = (math.inf, 0, 0, 0, False)
        for other_index in range(1, len(pieces)):
            other = np.array(pieces[other_index])
            small_next, other_next = np.roll(small, -1), np.roll(other, -1)
            base = costs[small, small_next][:, None] + costs[other, other_next][None, :]
            direct = (costs[small[:, None], other_next[None, :]]
                      + costs[other[None, :], small_next[:, None]])
            options = [(direct - base, False)]
            if tour.symmetric:
                crossed = (costs[small[:, None], other[None, :]]
                           + costs[small_next[:, None], other_next[None, :]])
                options.append((crossed - base, True))
            for delta, reverse in options:
                if tour.closed_by_dummy:
                    delta = delta.copy()
                    delta[(small == tour.dest) & (small_next == 0), :] = np.inf
                    delta[:, (other == tour.dest) & (other_next == 0)] = np.inf
                    if tour.symmetric:
                        delta[(small == 0) & (small_next == tour.dest), :] = np.inf
                        delta[:, (other == 0) & (other_next == tour.dest)] = np.inf
                flat = int(np.argmin(delta))
                if delta.flat[flat] < best[0]:
                    i, j = divmod(flat, other.size)
                    best = (float(delta.flat[flat]), other_index, i, j, reverse)
        _, other_index, i, j, reverse = best
        other = pieces[other_index]
        small_list = pieces[0]
        # small: ... a=small[i], a'=small[i+1] ...; other: b=other[j], b'=other[j+1]
        after_a = small_list[i + 1:] + small_list[: i + 1]  # starts at a', ends at a
        after_b = other[j + 1:] + other[: j + 1]  # starts at b', ends at b
        # direct: a -> b' ... b -> a';  crossed (symmetric): a -> b ... b' -> a'.
        merged = after_a + (after_b[::-1] if reverse else after_b)
        pieces = [merged] + [p for index, p in enumerate(pieces) if index not in (0, other_index)]
    return pieces[0]


def polish(costs: np.ndarray, order: tuple[int, ...], deadline: Deadline) -> tuple[int, ...]:
    """2-opt and or-opt in turn until neither improves (the heuristics module's moves;
    on many terminals the local search's neighbour-list descent, no kick)."""
    if costs.shape[0] - 2 > NEIGHBOUR_DESCENT_FROM:
        return iterated_local_search(costs, order, deadline,
                                     LocalSearchSettings(max_kicks=0)).order
    best, best_cost = order, order_cost(costs, order)
    while not deadline.expired():
        candidate = or_opt(costs, two_opt(costs, best, deadline), deadline)
        candidate_cost = order_cost(costs, candidate)
        if not candidate_cost < best_cost - 1e-12 * max(1.0, abs(best_cost)):
            break
        best, best_cost = candidate, candidate_cost
    return best


def greedy_tour(tour: TourGraph, key: np.ndarray, usable: np.ndarray) -> list[int] | None:
    """Greedy edge (arc) insertion in ``key`` order into one Hamiltonian cycle.

    Sorted by LP reduced cost this is the classical "LP greedy" upper bound: the
    support of the cut LP is nearly a tour, and the greedy completes it.
    """
    size = tour.size
    parent = list(range(size))

    def find(node: int) -> int:
        while parent[node] != node:
            parent[node] = parent[parent[node]]
            node = parent[node]
        return node

    out_degree, in_degree = [0] * size, [0] * size
    successors: list[list[int]] = [[] for _ in range(size)]
    limit = 2 if tour.symmetric else 1
    chosen = 0

    def take(tail: int, head: int) -> None:
        parent[find(tail)] = find(head)
        successors[tail].append(head)
        out_degree[tail] += 1
        if tour.symmetric:
            successors[head].append(tail)
            out_degree[head] += 1
        else:
            in_degree[head] += 1

    if tour.closed_by_dummy:
        take(tour.dest, 0)
        chosen = 1
    degree_in = out_degree if tour.symmetric else in_degree
    for variable in np.argsort(key, kind="stable"):
        if not usable[variable]:
            continue
        tail, head = int(tour.tails[variable]), int(tour.heads[variable])
        if out_degree[tail] < limit and degree_in[head] < limit and find(tail) != find(head):
            take(tail, head)
            chosen += 1
            if chosen == size - 1:
                break
    if chosen != size - 1:
        return None
    if tour.symmetric:
        begin = next(v for v in range(size) if out_degree[v] < 2)
    else:
        begin = next(v for v in range(size) if in_degree[v] == 0)
    path, previous, node = [begin], -1, begin
    while len(path) < size:
        following = next(n for n in successors[node] if n != previous)
        path.append(following)
        previous, node = node, following
    return path
