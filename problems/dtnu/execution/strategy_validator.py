"""Check an R-TDC strategy against many realizations of the uncontrollables.

A strategy is valid when *every* outcome of the uncontrollables leads the agent of
thesis §6.2.1.0.1 to satisfy every constraint (Definition 2, "a strategy is
valid if, for every possible occurrence of the uncontrollable timepoints ...").
The outcomes form a continuum, so this module plays nature adversarially on the
points where a strategy can break:

1. every combination of the interval ends of every link (when the product is small);
2. a game tree over *critical* durations
   (:mod:`~maneuver.problems.dtnu.execution.critical_durations`), enumerated
   exhaustively up to a cap: when an activator is executed at ``t_a``, its
   uncontrollable may occur at every wait boundary and fixed time of the strategy,
   at every time a constraint bound makes critical relative to a time already fixed
   or fixed later by the strategy, at interval ends and midpoints, and a tiny exact
   ``epsilon`` either side of each (so ``end - epsilon`` falls inside the wait,
   ``end`` in the next one);
3. when that tree is too large, every critical duration of each link once (the
   others at random); then random walks over critical durations and random exact
   draws (fractions) inside the intervals, all from a seeded generator.

Every realization is replayed by the agent of
:mod:`~maneuver.problems.dtnu.execution.replay`, which mirrors
:func:`~maneuver.problems.dtnu.execution.controller.simulate` on integer times (a
common scale of every number involved) and can be forked where nature chooses: the
game tree of phase 2 is walked depth first, each leaf continuing from the state of
its parent's choice instead of being replayed from the root, and each constraint is
checked once, when its last timepoint gets its time.  Neither knows anything of the
search.  Every failing realization (and a few passing ones, :data:`SPOT_CHECK_EVERY`)
is replayed again by ``simulate``, whose sentences and verdict are the ones
reported; a failure is returned with the durations that reproduce it through
:func:`~maneuver.problems.dtnu.execution.controller.execute`.  The realizations, their
order and the report are those of ``simulate`` replaying every one from scratch
(``validate_strategy(..., reference=True)``; the tests compare both).
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from fractions import Fraction

from maneuver.budget import Deadline
from maneuver.plugins.backends.temporal.time_values import Time, is_finite
from maneuver.problems.dtnu.execution.controller import simulate
from maneuver.problems.dtnu.execution.critical_durations import (
    RANDOM_DENOMINATORS,
    CriticalDurations,
    common_scale,
    strategy_nodes,
)
from maneuver.problems.dtnu.execution.replay import Compiled, Inexact, Number, Replay, supported
from maneuver.problems.dtnu.model import DTNU, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

__all__ = ["RANDOM_DENOMINATORS", "SPOT_CHECK_EVERY", "CriticalDurations", "Durations",
           "ValidationReport", "common_scale", "strategy_nodes", "validate_strategy"]

Durations = dict[str, Time]

SPOT_CHECK_EVERY = 512
"""Besides every failure, the executor replays again the passing realizations numbered
1, 2, 4, 8, ... and every 512th: a cheap, permanent cross-check of the fast replay."""


@dataclass
class ValidationReport:
    """How many distinct realizations were replayed and those that broke the strategy.

    ``failures`` pairs each failing realization (a duration for every link; replay it
    with :func:`~maneuver.problems.dtnu.execution.controller.execute`) with its violations.
    ``exhaustive`` says the critical-duration game tree was enumerated completely:
    every critical duration of every link in every reachable combination.  It is
    the strongest evidence this module gives, not a proof over the continuum.
    ``executor_replays`` counts the realizations the executor itself replayed again
    (every failure and the spot checks of the fast replay).
    """

    checked: int
    failures: list[tuple[Durations, list[str]]] = field(default_factory=list)
    exhaustive: bool = False
    stopped_by_deadline: bool = False
    executor_replays: int = 0

    @property
    def ok(self) -> bool:
        """True when no replayed realization violated anything."""
        return not self.failures


class _Validation:
    """Replays realizations, remembering those already seen and the failures."""

    def __init__(self, dtnu: DTNU, strategy: StrategyNode, max_failures: int,
                 deadline: Deadline | None = None, minimum: int = 0,
                 reference: bool = False, scaled: bool = True) -> None:
        self.dtnu = dtnu
        self.strategy = strategy
        self.max_failures = max_failures
        self.deadline = deadline
        self.minimum = minimum
        self.stopped_by_deadline = False
        self.critical = CriticalDurations(dtnu, strategy)
        self.compiled: Compiled | None = None
        if not reference and supported(dtnu):
            scale = common_scale(dtnu, self.critical) if scaled else None
            self.compiled = Compiled(dtnu, strategy, scale)
        self.scaled_candidates: dict[tuple[str, Number, tuple[tuple[str, Number], ...]],
                                     list[Number]] = {}
        self.random_bounds: dict[str, list[tuple[Number, Number]]] = {}
        self.seen: set[tuple[tuple[str, Number], ...]] = set()
        self.checked = 0
        self.executor_replays = 0
        self.failures: list[tuple[Durations, list[str]]] = []

    def candidates(self, link: ContingencyLink, activation: Number,
                   known: Mapping[str, Number]) -> list[Number]:
        """:meth:`CriticalDurations.candidates` in the units of the replay (cached)."""
        compiled = self.compiled
        if compiled is None or compiled.scale is None:
            return self.critical.candidates(link, activation, known)
        u = link.uncontrollable
        partners = self.critical.partners.get(u, {})
        anchored = tuple(sorted((w, known[w]) for w in partners if w in known))
        key = (u, activation, anchored)
        found = self.scaled_candidates.get(key)
        if found is None:
            fraction = compiled.fraction
            found = [compiled.exact(d) for d in self.critical.candidates(
                link, fraction(activation), {w: fraction(t) for w, t in anchored})]
            self.scaled_candidates[key] = found
        return found

    def random_duration(self, link: ContingencyLink, rng: random.Random) -> Number:
        """:meth:`CriticalDurations.random_duration` in the units of the replay."""
        compiled = self.compiled
        if compiled is None or compiled.scale is None:
            return self.critical.random_duration(link, rng)
        bounds = self.random_bounds.get(link.uncontrollable)
        if bounds is None:
            far = compiled.exact(self.critical.far)
            bounds = []
            for low, high in link.intervals:
                low_units = compiled.exact(low)
                bounds.append((low_units, compiled.exact(high) if is_finite(high)
                               else low_units + far))
            self.random_bounds[link.uncontrollable] = bounds
        # the same draws from ``rng`` as CriticalDurations.random_duration, on integers
        low, high = rng.choice(bounds)
        denominator = rng.choice(RANDOM_DENOMINATORS)
        units, rest = divmod((high - low) * rng.randint(0, denominator), denominator)
        if rest:
            raise Inexact(f"a random draw in {link.uncontrollable}'s link")
        return low + units

    @property
    def full(self) -> bool:
        """Enough failures found, or the deadline passed after the minimum of replays."""
        if len(self.failures) >= self.max_failures:
            return True
        if (self.deadline is not None and self.checked >= self.minimum
                and self.deadline.expired()):
            self.stopped_by_deadline = True
            return True
        return False

    def replay(self, choose: Callable[[ContingencyLink, Fraction, Mapping[str, Fraction]],
                                      Fraction]) -> bool:
        """Run once with ``choose``; True when the realization was new."""
        if self.compiled is None:
            return self._replay_reference(choose)
        run = self.compiled.start()
        question = run.question()
        while question is not None:
            link, activation = question
            run.answer(choose(link, activation, run.known))
            question = run.question()
        return self._record(run)

    def _record(self, run: Replay) -> bool:
        """Count a finished fast replay; a failure (and a few passes) is replayed again by
        the executor, whose verdict and sentences are the ones reported."""
        key = run.choices
        if key in self.seen:
            return False
        self.seen.add(key)
        self.checked += 1
        checked = self.checked
        if run.failed or checked & (checked - 1) == 0 or checked % SPOT_CHECK_EVERY == 0:
            fraction = run.compiled.fraction
            chosen = {u: fraction(d) for u, d in key}
            durations: Durations = {
                link.uncontrollable: chosen.get(link.uncontrollable,
                                                Fraction(link.intervals[0][0]))
                for link in self.dtnu.links}
            violations = simulate(self.dtnu, self.strategy,
                                  lambda link, _a, _k: chosen[link.uncontrollable]).violations
            self.executor_replays += 1
            if run.failed and not violations:
                violations = ["the fast replay failed this realization but the executor "
                              "passed it (a bug of the replay: rejected to stay sound)"]
            if violations:
                self.failures.append((durations, violations))
        return True

    def _replay_reference(self, choose: Callable[[ContingencyLink, Fraction,
                                                  Mapping[str, Fraction]], Fraction]) -> bool:
        """Run once with ``choose`` through the executor itself (the reference path)."""
        chosen: dict[str, Fraction] = {}
        order: list[tuple[str, Fraction]] = []

        def record(link: ContingencyLink, activation: Fraction,
                   known: Mapping[str, Fraction]) -> Fraction:
            duration = choose(link, activation, known)
            chosen[link.uncontrollable] = duration
            order.append((link.uncontrollable, duration))
            return duration

        execution = simulate(self.dtnu, self.strategy, record)
        durations: Durations = {
            link.uncontrollable: chosen.get(link.uncontrollable, Fraction(link.intervals[0][0]))
            for link in self.dtnu.links}
        key = tuple(order)
        if key in self.seen:
            return False
        self.seen.add(key)
        self.checked += 1
        if execution.violations:
            self.failures.append((durations, execution.violations))
        return True

    def fixed_durations(self, durations: Mapping[str, Fraction]) -> bool:
        if self.compiled is not None:
            durations = {u: self.compiled.exact(d) for u, d in durations.items()}
        return self.replay(lambda link, _a, _k: durations[link.uncontrollable])

    def interval_end_products(self, cap: int) -> None:
        """Phase 1: every combination of interval ends, when there are at most ``cap``."""
        choices = [self.critical.interval_ends(link) for link in self.dtnu.links]
        total = 1
        for options in choices:
            total *= len(options)
        if total > cap:
            return
        names = [link.uncontrollable for link in self.dtnu.links]
        for combination in itertools.product(*choices):
            if self.full:
                return
            self.fixed_durations(dict(zip(names, combination, strict=True)))

    def critical_tree(self, cap: int) -> bool:
        """Phase 2: depth-first over critical durations; True when it ran to the end.

        The leaves come in the order of the reference enumeration below (the last
        choice varies fastest) and at most ``cap`` of them are replayed; the fast path
        forks the replay at each choice instead of replaying every leaf from the root.
        """
        if self.compiled is None:
            return self._critical_tree_reference(cap)
        if cap <= 0 or self.full:
            return False
        candidates = self.candidates
        frames: list[list] = []  # per choice: [replay stopped there, candidates, next index]
        run = self.compiled.start()
        leaves = 0
        while True:
            question = run.question()
            if question is not None:
                link, activation = question
                options = candidates(link, activation, run.known)
                frames.append([run, options, 1])
                child = run.fork() if len(options) > 1 else run
                child.answer(options[0])
                run = child
                continue
            self._record(run)
            leaves += 1
            while frames and frames[-1][2] >= len(frames[-1][1]):
                frames.pop()
            if not frames:
                return True
            if leaves >= cap or self.full:
                return False
            frame = frames[-1]
            parent, options, index = frame
            frame[2] += 1
            run = parent.fork() if index + 1 < len(options) else parent
            run.answer(options[index])

    def _critical_tree_reference(self, cap: int) -> bool:
        """Phase 2 replaying every leaf from the root through the executor."""
        stack: list[list[int]] = []  # per decision: [index chosen, number of candidates]
        runs = 0
        while runs < cap and not self.full:
            depth = 0

            def choose(link: ContingencyLink, activation: Fraction,
                       known: Mapping[str, Fraction]) -> Fraction:
                nonlocal depth
                options = self.critical.candidates(link, activation, known)
                if depth == len(stack):
                    stack.append([0, len(options)])
                index = min(stack[depth][0], len(options) - 1)
                depth += 1
                return options[index]

            self.replay(choose)
            runs += 1
            del stack[depth:]
            while stack and stack[-1][0] + 1 >= stack[-1][1]:
                stack.pop()
            if not stack:
                return True
            stack[-1][0] += 1
        return False

    def each_critical_duration(self, rng: random.Random) -> None:
        """Phase 3a: every critical duration of each link once, the others at random
        (used when the game tree was too large to cover)."""
        for name in self.dtnu.uncontrollables:
            index = 0
            while not self.full:
                exhausted = [True]
                self.replay(self._pinned(name, index, exhausted, rng))
                if exhausted[0]:
                    break
                index += 1

    def _pinned(self, name: str, index: int, exhausted: list[bool],
                rng: random.Random) -> Callable[[ContingencyLink, Fraction,
                                                 Mapping[str, Fraction]], Fraction]:
        """A chooser taking candidate ``index`` for ``name`` and random ones elsewhere;
        ``exhausted[0]`` tells whether ``index`` was the last candidate."""

        def choose(link: ContingencyLink, activation: Fraction,
                   known: Mapping[str, Fraction]) -> Fraction:
            options = self.candidates(link, activation, known)
            if link.uncontrollable != name:
                return rng.choice(options)
            exhausted[0] = index + 1 >= len(options)
            return options[min(index, len(options) - 1)]

        return choose

    def random_walks(self, count: int, rng: random.Random) -> None:
        """Phase 3b: random critical durations, one link at a time, as nature goes."""
        for _ in range(count):
            if self.full:
                return
            self.replay(lambda link, activation, known:
                        rng.choice(self.candidates(link, activation, known)))

    def random_draws(self, count: int, rng: random.Random) -> None:
        """Phase 3c: exact random durations inside the intervals."""
        for _ in range(count):
            if self.full:
                return
            self.replay(lambda link, _a, _k: self.random_duration(link, rng))


def validate_strategy(dtnu: DTNU, strategy: StrategyNode, *, samples: int = 200,
                      seed: int | None = 0, exhaustive_limit: int = 4096,
                      max_failures: int = 20, deadline: Deadline | None = None,
                      minimum: int = 64, reference: bool = False) -> ValidationReport:
    """Replay ``strategy`` on the realizations described in the module docstring.

    ``samples`` random walks over critical durations and as many uniform exact
    draws complete the deterministic phases (deterministic for a given ``seed``).
    ``exhaustive_limit`` caps the interval-end product and the critical-duration
    game tree; the report says whether the latter was covered completely.  The
    search stops early once ``max_failures`` failing realizations are found, or once
    ``deadline`` has passed and at least ``minimum`` realizations were replayed
    (``stopped_by_deadline`` in the report).

    The realizations are replayed by the forkable replay of
    :mod:`~maneuver.problems.dtnu.execution.replay` (exact integer times on a common
    scale, the game tree shared between its leaves); every failure it finds, and the
    passing realizations numbered by :data:`SPOT_CHECK_EVERY`, are replayed again by
    :func:`~maneuver.problems.dtnu.execution.controller.simulate`, whose verdict is
    the one reported.  ``reference=True`` replays every realization with ``simulate``
    alone (the same realizations, in the same order: the tests compare both).
    """
    if not reference:
        try:
            return _validate(dtnu, strategy, samples, seed, exhaustive_limit,
                             _Validation(dtnu, strategy, max_failures, deadline, minimum))
        except Inexact:
            pass  # a time finer than the common scale: the same replays on fractions
    return _validate(dtnu, strategy, samples, seed, exhaustive_limit,
                     _Validation(dtnu, strategy, max_failures, deadline, minimum,
                                 reference=reference, scaled=False))


def _validate(dtnu: DTNU, strategy: StrategyNode, samples: int, seed: int | None,
              exhaustive_limit: int, validation: _Validation) -> ValidationReport:
    """The phases of the module docstring, in order."""
    validation.interval_end_products(exhaustive_limit)
    exhaustive = validation.critical_tree(exhaustive_limit)
    rng = random.Random(seed)
    if not exhaustive:
        validation.each_critical_duration(rng)
    validation.random_walks(samples, rng)
    validation.random_draws(samples, rng)
    return ValidationReport(checked=validation.checked, failures=validation.failures,
                            exhaustive=exhaustive and not validation.full,
                            stopped_by_deadline=validation.stopped_by_deadline,
                            executor_replays=validation.executor_replays)
