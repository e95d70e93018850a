"""An exact MILP on the metric closure of the terminals, with subtour cuts.

Thesis §3.3.4 reduces a mission ``(start, dest, M)`` to ordering ``M`` on the
terminal cost matrix ``C`` (see :mod:`maneuver.problems.itinerary.paths.terminals`): a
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

1. **LP cutting planes.**  The LP relaxation is solved and cut until no cut is
   violated: first every connected component of the fractional support, then
   exact minimum cuts (Stoer-Wagner: every phase cut below 2 is a violated subtour
   cut), then, for the symmetric model, blossom cuts by the odd-component
   heuristic (:mod:`~maneuver.problems.itinerary.solvers.closure_cuts`).
2. **Upper bound and reduced-cost fixing.**  Nearest neighbour + 2-opt/or-opt
   gives a first ``UB``; greedy tours keyed by the LP's reduced costs, polished
   by the same moves, usually improve it to within a fraction of a percent.  With
   the LP bound ``LB`` and reduced costs ``r``, an edge with ``LB + r_e`` above
   the best improvement still possible cannot belong to a better solution: it is
   fixed to 0.  This is exact and removes most of the edges.
3. **Integer rounds.**  The MIP (degree constraints + cuts so far) is solved; each
   connected component of its solution gives a cut, the components are patched
   into a tour to improve ``UB``, the LP is re-tightened (more cuts, a better
   ``LB``, more fixing) and the MIP is solved again, until its solution is a
   single tour or ``LB`` meets ``UB``.

The model lives on the MILP backend the stack names (the
:class:`~maneuver.plugins.backends.milp.MilpBackend` interface; HiGHS by default).
Phase 2 needs the backend's ``lp_duals`` capability (reduced costs); without them
this function stays exact, only slower (no fixing, no LP-guided tours), which its
tests check.  The registered ``closure_milp`` and ``auto`` solvers require
``lp_duals`` all the same: the many-node sizes they are chosen for (Table B of
docs/benchmarks.md) depend on the fixing.  No lazy-
constraint callback is used: the loop adds rows to the same model and re-solves it
(on HiGHS, the LP from its last basis).  With integer costs a better solution is at
least 1 cheaper, which both the fixing and the proof use.
"""

from __future__ import annotations

import math
import time

import numpy as np
from scipy.sparse import csr_matrix

from maneuver.budget import Deadline
from maneuver.plugins.backends.milp import MilpBackend, MilpModel, MilpStatus
from maneuver.problems.itinerary.paths.terminals import OrderSolution, order_cost
from maneuver.problems.itinerary.solvers.bounds import instant_lower_bound
from maneuver.problems.itinerary.solvers.closure_cuts import (
    TourGraph,
    blossom_rows,
    components,
    shrunk_cuts,
    subtour_rows,
    support_weights,
)
from maneuver.problems.itinerary.solvers.closure_tours import (
    cycle_to_order,
    cycles_of,
    greedy_tour,
    patch_cycles,
    polish,
)
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt

__all__ = ["solve_closure_milp"]

SUPPORT_EPSILON = 1e-6
CUT_EPSILON = 1e-6
#: Cheapest edges per terminal in the first LPs (the others are priced in).
CANDIDATES = 12
#: LP rounds without a real rise of the bound before the cut loop gives up.
STALL_ROUNDS = 4


def backend_prices(backend: MilpBackend) -> bool:
    """Whether the backend returns reduced costs (capability ``lp_duals``)."""
    return "lp_duals" in tuple(getattr(backend, "capabilities", ()))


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


def _build_model(backend: MilpBackend, tour: TourGraph, upper: np.ndarray) -> MilpModel:
    """Degree rows over the edge/arc variables (fixings from ``upper``)."""
    model = backend.new_model()
    costs = tour.costs[tour.tails, tour.heads]
    lower = np.zeros(costs.size)
    if tour.closed_by_dummy:
        dummy = tour.index[tour.dest, 0]
        lower[dummy] = 1.0
        upper[dummy] = 1.0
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


def _add_cuts(model: MilpModel, tour: TourGraph, node_sets, fixed_zero) -> int:
    rows = subtour_rows(tour, node_sets, fixed_zero)
    if rows is None:
        return 0
    upper, starts, indices = rows
    model.add_rows(-np.inf, upper, starts, indices, np.ones(indices.size))
    return int(upper.size)


