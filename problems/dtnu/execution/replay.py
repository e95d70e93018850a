"""A forkable replay of an R-TDC strategy: many realizations for the price of a few.

The validator (:mod:`~maneuver.problems.dtnu.execution.strategy_validator`) replays
thousands of realizations that mostly share a prefix of nature's choices: the game
tree over critical durations branches at each activation.  Replaying each one from
scratch with :func:`~maneuver.problems.dtnu.execution.controller.simulate` repeats the
shared prefix every time and checks every constraint at the end of every run.  This
module runs the same agent (thesis §6.2.1.0.1, the conventions of
:mod:`~maneuver.problems.dtnu.strategies.tree`) as an explicit state machine that
stops at each of nature's choices, so that the state can be *copied* there and every
candidate duration continues from the copy (:meth:`Replay.fork`); each constraint is
checked once, as soon as the last of its timepoints gets its time (times never change
once fixed, so this is the check of the end of the run, done earlier).

It only decides pass or fail: a failing realization is replayed again by
:func:`~maneuver.problems.dtnu.execution.controller.simulate`, the executor that
writes the violations, and the validator spot-checks passing realizations with it.
Like that executor it knows nothing of the search: it reads only the DTNU and the
strategy, on exact times (``Fraction`` or ``int``: only ``+``, ``-`` and comparisons).
Control flow mirrors ``controller._Run`` step for step (same order of executions, of
occurrences and of nature's choices), so that a realization means the same thing to
both; :func:`supported` says when the DTNU is regular enough for that mirror.
"""

from __future__ import annotations

import heapq
from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction

from maneuver.plugins.backends.temporal.time_values import Time, to_time
from maneuver.problems.dtnu.model import DTNU, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

_ENTER, _SCHEDULE, _LEAF, _WAIT, _REACT, _FINISH, _DONE = range(7)
_NOTHING: frozenset[str] = frozenset()


Number = int | Fraction | float
"""A time of the replay: an ``int`` (a multiple of ``1 / scale``) or, unscaled, a
``Fraction``; ``float`` only for ``+-inf``."""


class Inexact(ArithmeticError):
    """A time is not a multiple of ``1 / scale``: replay again unscaled."""


def supported(dtnu: DTNU) -> bool:
    """True when timepoint names are disjoint, each uncontrollable has one link and
    every activator is controllable: the DTNUs of Definition 1 (the instance checks
    enforce it; hand-built ones may not), on which this replay mirrors the executor.
    """
    controllables = set(dtnu.controllables)
    uncontrollables = set(dtnu.uncontrollables)
    if len(controllables) != len(dtnu.controllables) or controllables & uncontrollables:
        return False
    ends = [link.uncontrollable for link in dtnu.links]
    return (len(set(ends)) == len(ends) and set(ends) <= uncontrollables
            and all(link.activator in controllables for link in dtnu.links))


@dataclass(frozen=True)
class _Node:
    """A strategy node with its times converted once (the executor's ``to_time`` per step)."""

    start: Number
    end: Number | None
    schedule: tuple[str, ...]
    leaf: tuple[tuple[str, Number], ...]
    reactions: Mapping[str, tuple[str, ...]]
    children: Mapping[frozenset[str], StrategyNode]


