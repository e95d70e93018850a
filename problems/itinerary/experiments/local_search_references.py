"""Reference solvers of ``maneuver bench local-search``: LKH-3, OR-Tools routing and
OR-Tools CP-SAT.

The instances of thesis Table 4.2 (§4.3.3) are solved by
two well-known TSP codes as well, so that our costs can be read against the best
known ones.  Both are optional (extra ``bench``), never runtime dependencies, and
neither is a ``Stack``: they are yardsticks on the *same* terminal matrix
(:func:`~maneuver.problems.itinerary.paths.prepared.prepare`), not ways of solving a
mission, and their orders are re-priced on the real matrix with
:func:`~maneuver.problems.itinerary.paths.terminals.order_cost`.

- **LKH-3** through ``elkai`` (``DistanceMatrix(matrix).solve_tsp(runs=1)``) solves a
  closed tour: the open start-to-destination path becomes one by a free
  ``dest -> start`` edge, every other entry raised by a constant larger than any
  path (as the ``fast_tsp`` improver of ``components/local_search.py`` does), so
  the best tour always uses it.  Past :data:`LKH_LARGEST_ENTRY` the matrix is given
  in coarser units (LKH's 32-bit arithmetic); the order is re-priced exactly either
  way.  LKH takes no time limit.
- **OR-Tools routing** models the open path directly (start depot 0, end depot
  ``k + 1``), first solution by cheapest arc, then guided local search until the
  time limit (it always uses all of it).
- **OR-Tools CP-SAT** proves: one literal per arc of the terminal matrix, an
  ``AddCircuit`` over them with the ``dest -> start`` arc forced, the cost minimised
  within the time limit on one worker; its status says whether the optimum was
  proven and its best bound is kept (the exact solver users compare ours with).

Both libraries take integer costs: the matrix is scaled by its decimal granularity
(:mod:`~maneuver.problems.itinerary.solvers.tour_matrices`); a
matrix with infinite entries or costs off any decimal grid is not handed over (the
row says why).
"""

from __future__ import annotations

import time

import numpy as np

from maneuver.problems.itinerary.paths.terminals import order_cost
from maneuver.problems.itinerary.solvers.closure_milp import cost_granularity
from maneuver.problems.itinerary.solvers.tour_matrices import (
    integer_costs,
    open_path_matrix,
    tour_to_path,
)

__all__ = ["REFERENCES", "ReferenceOutcome", "reference_missing", "solve_reference"]

#: Method name in the benchmark -> (module imported, what it is, the extra).
REFERENCES: dict[str, tuple[str, str]] = {
    "lkh3": ("elkai", "LKH-3 through elkai"),
    "ortools": ("ortools.constraint_solver.pywrapcp", "OR-Tools routing (guided local search)"),
    "cpsat": ("ortools.sat.python.cp_model", "OR-Tools CP-SAT (circuit constraint)"),
}


class ReferenceOutcome:
    """What a reference solver returned: the order of terminals ``1..k`` (``None``
    when it could not run on this matrix), its cost on the real matrix, the seconds of
    the library call and a note (why it did not run); ``proven`` and ``bound`` for a
    solver that proves (CP-SAT; ``bound`` in the matrix's own units)."""

    def __init__(self, order: tuple[int, ...] | None, cost: float | None, seconds: float,
                 note: str = "", proven: bool = False, bound: float | None = None) -> None:
        self.order = order
        self.cost = cost
        self.seconds = seconds
        self.note = note
        self.proven = proven
        self.bound = bound


def reference_missing(method: str) -> str | None:
    """``None`` when ``method``'s library imports, else the line the report prints."""
    module, what = REFERENCES[method]
    try:
        __import__(module)
    except ImportError:
        return f"{method}: not installed ({what}: pip install 'maneuver[bench]')"
    return None


#: What a reference solver returns: the terminal path, whether it is proven optimal,
#: and a proven lower bound in scaled units (``None``: none).
Found = tuple[list[int], bool, "float | None"]