def cost_granularity(values: np.ndarray, max_decimals: int = 4) -> float:
    """The largest ``10^-d`` (``d <= max_decimals``) of which every value is a multiple,
    up to floating-point error in sums of weights; ``0.0`` when there is none.

    Every tour costs a sum of such values, so two tour costs that differ differ by at
    least that step: the proof may stop as soon as the gap is below it.
    """
    for decimals in range(max_decimals + 1):
        scaled = values * 10.0**decimals
        if np.all(np.abs(scaled - np.round(scaled)) <= 1e-9 * np.maximum(1.0, np.abs(scaled))):
            return 10.0**-decimals
    return 0.0


class _ClosureSolver:
    """The state of one solve: model, bounds, fixings, counters (see module docstring)."""

    def __init__(self, costs: np.ndarray, tour: TourGraph, deadline: Deadline,
                 initial: OrderSolution | None, backend: MilpBackend) -> None:
        self.costs, self.tour, self.deadline = costs, tour, deadline
        self.stats = {"lp_solves": 0, "mip_solves": 0, "cuts": 0, "rounds": 0,
                      "fixed_by_reduced_cost": 0}
        # a caller's incumbent (a local search's) replaces the quick heuristic, which
        # would take seconds on hundreds of terminals.
        if initial is not None and len(initial.order) == costs.shape[0] - 2:
            best = initial
        else:
            best = nearest_neighbour_two_opt(costs, deadline)
        self.best_order = tuple(int(t) for t in best.order)
        self.best_cost = order_cost(costs, self.best_order)
        # costs on a grid of 10^-d (integers, or weights given to d decimals): a better
        # solution is then at least one grid step cheaper.
        self.step = cost_granularity(costs[np.isfinite(costs)])
        self.tolerance = 1e-7 * max(1.0, abs(self.best_cost))
        self.usable = tour.finite[tour.tails, tour.heads].copy()
        if tour.closed_by_dummy and not tour.symmetric:
            self.usable[tour.index[0, tour.dest]] = False  # with dest -> 0, a 2-cycle
        self.prices = backend_prices(backend)
        self.parked = self._parked_edges() if self.prices else np.zeros_like(self.usable)
        self.model = _build_model(backend, tour, (self.usable & ~self.parked).astype(np.float64))
        self.fixed_zero = ~self.usable
        self.fixed_one = np.zeros_like(self.fixed_zero)
        if tour.closed_by_dummy:
            self.fixed_one[tour.index[tour.dest, 0]] = True
        # anytime: until an LP round finishes, the O(k²) bound is the one reported
        self.lower_bound = instant_lower_bound(costs)
        self.random = np.random.default_rng(0)

    def _parked_edges(self) -> np.ndarray:
        """Edges left out of the first LPs (upper bound 0): all but each terminal's
        :data:`CANDIDATES` cheapest and the incumbent's.  Their reduced costs price
        them: the LP bound is corrected by every negative one (still a valid bound),
        and those are let back in until none is left, when the restricted LP's value
        is the full LP's.  Only on models with many edges."""
        tour = self.tour
        size = tour.size
        parked = self.usable.copy()
        if size <= 2 * CANDIDATES:
            return np.zeros_like(parked)
        masked = np.where(tour.finite, tour.costs, np.inf)
        np.fill_diagonal(masked, np.inf)
        nearest = np.argpartition(masked, CANDIDATES, axis=1)[:, :CANDIDATES]
        rows = np.repeat(np.arange(size), CANDIDATES)
        keep = tour.index[rows, nearest.ravel()]
        parked[keep[keep >= 0]] = False
        if tour.symmetric is False:
            keep = tour.index[nearest.ravel(), rows]
            parked[keep[keep >= 0]] = False
        sequence = [0, *self.best_order, self.costs.shape[0] - 1]
        if size == self.costs.shape[0]:  # closed by the dummy edge dest -> 0
            sequence.append(0)
        else:  # a round trip: terminal k + 1 is terminal 0
            sequence[-1] = 0
        edges = tour.index[sequence[:-1], sequence[1:]]
        parked[edges[edges >= 0]] = False
        if tour.closed_by_dummy:
            parked[tour.index[tour.dest, 0]] = False
        return parked

    def priced_bound(self, objective: float, reduced: np.ndarray | None) -> float:
        """A valid lower bound from a restricted LP: its value plus every negative
        reduced cost of a parked edge (a dual solution of the full LP)."""
        if not self.parked.any():
            return objective
        if reduced is None:
            return -math.inf
        return objective + float(np.minimum(reduced[self.parked], 0.0).sum())

    def unpark(self, columns: np.ndarray) -> None:
        if columns.size:
            self.model.set_bounds(columns, 0.0, 1.0)
            self.parked[columns] = False
            self.stats["priced_in"] = self.stats.get("priced_in", 0) + int(columns.size)

    def proven(self) -> bool:
        gap = self.best_cost - self.lower_bound
        return gap <= self.tolerance or gap < self.step - self.tolerance

    def offer(self, order: tuple[int, ...]) -> bool:
        cost = order_cost(self.costs, order)
        if cost < self.best_cost:
            self.best_order, self.best_cost = order, cost
            return True
        return False

    def cut_loop(self) -> bool:
        """LP rounds until no subtour cut is violated (or the bound stalls: tailing-off
        rounds cost more than the MIP gains from them); then fix and seek a better
        tour.  False when the LP could not be solved within the budget."""
        history: list[float] = []
        while not self.deadline.expired():
            begun = time.perf_counter()
            solution = self.model.solve(self.deadline, relax=True)
            self._time("lp_seconds", begun)
            self.stats["lp_solves"] += 1
            if solution.status != MilpStatus.OPTIMAL or solution.values is None:
                return False
            bound = self.priced_bound(solution.objective, solution.reduced_costs)
            self.lower_bound = max(self.lower_bound, bound)
            history.append(bound)
            begun = time.perf_counter()
            added = self._separate(solution.values)
            self._time("separation_seconds", begun)
            if added and not self._stalled(history):
                continue
            if self.parked.any() and solution.reduced_costs is not None:
                tolerance = 1e-9 * max(1.0, abs(solution.objective))
                negative = np.flatnonzero(self.parked
                                          & (solution.reduced_costs < -tolerance))
                if negative.size:
                    self.unpark(negative)
                    continue
            if added:
                self.stats["stalled_cut_loops"] = self.stats.get("stalled_cut_loops", 0) + 1
            if solution.reduced_costs is not None:
                begun = time.perf_counter()
                self.lp_greedy(solution.values, solution.reduced_costs)
                self._time("greedy_seconds", begun)
                self.fix(bound, solution.reduced_costs)
            return True
        return False

    def _separate(self, values: np.ndarray) -> int:
        """Subtour cuts violated by the LP point (components, else Stoer-Wagner on the
        support with its ``x = 1`` edges shrunk: exact, see
        :func:`~maneuver.problems.itinerary.solvers.closure_cuts.shrunk_cuts`), else
        blossom rows on a symmetric model: how many were added."""
        weights = support_weights(self.tour, values)
        node_sets = components(weights) or shrunk_cuts(weights, 2.0, self.deadline)
        added = _add_cuts(self.model, self.tour, node_sets, self.fixed_zero)
        if added == 0 and self.tour.symmetric:
            rows = blossom_rows(self.tour, values, self.fixed_zero)
            if rows is not None:
                upper, starts, indices = rows
                self.model.add_rows(-np.inf, upper, starts, indices, np.ones(indices.size))
                added = int(upper.size)
                self.stats["blossoms"] = self.stats.get("blossoms", 0) + added
        self.stats["cuts"] += added
        return added

    def _time(self, key: str, begun: float) -> None:
        self.stats[key] = self.stats.get(key, 0.0) + time.perf_counter() - begun

    def _stalled(self, history: list[float]) -> bool:
        """The bound rose by less than a tenth of a cost step (or 1e-6 relative) over
        the last :data:`STALL_ROUNDS` LP solves."""
        if len(history) <= STALL_ROUNDS:
            return False
        rise = history[-1] - history[-1 - STALL_ROUNDS]
        scale = max(1.0, abs(history[-1]))
        return rise < max(0.1 * self.step, 1e-6 * scale)

    def lp_greedy(self, values: np.ndarray, reduced: np.ndarray, tries: int = 6) -> None:
        """Upper bounds from greedy tours keyed by reduced cost (then by LP value, cost)."""
        edge_costs = self.tour.costs[self.tour.tails, self.tour.heads]
        scale = max(1e-9, float(np.abs(edge_costs).max()))
        base = np.round(reduced, 9) - 1e-6 * values + 1e-9 * edge_costs / scale
        for attempt in range(tries):
            if self.deadline.expired():
                return
            noise = 0.0 if attempt == 0 else self.random.random(base.size) * 0.02 * attempt
            key = base + noise * (edge_costs + abs(reduced))
            cycle = greedy_tour(self.tour, key, ~self.fixed_zero | self.fixed_one)
            if cycle is not None:
                order = cycle_to_order(self.tour, cycle)
                self.offer(polish(self.costs, order, self.deadline))

    def fix(self, lp_bound: float, reduced: np.ndarray) -> None:
        """Reduced-cost fixing: ``lp_bound + r_e`` beyond any improvement -> ``x_e = 0``."""
        slack = self.best_cost - self.step - lp_bound + self.tolerance
        newly = (reduced > slack) & ~self.fixed_zero & ~self.fixed_one
        if newly.any():
            columns = np.flatnonzero(newly)
            self.model.set_bounds(columns, 0.0, 0.0)
            self.fixed_zero[columns] = True
            self.parked[columns] = False
            self.stats["fixed_by_reduced_cost"] += int(columns.size)

    def _cutoff(self) -> float:
        """Only a strictly better solution is of use: on a cost grid, one at least a step
        cheaper than the incumbent (HiGHS prunes every node that cannot reach it, and
        says so, ``OBJECTIVE_BOUND``, when none exists: a proof)."""
        if self.step > 0:
            return self.best_cost - self.step + self.tolerance
        return self.best_cost - self.tolerance

    def _gap(self) -> float:
        """A relative MIP gap that still proves: on a cost grid, a MIP solution less
        than one step above the MIP's bound is the MIP's optimum."""
        if self.step > 0 and math.isfinite(self.best_cost) and self.best_cost > 0:
            return max(0.0, (self.step - 2 * self.tolerance) / self.best_cost)
        return 0.0

    def integer_round(self) -> bool:
        """One MIP solve; True when finished (a single tour, or nothing better exists)."""
        # every edge not proven useless takes part in the integer solve
        self.unpark(np.flatnonzero(self.parked))
        self.stats["rounds"] += 1
        begun = time.perf_counter()
        solution = self.model.solve(self.deadline, cutoff=self._cutoff(), gap=self._gap())
        self._time("mip_seconds", begun)
        self.stats["mip_solves"] += 1
        if solution.status in (MilpStatus.INFEASIBLE, MilpStatus.OBJECTIVE_BOUND):
            # fixings only exclude solutions that are no better than the incumbent.
            self.lower_bound = max(self.lower_bound, self.best_cost)
            return True
        if math.isfinite(solution.bound):
            self.lower_bound = max(self.lower_bound, min(solution.bound, self.best_cost))
        if solution.values is None or solution.status != MilpStatus.OPTIMAL:
            return True
        cycles = cycles_of(self.tour, solution.values)
        if len(cycles) == 1:
            self.offer(cycle_to_order(self.tour, cycles[0]))
            self.lower_bound = max(self.lower_bound, min(solution.objective, self.best_cost))
            return True
        self.stats["cuts"] += _add_cuts(
            self.model, self.tour, [np.array(c) for c in cycles], self.fixed_zero
        )
        patched = cycle_to_order(self.tour, patch_cycles(self.tour, cycles))
        self.offer(polish(self.costs, patched, self.deadline))
        return self.proven()

    def run(self, lp_only: bool = False) -> OrderSolution:
        started = time.perf_counter()
        if self.cut_loop() and not self.proven() and not lp_only:
            while not self.deadline.expired():
                if self.integer_round() or self.deadline.expired():
                    break
                # re-tighten the LP with the new cuts: a better bound, more fixing.
                if not self.cut_loop() or self.proven():
                    break
        is_optimal = self.proven()
        self.stats["seconds"] = time.perf_counter() - started
        bound = self.best_cost if is_optimal else min(self.lower_bound, self.best_cost)
        return OrderSolution(self.best_order, self.best_cost, is_optimal, bound, self.stats)


