"""Turning what a solver found into a :class:`~maneuver.result.Result`.

Every itinerary result carries the full node path in the graph (``path``), its cost,
and ``order``: the mandatory nodes in the order the path first visits them (thesis
§3.3.4: solving the instance means finding that order).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from maneuver.problems.itinerary.paths.path_table import OutOfTime
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.reduction import expand_order
from maneuver.problems.itinerary.paths.terminals import OrderSolution
from maneuver.result import Result, Status


def first_visit_order(prepared: PreparedMission, path: Sequence[int]) -> list[Any]:
    """Mandatory node ids in the order ``path`` first reaches them."""
    mission = prepared.mission
    wanted = set(mission.mandatory_indices.tolist())
    ids = mission.graph.node_ids
    order: list[Any] = []
    for node in path:
        if node in wanted:
            order.append(ids[node])
            wanted.discard(node)
    return order


def path_cost(prepared: PreparedMission, path: Sequence[int]) -> float:
    """Cost of a node path from the routing graph's own arc weights.

    Raises ``AssertionError`` when two consecutive nodes are not linked by an arc of the
    routing graph (the given graph without excluded nodes and edges), or when the path
    crosses an edge more often than its limit: a solver returned something that is not
    a walk of the mission, which is a bug, never a user error.
    """
    mission = prepared.mission
    graph = mission.routing_graph
    broken = mission.routing.crossings_within_limits(path) if mission.constraints else None
    if broken is not None:
        raise AssertionError(f"the solver's walk breaks a route constraint: {broken}")
    indptr, heads, weights = graph.out_indptr, graph.out_indices, graph.out_weights
    total = 0.0
    for a, b in itertools.pairwise(path):
        lo, hi = indptr[a], indptr[a + 1]
        hits = np.flatnonzero(heads[lo:hi] == b)
        if hits.size == 0:
            raise AssertionError(f"path steps from node {a} to {b} without an arc")
        total += float(weights[lo + hits[0]])
    return total


def path_result(prepared: PreparedMission, path: Sequence[int], *, proven: bool,
                bound: float | None, stats: dict[str, Any],
                solver_cost: float | None = None) -> Result:
    """A result for a full node path (``optimal`` when proven, else ``feasible``).

    A non-finite ``bound`` (an order search's ``-inf``) becomes ``None``: it proves
    nothing, so neither the JSON nor the text shows a bound or a gap for it."""
    ids = prepared.mission.graph.node_ids
    cost = path_cost(prepared, path)
    if solver_cost is not None and not math.isclose(cost, solver_cost, rel_tol=1e-9,
                                                    abs_tol=1e-6):
        raise AssertionError(f"solver reported cost {solver_cost} but its path costs {cost}")
    stats = {"prepare_seconds": prepared.prepare_seconds, **stats}
    if proven:
        bound = cost
    elif bound is not None and not math.isfinite(bound):
        bound = None  # ``-inf`` is what a solver without a bound carries: no bound
    return Result(
        status=Status.OPTIMAL if proven else Status.FEASIBLE,
        solution={
            "path": [ids[i] for i in path],
            "order": first_visit_order(prepared, path),
            "cost": cost,
        },
        objective=cost,
        bound=bound,
        stats=stats,
    )


def order_result(prepared: PreparedMission, solution: OrderSolution,
                 extra_stats: dict[str, Any] | None = None) -> Result:
    """A result for an order of the terminals (the order-based solvers)."""
    path = expand_order(prepared.mission, prepared.paths, solution.order)
    stats = {**solution.stats, **(extra_stats or {})}
    return path_result(prepared, path, proven=solution.proven_optimal, bound=solution.bound,
                       stats=stats, solver_cost=solution.cost)


def infeasible_result(prepared: PreparedMission, reason: str | None = None,
                      stats: dict[str, Any] | None = None) -> Result:
    """No walk exists: status ``infeasible`` with the reason (the preparation's, or
    ``reason`` when a solver proved it, e.g. the flow MILP under crossing limits)."""
    return Result(status=Status.INFEASIBLE, objective=math.inf, bound=math.inf,
                  stats={"prepare_seconds": prepared.prepare_seconds, **(stats or {})},
                  message=reason or prepared.infeasible_reason)


def unknown_result(prepared: PreparedMission, stats: dict[str, Any], message: str) -> Result:
    """The budget ran out before any solution was found."""
    return Result(status=Status.UNKNOWN, stats={"prepare_seconds": prepared.prepare_seconds,
                                                **stats}, message=message)


def out_of_time_result(stop: OutOfTime) -> Result:
    """The budget ran out while the shortest paths were computed: ``unknown``."""
    return Result(status=Status.UNKNOWN, stats={"prepare_seconds": stop.seconds},
                  message=str(stop))
