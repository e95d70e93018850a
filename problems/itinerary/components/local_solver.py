"""The local-search solver ``local`` (thesis §4.3, Figure 4.3): start orders,
improvers, then a certified gap from the closure MILP.

Its heuristics are in :mod:`~maneuver.problems.itinerary.components.local_search`.
Within the rest of the budget it runs the closure MILP's LP relaxation with its
subtour and blossom cuts (``bound = "lp"``), whose value is a lower bound on the
optimum, so the result carries ``bound`` and ``gap``; with ``prove = true`` the
closure MILP goes on from the local search's order until it proves the optimum or
the budget ends.  :func:`improved_order` and :func:`certified_order` are shared
with the default solver ``auto``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

from maneuver.budget import Budget, Deadline
from maneuver.errors import ConfigError
from maneuver.plugins.backends.milp import MilpBackend
from maneuver.problems.itinerary.components.milp_solvers import MilpSolver
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.terminals import OrderSolution
from maneuver.problems.itinerary.solvers.bounds import instant_lower_bound
from maneuver.problems.itinerary.solvers.closure_milp import solve_closure_milp
from maneuver.problems.itinerary.solvers.path_lagrangian import path_held_karp_bound
from maneuver.protocols import SolveContextLike
from maneuver.result import Result
from maneuver.stack import SolverComponents

__all__ = ["LocalSolver", "LocalSolverOptions", "certified_order", "improved_order"]


def _best_start(heuristics: Sequence[Any], prepared: PreparedMission,
                context: SolveContextLike, deadline: Deadline,
                stats: dict[str, Any]) -> tuple[OrderSolution | None, list[tuple[str, Any]]]:
    """The cheapest start order of the non-improving heuristics, and the improvers
    prepared on the mission (in stack order)."""
    best: OrderSolution | None = None
    improvers = []
    for heuristic in heuristics:
        prepared_heuristic = heuristic.prepare(prepared)
        if getattr(heuristic, "improves_orders", False):
            improvers.append((heuristic.name, prepared_heuristic))
            continue
        proposal = prepared_heuristic.propose(deadline)
        if proposal is None:
            continue
        stats[f"start_cost_{heuristic.name}"] = proposal.cost
        for key, value in proposal.stats.items():
            if key.startswith("inference"):
                stats[key] = value
        if best is None or proposal.cost < best.cost:
            best = proposal
            context.report_incumbent(proposal.cost, heuristic.name)
    return best, improvers


def improved_order(heuristics: Sequence[Any], prepared: PreparedMission,
                   context: SolveContextLike, deadline: Deadline
                   ) -> tuple[OrderSolution | None, dict[str, Any]]:
    """The cheapest start order, then each improver on the best order so far (an
    improver alone starts from its own order), all within ``deadline``."""
    stats: dict[str, Any] = {}
    best, improvers = _best_start(heuristics, prepared, context, deadline, stats)
    if improvers and best is None:  # no start order named: the improver's own
        name, first = improvers.pop(0)
        best = first.propose(deadline)
        if best is not None:
            stats[f"{name}_stats"] = best.stats
            context.report_incumbent(best.cost, name)
    if best is not None:
        stats["start_order"] = best.stats.get("source")
    for name, improver in improvers:
        if best is None or deadline.expired():
            break

        def report(cost: float, source: str = name) -> None:
            context.report_incumbent(cost, source)

        improved = improver.improve(best.order, deadline, report)
        stats[f"{name}_stats"] = improved.stats
        if improved.cost < best.cost:
            best = improved
    return best, stats


#: From this many mandatory terminals on, the Held-Karp ascent bounds the answer
#: first: the closure MILP's cut LP over ``k² / 2`` columns rarely finishes a round
#: within seconds there (docs/benchmarks.md, "Past the thesis' sizes").
LAGRANGIAN_FROM = 1000

#: With ``prove``, the share of the remaining budget the ascent may take before the
#: closure MILP's rounds.
LAGRANGIAN_SHARE_WHEN_PROVING = 0.5


def certified_order(prepared: PreparedMission, best: OrderSolution,
                    context: SolveContextLike, backend: MilpBackend, stats: dict[str, Any],
                    prove: bool) -> OrderSolution:
    """The closure MILP's cut LP (and, with ``prove``, its integer rounds) from
    ``best``: a lower bound, sometimes a better order.  The bound is anytime: the
    rounds that finished give it, and before the first one the degree bound does.
    From :data:`LAGRANGIAN_FROM` terminals on the Held-Karp ascent
    (:mod:`~maneuver.problems.itinerary.solvers.path_lagrangian`) gives the bound,
    and the closure MILP follows only with ``prove``."""
    started = time.perf_counter()
    large = prepared.k >= LAGRANGIAN_FROM
    bound = -math.inf
    if large and not context.deadline.expired():
        bound = _lagrangian_bound(prepared, best, context, stats, prove)
    if context.deadline.expired() or (large and not prove) or \
            bound >= best.cost - 1e-9 * max(1.0, abs(best.cost)):
        # the closure MILP starts from the instant bound itself: only here is it needed
        bound = max(bound, instant_lower_bound(prepared.costs))
        stats["bound_seconds"] = time.perf_counter() - started
        return _bounded(best, bound)
    certified = solve_closure_milp(prepared.costs, context.deadline, backend,
                                   initial=best, lp_only=not prove)
    stats["bound_seconds"] = time.perf_counter() - started
    stats["bound_stats"] = {key: value for key, value in certified.stats.items()
                            if key != "seconds"}
    if certified.cost < best.cost:
        context.report_incumbent(certified.cost, "closure_milp")
        return certified
    if math.isfinite(certified.bound):
        bound = max(bound, certified.bound)
    if certified.proven_optimal and certified.cost <= best.cost:
        bound = max(bound, best.cost)
    return _bounded(best, bound)


def _lagrangian_bound(prepared: PreparedMission, best: OrderSolution,
                      context: SolveContextLike, stats: dict[str, Any], prove: bool) -> float:
    """The Held-Karp ascent within the remaining budget (a share of it with ``prove``)."""
    deadline = context.deadline
    if prove and deadline.remaining() != math.inf:
        deadline = Budget(time_limit=max(
            1e-3, deadline.remaining() * LAGRANGIAN_SHARE_WHEN_PROVING)).start()
    found = path_held_karp_bound(prepared.costs, best.cost, deadline)
    stats["lagrangian_stats"] = found.stats
    return found.bound


def _bounded(best: OrderSolution, bound: float) -> OrderSolution:
    """``best`` with ``bound``, proven when the bound reaches its cost."""
    bound = bound if math.isfinite(bound) else -math.inf
    proven = bound >= best.cost - 1e-9 * max(1.0, abs(best.cost))
    return OrderSolution(best.order, best.cost, proven, best.cost if proven else bound,
                         best.stats)


@dataclass(frozen=True)
class LocalSolverOptions:
    """``bound``: ``"lp"`` certifies the answer with the closure MILP's cut LP (a lower
    bound and a gap), ``"none"`` skips it; ``search_share``: the part of the budget
    the heuristics get when a bound follows (the bound gets the rest); ``prove``:
    after the LP, go on with the closure MILP's integer rounds from the local
    search's order until the optimum is proven or the budget ends."""

    bound: Literal["lp", "none"] = "lp"
    search_share: float = 0.6
    prove: bool = False

    def __post_init__(self) -> None:
        if self.bound not in ("lp", "none"):
            raise ValueError(f"bound must be 'lp' or 'none', got {self.bound!r}")
        if not 0 < self.search_share <= 1:
            raise ValueError(f"search_share must be in (0, 1], got {self.search_share}")
        if self.prove and self.bound != "lp":
            raise ValueError("prove = true needs bound = 'lp'")


