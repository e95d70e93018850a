"""An exact MILP on the metric closure of the terminals, with subtour cuts on HiGHS.

Thesis §3.3.4 reduces a mission ``(start, dest, M)`` to ordering ``M`` on the
terminal cost matrix ``C`` (see :mod:`maneuver.problems.itinerary.terminals`): a
start->dest Hamiltonian path over the terminals.  Closing it with a dummy edge
``dest -> start`` of cost 0, fixed to 1, turns it into a travelling-salesman tour,
the problem the thesis compares itself to (Concorde).  When ``start == dest`` the
two terminal copies coincide and the instance is a plain tour over
``{start} ∪ M``.

The model is the classical one of Dantzig, Fulkerson and Johnson: degree
constraints plus subtour-elimination cuts added only when violated.  When ``C`` is
symmetric there is one binary per unordered pair and every node has degree 2
(half the variables, a much stronger LP); otherwise one binary per arc with in-
and out-degree 1.  The solve runs in three phases:

1. **LP cutting planes.**  The LP relaxation is solved and cut until no subtour
   cut is violated: first every connected component of the fractional support,
   then exact minimum cuts (Stoer-Wagner, every phase cut below 2 is a cut).
2. **Reduced-cost fixing.**  With the LP bound ``LB``, its reduced costs ``r`` and
   an upper bound ``UB`` from local search, an edge with ``LB + r_e`` above the
   best improvement still possible cannot belong to a better solution: it is
   fixed to 0.  This is exact and usually removes most of the edges.
3. **Integer rounds.**  The MIP (degree constraints + cuts so far) is solved; each
   connected component of its solution gives a cut, the components are patched
   into a tour to improve ``UB``, and the MIP is solved again until its solution
   is a single tour.

HiGHS' lazy-constraint callback is not used: the loop re-solves the same model,
which HiGHS warm-starts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np
from maneuver.budget import Deadline
from maneuver.plugins.backends.highs import HighsModel, MilpStatus
from maneuver.problems.itinerary.solvers.heuristics import (
    nearest_neighbour_two_opt,
    or_opt,
    two_opt,
)
from maneuver.problems.itinerary.terminals import OrderSolution, order_cost
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["solve_closure_milp"]

_SUPPORT_EPSILON = 1e-6
_CUT_EPSILON = 1e-6


@dataclass
class _Tour:
    """The working graph: ``size`` nodes, edge or arc variables, and the bookkeeping."""

    costs: np.ndarray  # size x size, dummy edge priced 0
    symmetric: bool
    closed_by_dummy: bool  # False when start == dest (a plain tour over 0..k)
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


def _trivial(costs: np.ndarray, started: float) -> OrderSolution:
    k = costs.shape[0] - 2
    order = tuple(range(1, k + 1))
    cost = order_cost(costs, order)
    stats = {"lp_solves": 0, "mip_solves": 0, "cuts": 0, "rounds": 0,
             "fixed_by_reduced_cost": 0, "seconds": time.perf_counter() - started}
    return OrderSolution(order, cost, True, cost, stats)


def _is_round_trip(costs: np.ndarray) -> bool:
    """True when terminals 0 and k+1 are the same node (``start == dest``)."""
    last = costs.shape[0] - 1
    return bool(
        costs[0, last] == 0 and costs[last, 0] == 0
        and np.array_equal(costs[0, 1:last], costs[last, 1:last])
        and np.array_equal(costs[1:last, 0], costs[1:last, last])
    )


def _build_model(tour: _Tour, upper: np.ndarray) -> HighsModel:
    """Degree rows over the edge/arc variables (fixings from ``upper``)."""
    model = HighsModel()
    costs = tour.costs[tour.tails, tour.heads]
    lower = np.zeros(costs.size)
    if tour.closed_by_dummy:
        dummy = tour.index[tour.dest, 0]
        lower[dummy] = 1.0
        upper[dummy] = 1.0
        if not tour.symmetric:
            upper[tour.index[0, tour.dest]] = 0.0
    model.add_variables(costs.size, cost=costs, lower=lower, upper=upper, integer=True)
    size = tour.size
    variables = np.arange(costs.size)
    if tour.symmetric:
        # row v: all edges incident to v, degree 2.
        rows = np.concatenate([tour.tails, tour.heads])
        columns = np.concatenate([variables, variables])
        matrix = csr_matrix((np.ones(rows.size), (rows, columns)), shape=(size, costs.size))
        model.add_rows(2.0, 2.0, matrix.indptr[:-1], matrix.indices, matrix.data)
    else:
        rows = np.concatenate([tour.tails, size + tour.heads])  # out-degree, then in-degree
        columns = np.concatenate([variables, variables])
        matrix = csr_matrix((np.ones(rows.size), (rows, columns)), shape=(2 * size, costs.size))
        model.add_rows(1.0, 1.0, matrix.indptr[:-1], matrix.indices, matrix.data)
    return model


def _support_weights(tour: _Tour, values: np.ndarray) -> np.ndarray:
    """Symmetric matrix of ``x_ij (+ x_ji)``: the graph cuts are separated on."""
    weights = np.zeros((tour.size, tour.size))
    np.add.at(weights, (tour.tails, tour.heads), values)
    return weights + weights.T


def _components(weights: np.ndarray) -> list[np.ndarray]:
    count, labels = connected_components(csr_matrix(weights > _SUPPORT_EPSILON), directed=False)
    return [np.flatnonzero(labels == label) for label in range(count)] if count > 1 else []


def _stoer_wagner_cuts(weights: np.ndarray, threshold: float) -> list[np.ndarray]:
    """Node sets whose cut weight is below ``threshold`` (every Stoer-Wagner phase cut).

    Stoer-Wagner finds the global minimum cut, and each phase's cut is a genuine
    cut of the graph, so every phase cut under the threshold is a violated subtour
    cut: an exact separation that yields several cuts per call.
    """
    size = weights.shape[0]
    work = weights.copy()
    members: list[list[int]] = [[v] for v in range(size)]
    alive = list(range(size))
    found: list[np.ndarray] = []
    while len(alive) > 1:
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
        if cut_value < threshold - _CUT_EPSILON:
            found.append(np.array(members[t]))
        work[s, :] += work[t, :]
        work[:, s] += work[:, t]
        work[s, s] = 0.0
        members[s].extend(members[t])
        alive.remove(t)
    return found


def _subtour_rows(tour: _Tour, node_sets: list[np.ndarray], fixed_zero: np.ndarray):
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


def _add_cuts(model: HighsModel, tour: _Tour, node_sets, fixed_zero) -> int:
    rows = _subtour_rows(tour, node_sets, fixed_zero)
    if rows is None:
        return 0
    upper, starts, indices = rows
    model.add_rows(-np.inf, upper, starts, indices, np.ones(indices.size))
    return int(upper.size)


def _cycles(tour: _Tour, values: np.ndarray) -> list[list[int]]:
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


def _cycle_to_order(tour: _Tour, cycle: list[int]) -> tuple[int, ...]:
    """Read the mandatory order off a single tour (starting after terminal 0)."""
    position = cycle.index(0)
    rotated = cycle[position:] + cycle[:position]
    if tour.closed_by_dummy and rotated[1] == tour.dest:
        rotated = [0, *rotated[1:][::-1]]
    if tour.closed_by_dummy:
        return tuple(rotated[1:-1])
    return tuple(rotated[1:])


def _patch(tour: _Tour, cycles: list[list[int]]) -> list[int]:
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
            direct = costs[small[:, None], other_next[None, :]] + costs[other[None, :], small_next[:, None]]
            options = [(direct - base, False)]
            if tour.symmetric:
                crossed = costs[small[:, None], other[None, :]] + costs[small_next[:, None], other_next[None, :]]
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


def _polish(costs: np.ndarray, order: tuple[int, ...], deadline: Deadline) -> tuple[int, ...]:
    best, best_cost = order, order_cost(costs, order)
    while not deadline.expired():
        candidate = or_opt(costs, two_opt(costs, best, deadline), deadline)
        candidate_cost = order_cost(costs, candidate)
        if not candidate_cost < best_cost - 1e-12 * max(1.0, abs(best_cost)):
            break
        best, best_cost = candidate, candidate_cost
    return best


def solve_closure_milp(
    C: np.ndarray,
    deadline: Deadline,
    symmetric: bool | None = None,
    initial: OrderSolution | None = None,
) -> OrderSolution:
    """Optimal order of the mandatory terminals of ``C`` by MILP with subtour cuts.

    ``C`` is the ``(k + 2) x (k + 2)`` terminal matrix (0 = start, ``k + 1`` =
    dest).  ``symmetric`` selects the formulation (checked with ``np.allclose``
    when ``None``).  ``initial`` seeds the upper bound.  On time-out the best order
    known is returned with ``proven_optimal=False`` and the best proven bound.
    """
    started = time.perf_counter()
    costs = np.asarray(C, dtype=np.float64)
    k = costs.shape[0] - 2
    if k <= 1:
        return _trivial(costs, started)
    if symmetric is None:
        symmetric = bool(np.allclose(costs, costs.T))
    round_trip = _is_round_trip(costs)
    size = k + 1 if round_trip else k + 2
    working = costs[:size, :size].copy()
    if not round_trip:
        working[0, k + 1] = working[k + 1, 0] = 0.0
    finite = np.isfinite(working)
    working = np.where(finite, working, 0.0)
    tour = _Tour(working, symmetric, not round_trip)
    stats = {"lp_solves": 0, "mip_solves": 0, "cuts": 0, "rounds": 0, "fixed_by_reduced_cost": 0}

    # upper bound
    best = nearest_neighbour_two_opt(costs, deadline)
    if initial is not None and initial.cost < best.cost:
        best = initial
    best_order, best_cost = tuple(best.order), order_cost(costs, best.order)
    integral = bool(np.all(np.abs(costs[np.isfinite(costs)] - np.round(costs[np.isfinite(costs)])) == 0))
    step = 1.0 if integral else 0.0
    tolerance = 1e-7 * max(1.0, abs(best_cost))

    upper = finite[tour.tails, tour.heads].astype(np.float64)
    model = _build_model(tour, upper)
    fixed_zero = upper == 0.0
    fixed_one = np.zeros_like(fixed_zero)
    if tour.closed_by_dummy:
        fixed_one[tour.index[tour.dest, 0]] = True
    lower_bound = -math.inf

    def proven() -> bool:
        return lower_bound > best_cost - step + tolerance or lower_bound >= best_cost - tolerance

    def finish(is_optimal: bool) -> OrderSolution:
        stats["seconds"] = time.perf_counter() - started
        bound = best_cost if is_optimal else min(lower_bound, best_cost)
        return OrderSolution(best_order, best_cost, is_optimal, bound, stats)

    # phase 1: LP cutting planes
    reduced = None
    lp_bound = -math.inf
    while not deadline.expired():
        solution = model.solve(deadline, relax=True)
        stats["lp_solves"] += 1
        if solution.status != MilpStatus.OPTIMAL or solution.values is None:
            break
        lower_bound = max(lower_bound, solution.objective)
        weights = _support_weights(tour, solution.values)
        node_sets = _components(weights) or _stoer_wagner_cuts(weights, 2.0)
        added = _add_cuts(model, tour, node_sets, fixed_zero)
        stats["cuts"] += added
        if added == 0:
            lp_bound, reduced = solution.objective, solution.reduced_costs
            lower_bound = max(lower_bound, lp_bound)
            break
    if proven():
        return finish(True)
    if deadline.expired():
        return finish(False)

    def fix_by_reduced_cost() -> None:
        if reduced is None:
            return
        slack = best_cost - step - lp_bound + tolerance
        newly = (reduced > slack) & ~fixed_zero & ~fixed_one
        if newly.any():
            columns = np.flatnonzero(newly)
            model.set_bounds(columns, 0.0, 0.0)
            fixed_zero[columns] = True
            stats["fixed_by_reduced_cost"] += int(columns.size)

    fix_by_reduced_cost()

    # phase 3: integer rounds
    while not deadline.expired():
        stats["rounds"] += 1
        model.set_start(_order_values(tour, best_order))
        solution = model.solve(deadline)
        stats["mip_solves"] += 1
        if solution.status in (MilpStatus.INFEASIBLE, MilpStatus.OBJECTIVE_BOUND):
            lower_bound = max(lower_bound, best_cost)
            break
        if math.isfinite(solution.bound):
            lower_bound = max(lower_bound, solution.bound)
        if solution.values is None or solution.status != MilpStatus.OPTIMAL:
            break
        cycles = _cycles(tour, solution.values)
        if len(cycles) == 1:
            order = _cycle_to_order(tour, cycles[0])
            cost = order_cost(costs, order)
            if cost < best_cost:
                best_order, best_cost = order, cost
            lower_bound = max(lower_bound, min(solution.objective, best_cost))
            break
        stats["cuts"] += _add_cuts(model, tour, [np.array(c) for c in cycles], fixed_zero)
        order = _polish(costs, _cycle_to_order(tour, _patch(tour, cycles)), deadline)
        cost = order_cost(costs, order)
        if cost < best_cost:
            best_order, best_cost = order, cost
            fix_by_reduced_cost()
        if proven():
            break
    return finish(proven())


def _order_values(tour: _Tour, order: tuple[int, ...]) -> np.ndarray:
    """The 0/1 variable vector of the tour ``0, order..., (dest,) 0``."""
    sequence = [0, *order, tour.dest] if tour.closed_by_dummy else [0, *order]
    sequence.append(0)
    values = np.zeros(tour.tails.size)
    variables = tour.index[np.array(sequence[:-1]), np.array(sequence[1:])]
    values[variables] = 1.0
    return values
