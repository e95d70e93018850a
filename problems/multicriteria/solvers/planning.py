"""Bi-criteria planning on the itinerary's flow model (thesis §5.2.3 and beyond).

The flow model (``itinerary.solvers.flow``: integer arc counts ``x_a``, conservation,
single-commodity connectivity) is solved with either criterion as its objective and the
other one as an extra row:

- **PCO** (the thesis' distance-only planner): ``min Σ d_a x_a``.
- **PCMCO**, lexicographic: ``D* = min Σ d_a x_a``, then ``min Σ q_a x_a`` subject to
  ``Σ d_a x_a <= D* + tol`` with ``q_a = 1 - p_a`` (``tol`` is the cost grid: a
  relative ``1e-9`` plus ``1e-6`` m, above the MILP's feasibility tolerance and far
  below any difference of two walks' distances).  The second stage keeps a walk of the
  least distance with the fewest expected interventions, so it is Pareto-optimal
  (no walk is as short and needs fewer interventions).  With real-valued distances
  two walks rarely tie, so this is usually PCO's walk; ``slack`` widens the grid to
  ``(1 + slack) D*`` (the trade of the thesis' Table 5.1, +10-30% distance) and a
  third stage (shortest walk at those interventions) keeps the answer Pareto-optimal.
- **the front**, by ε-constraint: from the lexicographic (distance, interventions)
  point, repeatedly ``min distance s.t. interventions <= I_last - step``, each solved
  lexicographically (then ``min interventions`` at that distance), until the model is
  infeasible.  Every point found is non-dominated, and no non-dominated point is
  missed unless its interventions lie within ``step`` of its neighbour's (default
  ``1e-5``: far below a meaningful difference, above the MILP tolerances).
- **weighted sum**: ``min λ d/D_0 + (1-λ) q/I_0`` for ``λ`` on a grid; it only finds
  the *supported* points (those on the convex hull of the front), a cheaper view.

The knee point (the suggested compromise): with both criteria scaled to ``[0, 1]``
over the front, the point farthest from the straight line joining the two extreme
points (the classic "maximum distance to the chord" rule); with fewer than three
points, the shortest one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.errors import InputError
from maneuver.plugins.backends.milp import MilpBackend
from maneuver.problems.itinerary.components.milp_solvers import crossing_limits
from maneuver.problems.itinerary.solvers.flow import FlowOutcome, solve_flow_model
from maneuver.problems.multicriteria.criteria import arc_interventions, walk_criteria
from maneuver.problems.multicriteria.model import MulticriteriaMission

#: The cost grid of a fixed criterion: ``value * (1 + REL_TOL) + ABS_TOL``.
REL_TOL = 1e-9
ABS_TOL = 1e-6
DEFAULT_STEP = 1e-5


#: The stages of a lexicographic point, named in ``unproven_stage``.
STAGES = ("distance", "interventions", "distance_at_interventions")


@dataclass
class PlanPoint:
    """A walk (node indices) and its two criteria; ``proven``: every MILP behind it
    was solved to optimality.  ``unproven_stage``: the first stage (``STAGES``) whose
    MILP did not prove its part, when one did not: a point is only as proven as the
    weakest stage that produced it."""

    walk: list[int]
    distance: float
    interventions: float
    proven: bool = True
    unproven_stage: str | None = None

    def unprove(self, stage: str) -> None:
        """Record that ``stage`` did not prove its part (the first such stage is kept)."""
        if self.proven:
            self.proven = False
            self.unproven_stage = stage

    def dominates(self, other: PlanPoint, tol: float = 1e-9) -> bool:
        """No worse in both criteria and better in one (beyond ``tol``, relative)."""
        d_tol = tol * max(1.0, abs(other.distance))
        i_tol = tol * max(1.0, abs(other.interventions))
        no_worse = (self.distance <= other.distance + d_tol
                    and self.interventions <= other.interventions + i_tol)
        better = (self.distance < other.distance - d_tol
                  or self.interventions < other.interventions - i_tol)
        return no_worse and better


@dataclass
class FlowPlanner:
    """The flow model of one multi-criteria mission, with its per-arc criteria."""

    instance: MulticriteriaMission
    edge_probability: np.ndarray
    backend: MilpBackend
    stats: dict[str, Any] = field(default_factory=lambda: {"milp_solves": 0,
                                                             "milp_seconds": 0.0})

    def __post_init__(self) -> None:
        graph = self.instance.mission.routing_graph  # exclusions: itinerary constraints
        self.distance = np.asarray(graph.arc_weights, dtype=np.float64)
        self.interventions = arc_interventions(self.instance, self.edge_probability)
        self.limits = crossing_limits(self.instance.mission)
        for name, values in (("distance", self.distance),
                             ("expected_interventions", self.interventions)):
            if not np.isfinite(values).all():  # never handed to a MILP backend
                raise InputError(f"a non-finite {name} cost on an arc of the routing graph",
                                 source=self.instance.source, field=name,
                                 value=float(values[~np.isfinite(values)][0]))

    def solve(self, deadline: Deadline, costs: np.ndarray | None = None,
              rows: Sequence[tuple[np.ndarray, float, float]] = (),
              incumbent: tuple[list[int], float] | None = None) -> FlowOutcome:
        """One flow MILP (``costs=None``: the distance) on the mission's routing graph,
        with its crossing limits; an incumbent that breaks a limit is not used."""
        mission = self.instance.mission
        graph = mission.routing_graph
        if incumbent is not None and self.limits is not None:
            broken = mission.routing.crossings_within_limits(incumbent[0])
            if broken is not None:
                self.stats["incumbent_dropped"] = broken
                incumbent = None
        outcome = solve_flow_model(
            graph.n, graph.arc_tails, graph.arc_heads, graph.arc_weights,
            mission.start_index, mission.dest_index, mission.required_indices, deadline,
            self.backend, incumbent=incumbent, arc_costs=costs, extra_rows=rows,
            crossing_limits=self.limits)
        self.stats["milp_solves"] += 1
        self.stats["milp_seconds"] += float(outcome.stats.get("seconds", 0.0))
        self.stats["last_status"] = outcome.stats.get("status")
        return outcome

    def point(self, outcome: FlowOutcome, proven: bool) -> PlanPoint | None:
        if outcome.path is None:
            return None
        distance, interventions = walk_criteria(self.instance, outcome.path,
                                                self.edge_probability)
        return PlanPoint(list(outcome.path), distance, interventions, proven)

    def staged(self, outcome: FlowOutcome, stage: str,
               before: PlanPoint | None = None) -> PlanPoint | None:
        """The point of one stage's outcome, unproven when this stage or the stage it
        was built on (``before``) did not prove its part."""
        found = self.point(outcome, True)
        if found is None:
            return None
        if before is not None and not before.proven:
            found.unprove(before.unproven_stage or stage)
        if not outcome.proven_optimal:
            found.unprove(stage)
        return found

    def distance_row(self, limit: float) -> tuple[np.ndarray, float, float]:
        return (self.distance, -math.inf, limit * (1.0 + REL_TOL) + ABS_TOL)

    def interventions_row(self, limit: float) -> tuple[np.ndarray, float, float]:
        return (self.interventions, -math.inf, limit)

    def shortest(self, deadline: Deadline,
                 incumbent: tuple[list[int], float] | None = None) -> PlanPoint | None:
        """PCO: the flow model's distance optimum."""
        return self.staged(self.solve(deadline, incumbent=incumbent), "distance")

    def lexicographic(self, deadline: Deadline,
                      rows: Sequence[tuple[np.ndarray, float, float]] = (),
                      incumbent: tuple[list[int], float] | None = None,
                      slack: float = 0.0) -> PlanPoint | None:
        """Distance first, then expected interventions at that distance (PCMCO); ``rows``
        restrict every stage (the ε-constraint).  ``slack > 0`` lets the second stage
        spend up to ``(1 + slack) D*``, and a third stage then takes the shortest walk
        of those interventions, so the answer stays Pareto-optimal.  The point is
        ``proven`` only when every stage proved its part: a stage stopped by the
        deadline leaves it unproven, naming that stage (``unproven_stage``)."""
        first = self.solve(deadline, rows=rows, incumbent=incumbent)
        shortest = self.staged(first, "distance")
        if shortest is None:
            return None
        limit = (shortest.distance if first.proven_optimal else first.cost) * (1.0 + slack)
        second = self.solve(deadline, costs=self.interventions,
                            rows=[*rows, self.distance_row(limit)])
        best = self.staged(second, "interventions", before=shortest)
        if best is None or best.interventions > shortest.interventions:
            # a proven second stage never does worse than the shortest walk (it is
            # feasible there): this stage ran out before finding as good a walk
            if not second.proven_optimal:
                shortest.unprove("interventions")
            return shortest
        if slack > 0.0:
            third = self.solve(deadline, rows=[*rows, self.interventions_row(
                best.interventions * (1.0 + REL_TOL) + ABS_TOL)])
            final = self.staged(third, "distance_at_interventions", before=best)
            if final is not None and final.distance <= best.distance \
                    and final.interventions <= best.interventions + ABS_TOL:
                return final
            if not third.proven_optimal:  # a shorter walk of those interventions may exist
                best.unprove("distance_at_interventions")
        return best

    def front(self, deadline: Deadline, step: float = DEFAULT_STEP,
              incumbent: tuple[list[int], float] | None = None
              ) -> tuple[list[PlanPoint], bool]:
        """The ε-constraint front (module docstring), shortest first; ``complete``: the
        last solve proved that no walk needs fewer interventions."""
        points: list[PlanPoint] = []
        point = self.lexicographic(deadline, incumbent=incumbent)
        while point is not None:
            points.append(point)
            if deadline.expired():
                return non_dominated(points), False
            point = self.lexicographic(
                deadline, rows=[self.interventions_row(point.interventions - step)])
        complete = self.stats.get("last_status") == "infeasible" and all(
            p.proven for p in points)
        return non_dominated(points), complete

    def weighted_sum(self, deadline: Deadline, weights: int) -> list[PlanPoint]:
        """The supported points: ``min λ d/D_0 + (1-λ) q/I_0`` for ``weights`` values
        of ``λ`` from 1 to 0, scaled by the two lexicographic extremes."""
        shortest = self.lexicographic(deadline)
        if shortest is None:
            return []
        safest = self._safest(deadline)
        points = [shortest] + ([safest] if safest is not None else [])
        scale_d = max(shortest.distance, 1e-9)
        scale_i = max(shortest.interventions, 1e-9)
        for lam in np.linspace(1.0, 0.0, max(2, weights))[1:-1]:
            if deadline.expired():
                break
            costs = lam * self.distance / scale_d + (1 - lam) * self.interventions / scale_i
            outcome = self.solve(deadline, costs=costs)
            found = self.point(outcome, outcome.proven_optimal)
            if found is not None:
                points.append(found)
        return non_dominated(points)

    def _safest(self, deadline: Deadline) -> PlanPoint | None:
        """Interventions first, then distance."""
        first = self.solve(deadline, costs=self.interventions)
        if first.path is None:
            return None
        least = self.point(first, first.proven_optimal)
        assert least is not None
        second = self.solve(deadline, rows=[(self.interventions, -math.inf,
                                             least.interventions * (1 + REL_TOL)
                                             + ABS_TOL)])
        best = self.point(second, least.proven and second.proven_optimal)
        return best if best is not None and best.distance <= least.distance else least