class LocalSolver(MilpSolver):
    """``[solver] name = "local"``: start orders, improvers, then a certified gap."""

    def __init__(self, config: LocalSolverOptions, components: SolverComponents) -> None:
        super().__init__(config, components)
        if not any(getattr(h, "improves_orders", False) for h in components.heuristics):
            raise ConfigError("solver 'local' needs an improver among its [[heuristics]] "
                              "('local_search' or 'fast_tsp'), after any start order "
                              "('random_order', 'nearest_neighbour', 'gcn_order')",
                              field="heuristics")

    def search(self, prepared: PreparedMission, context: SolveContextLike) -> Result:
        options = self.config
        deadline = context.deadline
        remaining = deadline.remaining()
        search_deadline = deadline if options.bound == "none" or remaining == math.inf \
            else Budget(time_limit=max(1e-3, remaining * options.search_share)).start()
        started = time.perf_counter()
        best, stats = improved_order(self.components.heuristics, prepared, context,
                                     search_deadline)
        stats["search_seconds"] = time.perf_counter() - started
        if best is None:
            return self.finish(prepared, OrderSolution((), math.inf, False, -math.inf, {}),
                               stats)
        if options.bound == "lp":
            best = certified_order(prepared, best, context, self.backend, stats,
                                   options.prove)
        return self.finish(prepared, best, stats)
