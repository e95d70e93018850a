"""Run an R-TDC strategy against one realization of the uncontrollables.

This is the controller agent of thesis §6.2.1.0.1 ("R-TDC Strategy Execution"):
at each node it executes the controllables ``E_i`` at ``s_i``, waits until ``e_i``
reacting to every occurrence as ``R_i`` stipulates, then moves to the child named by
the set of uncontrollables that occurred during the wait.  Nature's side is a
realization: the duration of every contingency link (thesis §2.6), so that ``u``
occurs at ``time(a) + d`` once its activator ``a`` is executed.

The executor is deliberately independent of the strategy search and its
propagation: it only replays the tree on exact times
(:mod:`~maneuver.plugins.backends.temporal.time_values`) and then checks every free constraint
and contingency link of the DTNU (Definition 1).  Time conventions are those of
:mod:`~maneuver.problems.dtnu.strategies.tree`: a wait covers ``[start, end)``, an
occurrence at exactly ``end`` belongs to the next node.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction

from maneuver.plugins.backends.temporal.time_values import Time, time_to_json, to_time
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

DurationChooser = Callable[[ContingencyLink, Fraction, Mapping[str, Fraction]], Fraction]
"""``(link, activation_time, known_times) -> duration``: nature's choice for one link,
made when its activator is executed (``known_times`` holds every time fixed so far,
pending occurrences included)."""


@dataclass(frozen=True)
class ExecutionStep:
    """One strategy node as it was executed: its wait, and what happened in it."""

    start: Time
    end: Time | None
    occurred: frozenset[str]
    executed: tuple[tuple[str, Time], ...]


@dataclass
class Execution:
    """The outcome of one run: every time fixed, every violation, the nodes visited."""

    schedule: dict[str, Time]
    violations: list[str] = field(default_factory=list)
    path: list[ExecutionStep] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when the run satisfied the strategy's structure and the whole DTNU."""
        return not self.violations


def show(value: Time) -> str:
    """A time as the user wrote it: ``15``, ``31/2``, ``inf``."""
    return str(time_to_json(value))


def in_link(link: ContingencyLink, duration: Time) -> bool:
    """True when ``duration`` lies in one of the link's intervals."""
    return any(low <= duration <= high for low, high in link.intervals)


def conjunct_holds(conjunct: Conjunct, times: Mapping[str, Time]) -> bool:
    """Exact test of one conjunct; a timepoint without a time never satisfies it."""
    later = times.get(conjunct.later)
    if later is None:
        return False
    if conjunct.earlier is None:
        return conjunct.lower <= later <= conjunct.upper
    earlier = times.get(conjunct.earlier)
    if earlier is None:
        return False
    return conjunct.lower <= later - earlier <= conjunct.upper


def describe_conjunct(conjunct: Conjunct) -> str:
    """``a2 - u1 in [10, 40]`` or ``a1 in [0, 15]``."""
    left = conjunct.later if conjunct.earlier is None else f"{conjunct.later} - {conjunct.earlier}"
    return f"{left} in [{show(conjunct.lower)}, {show(conjunct.upper)}]"


def describe_constraint(constraint: Constraint) -> str:
    """The disjunction, with its label when it has one."""
    text = " or ".join(describe_conjunct(c) for c in constraint.conjuncts)
    return f"{constraint.label!r}: {text}" if constraint.label else text


