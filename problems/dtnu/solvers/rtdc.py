"""Public entry of the R-TDC strategy search (thesis §6.2): :func:`solve_rtdc`."""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from maneuver.budget import Budget, Deadline
from maneuver.plugins.backends.temporal.time_values import Time, time_to_json
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.solvers.extract import extract_strategy
from maneuver.problems.dtnu.solvers.fixed_schedule import fixed_schedule_strategy
from maneuver.problems.dtnu.solvers.leaf import LeafSolver
from maneuver.problems.dtnu.solvers.ordering import ChildOrder, NodeOrder, ProgressFirstOrder
from maneuver.problems.dtnu.solvers.state import CompiledDtnu, compile_dtnu
from maneuver.problems.dtnu.solvers.strong import StrongOutcome, check_strong
from maneuver.problems.dtnu.solvers.tree_search import RtdcNode, RtdcTreeProblem
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.problems.dtnu.strategies.tree import StrategyNode
from maneuver.search.and_or import AndOrOutcome, AndOrSearch, Truth


@dataclass
class RtdcOutcome:
    """``status``: ``controllable`` (with the strategy), ``not_controllable`` (the whole
    R-TDC search space holds no strategy) or ``unknown`` (budget spent, or a leaf left
    undecided).  ``stats["proof"]`` says in words what the status rests on."""

    status: DtnuStatus
    strategy: StrategyNode | None
    stats: dict[str, Any] = field(default_factory=dict)


#: What ``not_controllable`` proves, in the words of docs/problems/dtnu.md.
NOT_RTDC_PROOF = (
    "no R-TDC strategy: every strategy of the class the search explores fails for "
    "some realization (at each node: execute one unscheduled controllable now, or "
    "wait uninterruptibly for {waits}, with reactions to uncontrollables through "
    "conjuncts whose interval holds 0, each constraint satisfied by one disjunct for "
    "all realizations consistent with what was observed); this does not prove that "
    "the DTNU is not dynamically controllable")
RULE_WAITS = "the period of the wait rules"
UNIT_WAITS = "at most one time unit ({unit}) and at most the period of the wait rules"

#: Nodes the unit-wait search may expand (within what is left of the time limit).
WIDENED_NODE_LIMIT = 50_000


def _strong_stats(outcome: StrongOutcome, seconds: float) -> dict[str, Any]:
    return {"strong_controllability": outcome.status, "strong_check_seconds": seconds,
            "strong_check_rounds": outcome.rounds,
            "strong_check_realizations": outcome.realizations,
            **({"strong_check_note": outcome.reason} if outcome.reason else {})}


@dataclass(frozen=True)
class SearchSettings:
    """What every tree search of one solve shares (see :func:`solve_rtdc`)."""

    leaf_solver: LeafSolver
    node_order: NodeOrder
    enumeration_limit: int = 64
    memoize: bool = True
    coverage_check: bool = True


def _run_search(compiled: CompiledDtnu, settings: SearchSettings, deadline: Deadline,
                longest_wait: int | None) -> tuple[AndOrOutcome[RtdcNode], RtdcTreeProblem]:
    problem = RtdcTreeProblem(compiled, settings.leaf_solver, deadline, settings.node_order,
                              settings.enumeration_limit, longest_wait=longest_wait,
                              coverage_check=settings.coverage_check)
    return AndOrSearch(problem, memoize=settings.memoize).run(deadline), problem


def _shared_search(compiled: CompiledDtnu, settings: SearchSettings, deadline: Deadline,
                   rule_search_share: float
                   ) -> tuple[AndOrOutcome[RtdcNode], RtdcTreeProblem, dict[str, Any], str]:
    """The search of the wait rules, within ``rule_search_share`` of the time limit
    when it is below 1; when that search is cut short undecided, the unit-wait
    search (waits of at most one time unit, the class of the widening) runs in what
    is left.  Returns the outcome and tree problem the status rests on, the
    ``unit_wait_search`` stats and the waits the proof speaks of.

    Why: on the thesis' benchmarks the rule waits are often too long to observe an
    uncontrollable as precisely as a constraint needs (a wait of 10 units when
    ``a - u ∈ [6, 9]`` asks for 3), so the rule search explores its whole class in
    vain, while the unit-wait search finds a strategy within a second; the rule
    search decides the others within its share (most within 1 s)."""
    limit = deadline.budget.time_limit
    if rule_search_share >= 1 or limit is None:
        outcome, problem = _run_search(compiled, settings, deadline, longest_wait=None)
        return outcome, problem, {}, RULE_WAITS
    share = Budget(time_limit=max(deadline.remaining() * rule_search_share, 1e-3),
                   node_limit=deadline.budget.node_limit).start()
    outcome, problem = _run_search(compiled, settings, share, longest_wait=None)
    if outcome.proven or deadline.expired():
        return outcome, problem, {}, RULE_WAITS
    wide, wide_problem = _run_search(compiled, settings, deadline, longest_wait=1)
    unit = time_to_json(compiled.to_time(1))
    stats = {"unit_wait_search": {"unit": unit, "nodes": wide.nodes,
                                  "complete": wide.complete, "truth": wide.truth.name.lower(),
                                  "rule_search_nodes": outcome.nodes}}
    if wide.proven:
        return wide, wide_problem, stats, UNIT_WAITS.format(unit=unit)
    return outcome, problem, stats, RULE_WAITS


