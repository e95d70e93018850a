"""R-TDC tree search (thesis §6.2.2-§6.2.3, Algorithm 4).

Node types (Figure 6.3): a DTNU node develops into one *d-OR* node; a d-OR node's
children schedule one unscheduled controllable now (a DTNU node each) or wait (a
*WAIT* node, §6.2.3.2); a WAIT node has one *w-OR* child whose children are the
reactive wait strategies (an *AND* node each, §6.2.3.3); an AND node has one DTNU
child per outcome ``Λ = H ∪ Y`` of the wait (§6.2.3.1).  DTNU and WAIT nodes take
their only child's truth (PASS nodes of the generic engine).

Leaves (§6.2.2.1, ``isLeaf`` of Algorithm 4): a DTNU node whose ``C'`` holds a
violated constraint is false (constraint check, §6.2.3.6), and so is one failing
the coverage test when it is on (:mod:`~maneuver.problems.dtnu.solvers.coverage`:
no strategy at all satisfies a constraint there); one whose ``C'`` is
empty is true (every constraint is satisfied whatever happens next); one where every
uncontrollable has occurred is a DTN solved by :mod:`~maneuver.problems.dtnu.solvers.leaf`.

Symmetrical subtrees (§6.2.3.6): the DTNU state after scheduling a set of
controllables at ``t`` does not depend on their order, so DTNU nodes are keyed by
their state and the engine's transposition table settles a repeated one at once
(this covers the thesis' check of the combination scheduled before a wait, and any
other way of reaching the same sub-DTNU).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

from maneuver.budget import Deadline
from maneuver.problems.dtnu.solvers.coverage import coverage_violated
from maneuver.problems.dtnu.solvers.leaf import TIME_LIMIT, LeafSolver, leaf_problem, solve_leaf
from maneuver.problems.dtnu.solvers.ordering import (
    Action,
    DecisionView,
    NodeOrder,
    ScheduleOption,
    order_progress_first,
)
from maneuver.problems.dtnu.solvers.propagation import Propagator
from maneuver.problems.dtnu.solvers.state import CompiledDtnu, DtnuState
from maneuver.problems.dtnu.solvers.waits import (
    apply_schedule,
    apply_wait,
    outcome_sets,
    outcomes,
    reaction_candidates,
    reactive_strategies,
    wait_duration,
)
from maneuver.search.and_or import Expansion, Kind, SearchTimeUp

DTNU_NODE, D_OR, WAIT, W_OR, AND = "DTNU", "d-OR", "WAIT", "w-OR", "AND"


@dataclass(eq=False, slots=True)
class RtdcNode:
    """A node of the R-TDC search tree.

    ``scheduled``: the controllable a d-OR child schedules at ``state.time``;
    ``occurred``: the outcome ``Λ`` an AND child stands for; ``duration``: the wait
    period of WAIT, w-OR and AND nodes; ``reactions``: an AND node's ``R``
    (uncontrollable -> controllables executed the instant it occurs);
    ``prepared``: child states an AND node computed while being ordered.
    """

    label: str
    state: DtnuState
    scheduled: int | None = None
    occurred: frozenset[int] | None = None
    duration: int = 0
    reactions: dict[int, tuple[int, ...]] = field(default_factory=dict)
    prepared: list[tuple[frozenset[int], DtnuState]] | None = None


@dataclass
class LeafPayload:
    """What a true leaf schedules: ``times`` for controllables left (internal units)."""

    times: dict[int, Any]
    kind: str  # "dtn" (every uncontrollable occurred) or "free" (C' empty)


class RtdcTreeProblem:
    """The R-TDC search tree, as an :class:`~maneuver.search.and_or.AndOrProblem`."""

    def __init__(self, compiled: CompiledDtnu, leaf_solver: LeafSolver, deadline: Deadline,
                 node_order: NodeOrder | None = None, enumeration_limit: int = 64,
                 longest_wait: int | None = None, coverage_check: bool = False) -> None:
        self.compiled = compiled
        self.propagator = Propagator(compiled)
        self.leaf_solver = leaf_solver
        self.deadline = deadline
        #: The d-OR child order, already prepared for this DTNU
        #: (:meth:`~maneuver.problems.dtnu.solvers.ordering.ChildOrder.prepare`).
        self.node_order = node_order if node_order is not None else order_progress_first
        self.enumeration_limit = enumeration_limit
        #: Waits no longer than this many internal units (the unit grid of the
        #: widened search); ``None``: the period of the wait rules.
        self.longest_wait = longest_wait
        #: Close a node whose ``C'`` fails the coverage test
        #: (:mod:`~maneuver.problems.dtnu.solvers.coverage`) as false.
        self.coverage_check = coverage_check
        self.coverage_cuts = 0
        self.leaf_methods: dict[str, int] = {}

    def root(self) -> RtdcNode:
        compiled = self.compiled
        constraints, _, _ = self.propagator.reduce(
            compiled.constraints, {}, compiled.start_time, {})
        state = DtnuState(
            time=compiled.start_time,
            unscheduled=frozenset(range(compiled.n_controllables)),
            waiting=frozenset(range(compiled.n_controllables, compiled.n_timepoints)),
            activated=(), constraints=constraints)
        return RtdcNode(DTNU_NODE, state)

    def key(self, node: RtdcNode) -> Any:
        return node.state.key() if node.label == DTNU_NODE else None

    def expand(self, node: RtdcNode) -> Expansion[RtdcNode]:
        label = node.label
        if label == DTNU_NODE:
            return self._expand_dtnu(node)
        if label == D_OR:
            return Expansion(Kind.OR, D_OR, self._d_or_children(node))
        if label == WAIT:
            return Expansion(Kind.PASS, WAIT, iter((RtdcNode(
                W_OR, node.state, duration=node.duration),)))
        if label == W_OR:
            return Expansion(Kind.OR, W_OR, self._w_or_children(node))
        return Expansion(Kind.AND, AND, self._and_children(node))

    # -- DTNU nodes: isLeaf, else one d-OR child -----------------------------------

    def _count(self, method: str) -> None:
        self.leaf_methods[method] = self.leaf_methods.get(method, 0) + 1

    def _expand_dtnu(self, node: RtdcNode) -> Expansion[RtdcNode]:
        state = node.state
        if state.constraints is None:
            return Expansion(Kind.LEAF, DTNU_NODE, value=False)
        if not state.constraints:
            self._count("free")
            times = dict.fromkeys(state.unscheduled, state.time)
            return Expansion(Kind.LEAF, DTNU_NODE, value=True, payload=LeafPayload(times, "free"))
        if not state.waiting:
            answer = solve_leaf(leaf_problem(state), self.compiled, self.leaf_solver,
                                self.deadline, self.enumeration_limit)
            if answer.method == TIME_LIMIT:  # undecided for want of time: no verdict
                raise SearchTimeUp
            self._count(answer.method)
            payload = LeafPayload(answer.schedule, "dtn") if answer.value else None
            return Expansion(Kind.LEAF, DTNU_NODE, value=answer.value, payload=payload)
        if self.coverage_check and coverage_violated(self.compiled, state):
            self.coverage_cuts += 1
            return Expansion(Kind.LEAF, DTNU_NODE, value=False)
        return Expansion(Kind.PASS, DTNU_NODE, iter((RtdcNode(D_OR, state),)))

    # -- d-OR: schedule one controllable, or wait ----------------------------------

    def _d_or_children(self, node: RtdcNode) -> Iterator[RtdcNode]:
        compiled, state = self.compiled, node.state
        options = []
        for a in sorted(state.unscheduled):
            if self.deadline.expired():  # thousands of controllables: seconds per node
                raise SearchTimeUp
            child, satisfied, killed = apply_schedule(compiled, self.propagator, state, a)
            options.append(ScheduleOption(Action("schedule", compiled.names[a]), a, child,
                                          satisfied, killed))
        duration = wait_duration(compiled, state)
        if duration is not None and self.longest_wait is not None:
            duration = min(duration, self.longest_wait)
        wait = None if duration is None else Action("wait", duration=compiled.to_time(duration))
        actions = tuple(o.action for o in options) + ((wait,) if wait is not None else ())
        view = DecisionView(compiled, state, actions, tuple(options), wait)
        ordered = list(self.node_order(view))
        same_objects = (len(ordered) == len(actions)
                        and {id(a) for a in ordered} == {id(a) for a in actions})
        if not same_objects and Counter(ordered) != Counter(actions):
            raise ValueError("a child order must return a permutation of view.actions; "
                             f"got {ordered!r} for {actions!r}")
        by_id = {id(o.action): o for o in options}
        by_action = None if same_objects else {o.action: o for o in options}
        for action in ordered:
            if action.kind == "wait":
                assert duration is not None
                yield RtdcNode(WAIT, state, duration=duration)
            else:
                option = by_id[id(action)] if by_action is None else by_action[action]
                yield RtdcNode(DTNU_NODE, option.child, scheduled=option.controllable)

    # -- w-OR: reactive wait strategies; AND: outcomes -----------------------------

    def _w_or_children(self, node: RtdcNode) -> Iterator[RtdcNode]:
        compiled, state, duration = self.compiled, node.state, node.duration
        certain, possible = outcome_sets(state, state.time + duration)
        occurring = certain | possible
        lambdas = outcomes(certain, possible)
        candidates = reaction_candidates(compiled, state, occurring, duration)
        ranked = []
        for position, reactions in enumerate(reactive_strategies(candidates)):
            prepared = [(occurred, apply_wait(compiled, self.propagator, state, duration,
                                              reactions, occurred))
                        for occurred in lambdas]
            dead = sum(child.dead for _, child in prepared)
            prepared.sort(key=lambda item: not item[1].dead)  # violated outcomes first
            ranked.append(((dead, position), RtdcNode(
                AND, state, duration=duration, reactions=reactions, prepared=prepared)))
        ranked.sort(key=lambda item: item[0])
        for _, child in ranked:
            yield child

    def _and_children(self, node: RtdcNode) -> Iterator[RtdcNode]:
        assert node.prepared is not None
        for occurred, child in node.prepared:
            yield RtdcNode(DTNU_NODE, child, occurred=occurred)