class Compiled:
    """What every replay of one (DTNU, strategy) pair shares: converted nodes, the
    constraints of each timepoint, the links each controllable activates.

    With ``scale``, every time is the integer ``time * scale`` (exact: a time that is
    not a multiple of ``1 / scale`` raises :class:`Inexact`), so that the replay
    compares and adds Python integers instead of fractions; without, it keeps the
    executor's fractions."""

    def __init__(self, dtnu: DTNU, strategy: StrategyNode, scale: int | None = None) -> None:
        self.dtnu = dtnu
        self.strategy = strategy
        self.scale = scale
        self.controllables = frozenset(dtnu.controllables)
        self.activates = {name: tuple(links) for name, links in dtnu.links_activated_by.items()}
        self.intervals = {link.uncontrollable: tuple((self.exact(low), self.exact(high))
                                                     for low, high in link.intervals)
                          for link in dtnu.links}
        self.constraints = tuple(
            tuple((c.later, c.earlier, self.exact(c.lower), self.exact(c.upper))
                  for c in constraint.conjuncts)
            for constraint in dtnu.constraints)
        self.sizes = [len(c.timepoints()) for c in dtnu.constraints]
        watching: dict[str, list[int]] = {}
        for index, constraint in enumerate(dtnu.constraints):
            for name in constraint.timepoints():
                watching.setdefault(name, []).append(index)
        self.watching = {name: tuple(ids) for name, ids in watching.items()}
        self.nodes: dict[int, _Node] = {}

    def exact(self, value: object) -> Number:
        """``value`` in the units of the replay (``+-inf`` stays a float)."""
        time: Time = to_time(value)
        if self.scale is None or not isinstance(time, Fraction):
            return time
        units, rest = divmod(time.numerator * self.scale, time.denominator)
        if rest:
            raise Inexact(f"{time} is not a multiple of 1/{self.scale}")
        return units

    def fraction(self, value: Number) -> Time:
        """Inverse of :meth:`exact`."""
        if self.scale is None or not isinstance(value, int):
            return value
        return Fraction(value, self.scale)

    def node(self, node: StrategyNode) -> _Node:
        """The converted form of ``node`` (built on first visit)."""
        found = self.nodes.get(id(node))
        if found is None:
            # the executor's order: by the times as written, then by name
            leaf = tuple((name, self.exact(moment)) for name, moment in sorted(
                (node.leaf_schedule or {}).items(), key=lambda item: (item[1], item[0])))
            found = _Node(self.exact(node.start),
                          None if node.end is None else self.exact(node.end),
                          tuple(node.schedule), leaf, node.reactions, node.children)
            self.nodes[id(node)] = found
        return found

    def start(self) -> Replay:
        """A replay at the root, before anything is executed."""
        replay = Replay(self)
        replay.node = self.node(self.strategy)
        replay.now = replay.node.start
        return replay