def _strong_check(compiled: CompiledDtnu, leaf_solver: LeafSolver, deadline: Deadline,
                  enumeration_limit: int
                  ) -> tuple[StrongOutcome, dict[str, Any], RtdcOutcome | None]:
    """The strong-controllability check run before the search (thesis §6.2): its outcome,
    its stats, and the finished answer when one fixed schedule works for every
    realization and executes as an R-TDC strategy (``None`` otherwise)."""
    begun = deadline.elapsed()
    strong = check_strong(compiled, leaf_solver, deadline, enumeration_limit=enumeration_limit)
    strong_stats = _strong_stats(strong, deadline.elapsed() - begun)
    if strong.status == "strong" and strong.schedule is not None:
        fixed = fixed_schedule_strategy(compiled, strong.schedule)
        if fixed is not None:
            stats = {"nodes": 0, "complete": True, "seconds": deadline.elapsed(),
                     "time_scale": compiled.scale, "strategy_nodes": fixed.count(),
                     "leaf_methods": dict(strong.leaf_methods), **strong_stats,
                     "proof": "strongly controllable: one fixed schedule satisfies "
                              "every constraint for every realization (checked "
                              "exactly), executed as an R-TDC strategy"}
            return strong, strong_stats, RtdcOutcome(DtnuStatus.CONTROLLABLE, fixed, stats)
    return strong, strong_stats, None


def _widened_search(compiled: CompiledDtnu, settings: SearchSettings, deadline: Deadline,
                    widen: bool, outcome: AndOrOutcome[RtdcNode], problem: RtdcTreeProblem,
                    waits: str
                    ) -> tuple[AndOrOutcome[RtdcNode], RtdcTreeProblem, dict[str, Any], str]:
    """After a search that proved no strategy of the wait rules exists: the unit-wait
    search (``widen``, see :func:`solve_rtdc`) when time is left.  The outcome and tree
    problem that the status rests on, the ``widened_search`` stats, and the waits the
    proof speaks of."""
    widened: dict[str, Any] = {}
    if waits != RULE_WAITS:  # already the unit-wait search's proof
        return outcome, problem, widened, waits
    remaining = None if deadline.budget.time_limit is None else deadline.remaining()
    disproven = outcome.truth is Truth.FALSE and outcome.proven
    if disproven and widen and (remaining is None or remaining > 0):
        unit = compiled.to_time(1)
        nodes = min(WIDENED_NODE_LIMIT, deadline.budget.node_limit or WIDENED_NODE_LIMIT)
        budget = Budget(time_limit=remaining, node_limit=nodes).start()
        wide, wide_problem = _run_search(compiled, settings, budget, longest_wait=1)
        widened = {"widened_search": {"unit": time_to_json(unit), "nodes": wide.nodes,
                                      "complete": wide.complete,
                                      "truth": wide.truth.name.lower()}}
        if wide.proven:
            outcome, problem = wide, wide_problem
            waits = UNIT_WAITS.format(unit=time_to_json(unit))
    return outcome, problem, widened, waits


def _verdict(outcome: AndOrOutcome[RtdcNode], compiled: CompiledDtnu,
             strong: StrongOutcome | None, waits: str
             ) -> tuple[DtnuStatus, StrategyNode | None, str]:
    """The status the search outcome proves, the strategy it found, and the proof in
    words (:data:`NOT_RTDC_PROOF` for a complete failure)."""
    if outcome.truth is Truth.TRUE:
        return (DtnuStatus.CONTROLLABLE, extract_strategy(outcome.root, compiled),
                "R-TDC strategy found by the tree search")
    if outcome.truth is Truth.FALSE and outcome.proven:
        proof = NOT_RTDC_PROOF.format(waits=waits)
        if strong is not None and strong.status == "not_strong":
            proof += "; not strongly controllable either (exact check)"
        return DtnuStatus.NOT_CONTROLLABLE, None, proof
    return DtnuStatus.UNKNOWN, None, "undecided: " + (
        "time or node budget spent" if not outcome.complete
        else "a leaf was left undecided by its backend")