def solve_closure_milp(
    C: np.ndarray,
    deadline: Deadline,
    backend: MilpBackend,
    symmetric: bool | None = None,
    initial: OrderSolution | None = None,
    lp_only: bool = False,
) -> OrderSolution:
    """Optimal order of the mandatory terminals of ``C`` by MILP with subtour cuts.

    ``C`` is the ``(k + 2) x (k + 2)`` terminal matrix (0 = start, ``k + 1`` =
    dest).  ``backend`` builds the model (capability ``milp``; ``lp_duals`` for
    reduced-cost fixing).  ``symmetric`` selects the formulation (checked with ``np.allclose``
    when ``None``).  ``initial`` seeds the upper bound.  On time-out the best order
    known is returned with ``proven_optimal=False`` and the best proven bound.
    ``stats`` counts ``lp_solves``, ``mip_solves``, ``cuts``, ``rounds`` (integer
    rounds) and ``fixed_by_reduced_cost``.  ``lp_only``: stop after the LP cutting
    planes (phases 1-2): the bound is the cut LP's, the order the best of ``initial``
    and the LP-guided tours (a certified gap for a local search, §4.3).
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
    tour = TourGraph(np.where(finite, working, 0.0), symmetric, not round_trip, finite)
    solution = _ClosureSolver(costs, tour, deadline, initial, backend).run(lp_only)
    solution.stats["seconds"] = time.perf_counter() - started
    return solution