class _Run:
    """The mutable state of one execution."""

    def __init__(self, dtnu: DTNU, choose: DurationChooser) -> None:
        self.dtnu = dtnu
        self.choose = choose
        self.controllables = frozenset(dtnu.controllables)
        self.uncontrollables = frozenset(dtnu.uncontrollables)
        self.schedule: dict[str, Fraction] = {}
        self.occurred: dict[str, Fraction] = {}
        self.pending: list[tuple[Fraction, int, str]] = []
        self.pending_time: dict[str, Fraction] = {}
        self.sequence = 0
        self.violations: list[str] = []
        self.path: list[ExecutionStep] = []

    def known_times(self) -> dict[str, Fraction]:
        return {**self.schedule, **self.occurred, **self.pending_time}

    def execute_controllable(self, name: str, time: Fraction, why: str) -> bool:
        """Schedule one controllable and activate its links; False if refused."""
        if name not in self.controllables:
            kind = "an uncontrollable" if name in self.uncontrollables else "not a timepoint"
            self.violations.append(f"{why} asks to execute {name!r} at t={show(time)}, "
                                   f"which is {kind} of the DTNU")
            return False
        if name in self.schedule:
            self.violations.append(f"controllable {name!r} executed twice: at "
                                   f"t={show(self.schedule[name])} and again at t={show(time)} "
                                   f"({why})")
            return False
        self.schedule[name] = time
        for link in self.dtnu.links_activated_by.get(name, ()):
            duration = self.choose(link, time, self.known_times())
            moment = time + duration
            self.pending_time[link.uncontrollable] = moment
            heapq.heappush(self.pending, (moment, self.sequence, link.uncontrollable))
            self.sequence += 1
        return True

    def run_node(self, node: StrategyNode, now: Fraction) -> StrategyNode | None:
        """Execute one node; return the child to move to (None: stop)."""
        start = to_time(node.start)
        if start != now:
            self.violations.append(f"node starts at t={show(start)} but its parent's wait "
                                   f"ended at t={show(now)} (Definition 4: waits must chain)")
        executed: list[tuple[str, Time]] = []
        for name in node.schedule:
            if self.execute_controllable(name, start, f"node at t={show(start)}"):
                executed.append((name, start))
        if node.is_leaf:
            for name, moment in sorted((node.leaf_schedule or {}).items(),
                                       key=lambda item: (item[1], item[0])):
                moment = to_time(moment)
                if moment < start:
                    self.violations.append(f"leaf at t={show(start)} schedules {name!r} in the "
                                           f"past, at t={show(moment)}")
                if self.execute_controllable(name, moment, f"leaf at t={show(start)}"):
                    executed.append((name, moment))
            self.path.append(ExecutionStep(start, None, frozenset(), tuple(executed)))
            return None
        end = to_time(node.end)
        if end < start:
            self.violations.append(f"node at t={show(start)} waits until t={show(end)}, "
                                   f"before it starts")
            self.path.append(ExecutionStep(start, end, frozenset(), tuple(executed)))
            return None
        occurred: set[str] = set()
        while self.pending and self.pending[0][0] < end:
            moment, _, name = heapq.heappop(self.pending)
            del self.pending_time[name]
            self.occurred[name] = moment
            occurred.add(name)
            for reaction in node.reactions.get(name, ()):
                if self.execute_controllable(reaction, moment,
                                             f"reaction to {name!r} in the wait at "
                                             f"t={show(start)}"):
                    executed.append((reaction, moment))
        outcome = frozenset(occurred)
        self.path.append(ExecutionStep(start, end, outcome, tuple(executed)))
        child = node.children.get(outcome)
        if child is None:
            self.violations.append(
                f"strategy failure: the wait [{show(start)}, {show(end)}) saw "
                f"{sorted(outcome)} occur, and the node has no child for that outcome "
                f"(children: {sorted(sorted(key) for key in node.children)})")
        return child

    def finish(self) -> None:
        """Let every pending occurrence happen, then check the whole DTNU."""
        while self.pending:
            moment, _, name = heapq.heappop(self.pending)
            del self.pending_time[name]
            self.occurred[name] = moment
        for name in self.dtnu.controllables:
            if name not in self.schedule:
                self.violations.append(f"controllable {name!r} was never executed")
        for link in self.dtnu.links:
            activation = self.schedule.get(link.activator)
            moment = self.occurred.get(link.uncontrollable)
            if activation is None or moment is None:
                self.violations.append(f"uncontrollable {link.uncontrollable!r} never occurred "
                                       f"(its activator {link.activator!r} was never executed)")
            elif not in_link(link, moment - activation):
                self.violations.append(f"contingency link {link.label or link.uncontrollable!r}: "
                                       f"{link.uncontrollable} - {link.activator} = "
                                       f"{show(moment - activation)} is outside every interval")
        times = {**self.schedule, **self.occurred}
        for constraint in self.dtnu.constraints:
            if not any(conjunct_holds(c, times) for c in constraint.conjuncts):
                values = ", ".join(f"{v}={show(times[v])}" if v in times else f"{v} unset"
                                   for v in sorted(constraint.timepoints()))
                self.violations.append(f"constraint {describe_constraint(constraint)} "
                                       f"violated ({values})")


def simulate(dtnu: DTNU, strategy: StrategyNode, choose: DurationChooser) -> Execution:
    """Run ``strategy`` with nature choosing each duration through ``choose``.

    The durations are asked for when each activator is executed, which is exactly
    the information nature has in the game of thesis §6.2.1 (the agent never sees
    them before the occurrence).  Used by :func:`execute` and by the validator.
    """
    run = _Run(dtnu, choose)
    node: StrategyNode | None = strategy
    now = to_time(strategy.start)
    while node is not None:
        child = run.run_node(node, now)
        if node.end is not None:
            now = to_time(node.end)
        node = child
    run.finish()
    return Execution(schedule={**run.schedule, **run.occurred}, violations=run.violations,
                     path=run.path)


def check_durations(dtnu: DTNU, durations: Mapping[str, object]) -> dict[str, Fraction]:
    """Exact, finite durations inside their links' intervals, else ``ValueError``."""
    exact: dict[str, Fraction] = {}
    for name, value in durations.items():
        link = dtnu.link_of.get(name)
        if link is None:
            raise ValueError(f"duration given for {name!r}, which is not an uncontrollable "
                             f"timepoint of the DTNU")
        duration = to_time(value)
        if not isinstance(duration, Fraction):
            raise ValueError(f"duration of {name!r} must be finite, got {value!r}")
        if not in_link(link, duration):
            intervals = " or ".join(f"[{show(x)}, {show(y)}]" for x, y in link.intervals)
            raise ValueError(f"duration {show(duration)} of {name!r} lies outside its "
                             f"contingency link {intervals}")
        exact[name] = duration
    return exact


def execute(dtnu: DTNU, strategy: StrategyNode, durations: Mapping[str, object]) -> Execution:
    """Execute ``strategy`` on ``dtnu`` when each link ``(a, I, u)`` takes ``durations[u]``.

    Returns the times of every timepoint that got one, the nodes visited, and every
    violation as a readable sentence: strategy failures (no child for an outcome,
    a controllable executed twice or never, a wait that does not chain) and every
    free constraint or contingency link not satisfied, on exact arithmetic.
    Raises ``ValueError`` when a duration lies outside its link's intervals, or
    is missing for a link whose activator gets executed.
    """
    exact = check_durations(dtnu, durations)

    def choose(link: ContingencyLink, _activation: Fraction,
               _known: Mapping[str, Fraction]) -> Fraction:
        if link.uncontrollable not in exact:
            raise ValueError(f"no duration given for {link.uncontrollable!r}, activated by "
                             f"{link.activator!r}")
        return exact[link.uncontrollable]

    return simulate(dtnu, strategy, choose)