def solve_rtdc(dtnu: DTNU, deadline: Deadline, *, leaf_solver: LeafSolver,
               child_order: ChildOrder | None = None, start_time: Time = Fraction(0),
               memoize: bool = True, enumeration_limit: int = 64,
               strong_check: bool = True, widen: bool = True, coverage_check: bool = True,
               rule_search_share: float = 0.5) -> RtdcOutcome:
    """Search an R-TDC strategy for ``dtnu`` (thesis Algorithm 4).

    ``leaf_solver(dtn, deadline)`` solves the DTN leaves that are neither STNs nor
    small enough to enumerate (``enumeration_limit`` STN checks); ``child_order``
    orders d-OR children (default :class:`~maneuver.problems.dtnu.solvers.ordering.
    ProgressFirstOrder`), prepared once on the compiled DTNU when the tree search
    first runs (never when the strong check settles the DTNU, and not again for the
    widened search); ``memoize`` keeps the transposition table of settled
    sub-DTNUs.  Execution starts at ``start_time``.

    ``strong_check`` first asks whether one fixed schedule works for every
    realization (:func:`~maneuver.problems.dtnu.solvers.strong.check_strong`): if so, that
    schedule is the strategy and the search does not run.  ``widen``: when the
    search proves that no strategy of the wait rules exists, search again with every
    wait cut to one time unit (a larger class: a long wait is a run of unit waits
    that observe more), within what is left of the time limit and at most
    :data:`WIDENED_NODE_LIMIT` nodes; a strategy found there is reported, a complete
    failure there is the stronger proof (it also contains every fixed schedule on
    the time grid).

    ``coverage_check`` closes as false every node where a constraint fails the
    coverage test (:mod:`~maneuver.problems.dtnu.solvers.coverage`: no strategy at
    all satisfies it).  ``rule_search_share`` below 1 (with a time limit) gives the
    search of the wait rules that share of the time and, when it is cut short
    undecided, the unit-wait search the rest (:func:`_shared_search`).
    """
    compiled = compile_dtnu(dtnu, start_time)
    strong_stats: dict[str, Any] = {}
    strong = None
    if strong_check:
        strong, strong_stats, settled = _strong_check(compiled, leaf_solver, deadline,
                                                      enumeration_limit)
        if settled is not None:
            return settled
    order = child_order if child_order is not None else ProgressFirstOrder()
    settings = SearchSettings(leaf_solver, order.prepare(compiled), enumeration_limit,
                              memoize, coverage_check)
    outcome, problem, shared, waits = _shared_search(compiled, settings, deadline,
                                                     rule_search_share)
    outcome, problem, widened, waits = _widened_search(
        compiled, settings, deadline, widen, outcome, problem, waits)
    status, strategy, proof = _verdict(outcome, compiled, strong, waits)
    stats = {**_search_stats(outcome, problem, deadline, compiled), **strong_stats,
             **shared, **widened, "proof": proof}
    if strategy is not None:
        stats["strategy_nodes"] = strategy.count()
    order_stats = getattr(settings.node_order, "stats", None)
    if callable(order_stats):  # a child order's own counters (e.g. MPNN inference time)
        stats["child_order"] = dict(order_stats())
    return RtdcOutcome(status, strategy, stats)


def _search_stats(outcome: AndOrOutcome[RtdcNode], problem: RtdcTreeProblem,
                  deadline: Deadline, compiled: CompiledDtnu) -> dict[str, Any]:
    """The tree search's counters (thesis Algorithm 4: nodes by type, leaves and how
    each was settled, transposition hits, truth-check cuts) and the time spent."""
    return {
        "nodes": outcome.nodes,
        "nodes_by_type": dict(outcome.nodes_by_label),
        "leaves": outcome.leaves,
        "leaf_methods": dict(problem.leaf_methods),
        "undecided_leaves": outcome.undecided_leaves,
        "transposition_hits": outcome.transposition_hits,
        "truth_check_cuts": outcome.truth_check_cuts,
        "coverage_cuts": problem.coverage_cuts,
        "complete": outcome.complete,
        "seconds": deadline.elapsed(),
        "time_scale": compiled.scale,
    }