def non_dominated(points: Sequence[PlanPoint], tol: float = 1e-9) -> list[PlanPoint]:
    """The points no other point dominates, one per objective vector, shortest first
    (a sweep by distance: kept when it needs fewer interventions than every shorter
    point, beyond a relative ``tol``)."""
    kept: list[PlanPoint] = []
    best = math.inf
    for point in sorted(points, key=lambda p: (p.distance, p.interventions)):
        if point.interventions < best - tol * max(1.0, abs(best) if math.isfinite(best)
                                                  else 1.0):
            if kept and kept[-1].distance >= point.distance - tol * max(1.0, point.distance):
                kept[-1] = point  # the same distance within tol, fewer interventions
            else:
                kept.append(point)
            best = point.interventions
    return kept


def knee_index(points: Sequence[PlanPoint]) -> int:
    """The knee of a front sorted shortest first (module docstring)."""
    if len(points) < 3:
        return 0
    d = np.array([p.distance for p in points])
    q = np.array([p.interventions for p in points])
    dn = (d - d.min()) / max(d.max() - d.min(), 1e-12)
    qn = (q - q.min()) / max(q.max() - q.min(), 1e-12)
    # chord from (0, 1) (shortest) to (1, 0) (safest): distance to x + y = 1
    gap = (1.0 - dn - qn) / math.sqrt(2.0)
    return int(np.argmax(gap))