#: Largest entry handed to LKH-3: it multiplies the matrix by its own precision in
#: 32-bit integers, and past this its tours stop taking the free edge.
LKH_LARGEST_ENTRY = 10_000_000


def _lkh3(scaled: np.ndarray, time_limit: float) -> Found:
    import elkai

    matrix = open_path_matrix(scaled)
    if matrix.max() > LKH_LARGEST_ENTRY:  # coarser units; the order is re-priced exactly
        factor = int(np.ceil(matrix.max() / LKH_LARGEST_ENTRY))
        matrix = open_path_matrix(np.rint(scaled / factor).astype(np.int64))
    tour = elkai.DistanceMatrix(matrix.tolist()).solve_tsp(runs=1)
    return tour_to_path([int(t) for t in tour], scaled.shape[0] - 1), False, None


def _cpsat(scaled: np.ndarray, time_limit: float) -> Found:
    from ortools.sat.python import cp_model

    size = scaled.shape[0]
    model = cp_model.CpModel()
    arcs, literals = [], {}
    for tail in range(size):
        for head in range(size):
            if tail != head:
                literal = model.NewBoolVar("")
                literals[tail, head] = literal
                arcs.append((tail, head, literal))
    model.AddCircuit(arcs)
    model.Add(literals[size - 1, 0] == 1)  # the free dest -> start arc closes the path
    model.Minimize(sum(int(scaled[t, h]) * x for (t, h), x in literals.items()
                       if (t, h) != (size - 1, 0)))
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.num_workers = 1
    status = solver.Solve(model)
    if status not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        raise RuntimeError(f"CP-SAT found no path ({solver.StatusName(status)})")
    successor = {t: h for (t, h), x in literals.items() if solver.Value(x)}
    path, node = [0], 0
    while node != size - 1:
        node = successor[node]
        path.append(node)
    return path, status == cp_model.OPTIMAL, float(solver.BestObjectiveBound())


def _ortools(scaled: np.ndarray, time_limit: float) -> Found:
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    size = scaled.shape[0]
    manager = pywrapcp.RoutingIndexManager(size, 1, [0], [size - 1])
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(scaled.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    parameters = pywrapcp.DefaultRoutingSearchParameters()
    parameters.first_solution_strategy = \
        routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    parameters.local_search_metaheuristic = \
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    parameters.time_limit.FromMilliseconds(max(1, round(time_limit * 1000)))
    solution = routing.SolveWithParameters(parameters)
    if solution is None:
        raise RuntimeError("OR-Tools found no route")
    index, path = routing.Start(0), []
    while not routing.IsEnd(index):
        path.append(manager.IndexToNode(index))
        index = solution.Value(routing.NextVar(index))
    path.append(manager.IndexToNode(index))
    return path, False, None


_SOLVERS = {"lkh3": _lkh3, "ortools": _ortools, "cpsat": _cpsat}


def solve_reference(method: str, costs: np.ndarray, time_limit: float) -> ReferenceOutcome:
    """Run reference ``method`` on the terminal matrix ``costs`` (its library imported
    by the caller's check); the order is checked to be a permutation of ``1..k``."""
    size = costs.shape[0]
    if size < 4:  # fewer than two mandatory nodes: nothing to order
        order = tuple(range(1, size - 1))
        return ReferenceOutcome(order, order_cost(costs, order), 0.0)
    scaled = integer_costs(costs)
    if scaled is None:
        return ReferenceOutcome(None, None, 0.0, "costs are not finite integers on a "
                                                 "decimal grid")
    started = time.perf_counter()
    path, proven, bound = _SOLVERS[method](scaled, time_limit)
    seconds = time.perf_counter() - started
    if path[0] != 0 or path[-1] != size - 1 or sorted(path) != list(range(size)):
        raise RuntimeError(f"{method} returned a path that is not a start-to-destination "
                           "order of every terminal")
    order = tuple(int(t) for t in path[1:-1])
    cost = order_cost(costs, order)
    real_bound = None if bound is None else bound * cost_granularity(costs)
    return ReferenceOutcome(order, cost, seconds, proven=proven,
                            bound=cost if proven else real_bound)