class Replay:
    """The state of one run, stopped at nature's next choice (:attr:`asking`)."""

    __slots__ = ("asking", "asking_at", "choices", "compiled", "executed", "failed", "index",
                 "known", "node", "now", "occurred_here", "pending", "reacting", "remaining",
                 "sequence", "stage")

    def __init__(self, compiled: Compiled) -> None:
        self.compiled = compiled
        self.node: _Node | None = None
        self.now: Number = 0
        self.stage = _ENTER
        self.index = 0
        self.known: dict[str, Number] = {}
        self.remaining = list(compiled.sizes)
        self.pending: list[tuple[Number, int, str]] = []
        self.sequence = 0
        self.executed = 0
        self.failed = False
        self.asking: list[ContingencyLink] = []
        self.asking_at: Number = 0
        self.occurred_here: set[str] = set()
        self.reacting: tuple[str, Number, tuple[str, ...]] | None = None
        self.choices: tuple[tuple[str, Number], ...] = ()

    def fork(self) -> Replay:
        """An independent copy of this state (the containers that change are copied)."""
        other = Replay.__new__(Replay)
        other.compiled = self.compiled
        other.node = self.node
        other.now = self.now
        other.stage = self.stage
        other.index = self.index
        other.known = dict(self.known)
        other.remaining = list(self.remaining)
        other.pending = list(self.pending)
        other.sequence = self.sequence
        other.executed = self.executed
        other.failed = self.failed
        other.asking = list(self.asking)
        other.asking_at = self.asking_at
        other.occurred_here = set(self.occurred_here)
        other.reacting = self.reacting
        other.choices = self.choices
        return other

    # -- nature's side -------------------------------------------------------------

    def question(self) -> tuple[ContingencyLink, Number] | None:
        """Run to nature's next choice: ``(link, activation time)``; None once done."""
        asking = self.asking
        if not asking and self.stage != _DONE:
            self._run()
        return (asking[0], self.asking_at) if asking else None

    def answer(self, duration: Number) -> None:
        """Nature's duration for the link :meth:`question` returned."""
        link = self.asking.pop(0)
        if not any(low <= duration <= high
                   for low, high in self.compiled.intervals[link.uncontrollable]):
            self.failed = True
        moment = self.asking_at + duration
        self.known[link.uncontrollable] = moment
        heapq.heappush(self.pending, (moment, self.sequence, link.uncontrollable))
        self.sequence += 1
        self.choices += ((link.uncontrollable, duration),)

    # -- the agent's side (mirrors controller._Run) ---------------------------------

    def _fix(self, name: str) -> None:
        """``name`` got its final time: check the constraints it completes."""
        remaining = self.remaining
        for index in self.compiled.watching.get(name, ()):
            remaining[index] -= 1
            if remaining[index] == 0 and not self._holds(index):
                self.failed = True

    def _holds(self, index: int) -> bool:
        # Called once every timepoint of the constraint is fixed, or at the end when
        # nothing is pending any more: ``known`` then holds exactly the fixed times the
        # constraint reads (a pending time is in ``known`` early, with its final value).
        # The test of controller.conjunct_holds: a timepoint without a time fails it.
        known = self.known
        for later, earlier, lower, upper in self.compiled.constraints[index]:
            value = known.get(later)
            if value is None:
                continue
            if earlier is not None:
                other = known.get(earlier)
                if other is None:
                    continue
                value -= other
            if lower <= value <= upper:
                return True
        return False

    def _execute(self, name: str, time: Number) -> None:
        if name not in self.compiled.controllables or name in self.known:
            self.failed = True
            return
        self.known[name] = time
        self.executed += 1
        self._fix(name)
        links = self.compiled.activates.get(name)
        if links:
            self.asking.extend(links)
            self.asking_at = time

    def _run(self) -> None:
        """The agent's work up to nature's next choice or the end of the run: the loop of
        ``controller.simulate`` and ``_Run.run_node``, one stage at a time, with the
        stage kept in the state so that the run can resume (or be forked) there."""
        asking = self.asking
        execute = self._execute
        node, stage, index = self.node, self.stage, self.index
        while not asking:
            if stage == _ENTER:
                if node.start != self.now:
                    self.failed = True
                stage, index = _SCHEDULE, 0
            elif stage == _SCHEDULE:
                if index < len(node.schedule):
                    index += 1
                    execute(node.schedule[index - 1], node.start)
                elif node.end is None:
                    stage, index = _LEAF, 0
                elif node.end < node.start:
                    self.failed = True
                    stage = _FINISH  # the executor stops waiting there, then finishes
                else:
                    stage = _WAIT
                    self.occurred_here = set()
            elif stage == _LEAF:
                if index < len(node.leaf):
                    name, moment = node.leaf[index]
                    index += 1
                    if moment < node.start:
                        self.failed = True
                    execute(name, moment)
                else:
                    stage = _FINISH
            elif stage == _WAIT:
                pending = self.pending
                if pending and pending[0][0] < node.end:
                    moment, _, name = heapq.heappop(pending)
                    self.occurred_here.add(name)
                    self._fix(name)
                    answers = node.reactions.get(name)
                    if answers:
                        self.reacting = (name, moment, tuple(answers))
                        stage, index = _REACT, 0
                else:
                    here = self.occurred_here
                    child = node.children.get(frozenset(here) if here else _NOTHING)
                    if child is None:
                        self.failed = True
                        stage = _FINISH
                    else:
                        self.now = node.end
                        node = self.compiled.node(child)
                        stage = _ENTER
            elif stage == _REACT:
                _, moment, answers = self.reacting
                if index < len(answers):
                    index += 1
                    execute(answers[index - 1], moment)
                else:
                    stage = _WAIT
            elif stage == _FINISH:
                self._finish()
                stage = _DONE
                break
            else:
                break
        self.node, self.stage, self.index = node, stage, index

    def _finish(self) -> None:
        """The executor's ``finish``: pending occurrences happen, then the global checks."""
        while self.pending:
            _, _, name = heapq.heappop(self.pending)
            self._fix(name)
        compiled = self.compiled
        if self.executed != len(compiled.controllables):
            self.failed = True  # a controllable never executed, so a link never activated
        if any(self.remaining):  # a constraint names a timepoint that got no time
            for index, left in enumerate(self.remaining):
                if left and not self._holds(index):
                    self.failed = True
