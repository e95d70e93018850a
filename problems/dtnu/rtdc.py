"""Public entry of the R-TDC strategy search (thesis §6.2): :func:`solve_rtdc`."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from maneuver.budget import Deadline
from maneuver.problems.dtnu.extract import extract_strategy
from maneuver.problems.dtnu.leaf import LeafSolver
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.ordering import ChildOrder
from maneuver.problems.dtnu.search_state import compile_dtnu
from maneuver.problems.dtnu.strategy import StrategyNode
from maneuver.problems.dtnu.time_values import Time
from maneuver.problems.dtnu.tree_search import RtdcTreeProblem
from maneuver.search.and_or import AndOrSearch, Truth


@dataclass
class RtdcOutcome:
    """``status``: ``controllable`` (with the strategy), ``not_controllable`` (the whole
    R-TDC search space holds no strategy) or ``unknown`` (budget spent, or a leaf left
    undecided)."""

    status: str
    strategy: StrategyNode | None
    stats: dict[str, Any] = field(default_factory=dict)


def solve_rtdc(dtnu: DTNU, deadline: Deadline, *, leaf_solver: LeafSolver,
               child_order: ChildOrder | None = None, start_time: Time = Fraction(0),
               memoize: bool = True, enumeration_limit: int = 64) -> RtdcOutcome:
    """Search an R-TDC strategy for ``dtnu`` (thesis Algorithm 4).

    ``leaf_solver(dtn, deadline)`` solves the DTN leaves that are neither STNs nor
    small enough to enumerate (``enumeration_limit`` STN checks); ``child_order``
    orders d-OR children (default :class:`~maneuver.problems.dtnu.ordering.
    ProgressFirstOrder`); ``memoize`` keeps the transposition table of settled
    sub-DTNUs.  Execution starts at ``start_time``.
    """
    compiled = compile_dtnu(dtnu, start_time)
    problem = RtdcTreeProblem(compiled, leaf_solver, deadline, child_order, enumeration_limit)
    outcome = AndOrSearch(problem, memoize=memoize).run(deadline)
    strategy = None
    if outcome.truth is Truth.TRUE:
        status = "controllable"
        strategy = extract_strategy(outcome.root, compiled)
    elif outcome.proven:
        status = "not_controllable"
    else:
        status = "unknown"
    stats = {
        "nodes": outcome.nodes,
        "nodes_by_type": dict(outcome.nodes_by_label),
        "leaves": outcome.leaves,
        "leaf_methods": dict(problem.leaf_methods),
        "undecided_leaves": outcome.undecided_leaves,
        "transposition_hits": outcome.transposition_hits,
        "truth_check_cuts": outcome.truth_check_cuts,
        "complete": outcome.complete,
        "seconds": deadline.elapsed(),
        "time_scale": compiled.scale,
    }
    if strategy is not None:
        stats["strategy_nodes"] = strategy.count()
    return RtdcOutcome(status, strategy, stats)
