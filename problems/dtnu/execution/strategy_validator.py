"""Check an R-TDC strategy against many realizations of the uncontrollables.

A strategy is valid when *every* outcome of the uncontrollables leads the agent of
thesis §6.2.1.0.1 to satisfy every constraint (Definition 2, "a strategy is
valid if, for every possible occurrence of the uncontrollable timepoints ...").
The outcomes form a continuum, so this module plays nature adversarially on the
points where a strategy can break:

1. every combination of the interval ends of every link (when the product is small);
2. a game tree over *critical* durations, enumerated exhaustively up to a cap: when
   an activator is executed at ``t_a``, its uncontrollable may occur at every wait
   boundary and fixed time of the strategy, at every time a constraint bound makes
   critical relative to a time already fixed or fixed later by the strategy, at
   interval ends and midpoints, and a tiny exact ``epsilon`` either side of each
   (so ``end - epsilon`` falls inside the wait, ``end`` in the next one);
3. when that tree is too large, every critical duration of each link once (the
   others at random); then random walks over critical durations and random exact
   draws (fractions) inside the intervals, all from a seeded generator.

Every realization is replayed by :func:`~maneuver.problems.dtnu.execution.controller.simulate`,
which knows nothing of the search; a failure is returned with the durations that
reproduce it through :func:`~maneuver.problems.dtnu.execution.controller.execute`.
"""

from __future__ import annotations

import itertools
import random
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field
from fractions import Fraction

from maneuver.budget import Deadline
from maneuver.plugins.backends.temporal.time_values import Time, is_finite
from maneuver.problems.dtnu.execution.controller import in_link, simulate
from maneuver.problems.dtnu.model import DTNU, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

Durations = dict[str, Time]


@dataclass
class ValidationReport:
    """How many distinct realizations were replayed and those that broke the strategy.

    ``failures`` pairs each failing realization (a duration for every link; replay it
    with :func:`~maneuver.problems.dtnu.execution.controller.execute`) with its violations.
    ``exhaustive`` says the critical-duration game tree was enumerated completely:
    every critical duration of every link in every reachable combination.  It is
    the strongest evidence this module gives, not a proof over the continuum.
    """

    checked: int
    failures: list[tuple[Durations, list[str]]] = field(default_factory=list)
    exhaustive: bool = False
    stopped_by_deadline: bool = False

    @property
    def ok(self) -> bool:
        """True when no replayed realization violated anything."""
        return not self.failures


def strategy_nodes(strategy: StrategyNode) -> Iterator[StrategyNode]:
    """Every node of the tree (a node shared by two parents is given once)."""
    seen: set[int] = set()
    stack = [strategy]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen.add(id(node))
        yield node
        stack.extend(node.children.values())


class CriticalDurations:
    """The candidate durations of each link, given where its activator fell.

    Built once per (DTNU, strategy): the fixed times of the strategy (wait starts,
    ends, leaf times), the constraint bounds that relate each uncontrollable (or a
    controllable executed in reaction to it) to another timepoint, the absolute
    bounds on those, and an ``epsilon`` below every gap between the numbers involved.
    """

    def __init__(self, dtnu: DTNU, strategy: StrategyNode) -> None:
        self.dtnu = dtnu
        fixed: set[Fraction] = set()
        reacting: dict[str, set[str]] = {u: {u} for u in dtnu.uncontrollables}
        for node in strategy_nodes(strategy):
            fixed.add(Fraction(node.start))
            if node.end is not None:
                fixed.add(Fraction(node.end))
            fixed.update(Fraction(t) for t in (node.leaf_schedule or {}).values())
            for u, answer in node.reactions.items():
                reacting.setdefault(u, {u}).update(answer)
        self.fixed = sorted(fixed)
        self.offsets: dict[str, set[Fraction]] = {}
        self.absolute: dict[str, set[Fraction]] = {}
        self.partners: dict[str, dict[str, set[Fraction]]] = {}
        for u, family in reacting.items():
            offsets: set[Fraction] = {Fraction(0)}
            absolute: set[Fraction] = set()
            partners: dict[str, set[Fraction]] = {}
            for constraint in dtnu.constraints:
                for conjunct in constraint.conjuncts:
                    if not family.intersection(conjunct.timepoints()):
                        continue
                    bounds = [b for b in (conjunct.lower, conjunct.upper) if is_finite(b)]
                    if conjunct.is_unary:
                        absolute.update(bounds)
                        continue
                    both = {*bounds, *(-b for b in bounds), Fraction(0)}
                    offsets.update(both)
                    for other in set(conjunct.timepoints()) - family:
                        # the other timepoint, or the uncontrollable it reacts to
                        for proxy, members in reacting.items():
                            if other == proxy or other in members:
                                partners.setdefault(proxy, set()).update(both)
                        partners.setdefault(other, set()).update(both)
            self.offsets[u] = offsets
            self.absolute[u] = absolute
            self.partners[u] = partners
        numbers = set(self.fixed)
        for link in dtnu.links:
            numbers.update(b for interval in link.intervals for b in interval if is_finite(b))
        for values in (*self.offsets.values(), *self.absolute.values()):
            numbers.update(values)
        ordered = sorted(numbers | {Fraction(0)})
        gaps = [b - a for a, b in itertools.pairwise(ordered) if b > a]
        self.epsilon = min([Fraction(1), *gaps]) / 1024
        magnitude = max((abs(x) for x in ordered), default=Fraction(0))
        self.far = 2 * magnitude + 1
        self.static_instants = {
            u: frozenset({a + o for a in self.fixed for o in self.offsets[u]} | self.absolute[u])
            for u in self.offsets}
        self.cache: dict[tuple[str, Fraction, tuple[tuple[str, Fraction], ...]],
                         list[Fraction]] = {}

    def interval_points(self, link: ContingencyLink) -> list[Fraction]:
        """Both ends of every interval (a far point for ``+inf``), and its midpoint."""
        points: list[Fraction] = []
        for low, high in link.intervals:
            low_value = Fraction(low)
            high_value = Fraction(high) if is_finite(high) else low_value + self.far
            points += [low_value, high_value, (low_value + high_value) / 2]
        return points

    def interval_ends(self, link: ContingencyLink) -> list[Fraction]:
        """Both ends of every interval (a far point for ``+inf``), without duplicates."""
        ends: list[Fraction] = []
        for low, high in link.intervals:
            for end in (Fraction(low), Fraction(high) if is_finite(high) else low + self.far):
                if end not in ends:
                    ends.append(end)
        return ends

    def candidates(self, link: ContingencyLink, activation: Fraction,
                   known: Mapping[str, Fraction]) -> list[Fraction]:
        """Sorted distinct durations in the link that hit a critical instant, or miss it
        by ``epsilon`` on either side."""
        u = link.uncontrollable
        partners = self.partners.get(u, {})
        anchored = tuple(sorted((w, known[w]) for w in partners if w in known))
        key = (u, activation, anchored)
        found = self.cache.get(key)
        if found is not None:
            return found
        instants = set(self.static_instants.get(u, ()))
        instants.update(t + o for w, t in anchored for o in partners[w])
        points = self.interval_points(link)
        low = activation + min(points) - self.epsilon
        high = activation + max(points) + self.epsilon
        durations = {i - activation for i in instants if low <= i <= high}
        durations.update(points)
        ordered = sorted(durations)
        epsilon = min([self.epsilon * 1024, *(b - a for a, b in itertools.pairwise(ordered))])
        epsilon = min(self.epsilon, epsilon / 1024)
        spread = {d + s for d in ordered for s in (-epsilon, Fraction(0), epsilon)}
        found = sorted(d for d in spread if d >= 0 and in_link(link, d))
        self.cache[key] = found
        return found

    def random_duration(self, link: ContingencyLink, rng: random.Random) -> Fraction:
        """An exact random duration in a random interval of the link."""
        low, high = rng.choice(link.intervals)
        low_value = Fraction(low)
        high_value = Fraction(high) if is_finite(high) else low_value + self.far
        denominator = rng.choice((7, 60, 1000, 997 * 991))
        return low_value + (high_value - low_value) * Fraction(rng.randint(0, denominator),
                                                               denominator)


class _Validation:
    """Replays realizations, remembering those already seen and the failures."""

    def __init__(self, dtnu: DTNU, strategy: StrategyNode, max_failures: int,
                 deadline: Deadline | None = None, minimum: int = 0) -> None:
        self.dtnu = dtnu
        self.strategy = strategy
        self.max_failures = max_failures
        self.deadline = deadline
        self.minimum = minimum
        self.stopped_by_deadline = False
        self.critical = CriticalDurations(dtnu, strategy)
        self.seen: set[tuple[Fraction, ...]] = set()
        self.checked = 0
        self.failures: list[tuple[Durations, list[str]]] = []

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
        chosen: dict[str, Fraction] = {}

        def record(link: ContingencyLink, activation: Fraction,
                   known: Mapping[str, Fraction]) -> Fraction:
            duration = choose(link, activation, known)
            chosen[link.uncontrollable] = duration
            return duration

        execution = simulate(self.dtnu, self.strategy, record)
        durations: Durations = {
            link.uncontrollable: chosen.get(link.uncontrollable, Fraction(link.intervals[0][0]))
            for link in self.dtnu.links}
        key = tuple(durations[u] for u in sorted(durations))
        if key in self.seen:
            return False
        self.seen.add(key)
        self.checked += 1
        if execution.violations:
            self.failures.append((durations, execution.violations))
        return True

    def fixed_durations(self, durations: Mapping[str, Fraction]) -> bool:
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
        """Phase 2: depth-first over critical durations; True when it ran to the end."""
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
            options = self.critical.candidates(link, activation, known)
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
                        rng.choice(self.critical.candidates(link, activation, known)))

    def random_draws(self, count: int, rng: random.Random) -> None:
        """Phase 3c: exact random durations inside the intervals."""
        for _ in range(count):
            if self.full:
                return
            self.replay(lambda link, _a, _k: self.critical.random_duration(link, rng))


def validate_strategy(dtnu: DTNU, strategy: StrategyNode, *, samples: int = 200,
                      seed: int | None = 0, exhaustive_limit: int = 4096,
                      max_failures: int = 20, deadline: Deadline | None = None,
                      minimum: int = 64) -> ValidationReport:
    """Replay ``strategy`` on the realizations described in the module docstring.

    ``samples`` random walks over critical durations and as many uniform exact
    draws complete the deterministic phases (deterministic for a given ``seed``).
    ``exhaustive_limit`` caps the interval-end product and the critical-duration
    game tree; the report says whether the latter was covered completely.  The
    search stops early once ``max_failures`` failing realizations are found, or once
    ``deadline`` has passed and at least ``minimum`` realizations were replayed
    (``stopped_by_deadline`` in the report).
    """
    validation = _Validation(dtnu, strategy, max_failures, deadline, minimum)
    validation.interval_end_products(exhaustive_limit)
    exhaustive = validation.critical_tree(exhaustive_limit)
    rng = random.Random(seed)
    if not exhaustive:
        validation.each_critical_duration(rng)
    validation.random_walks(samples, rng)
    validation.random_draws(samples, rng)
    return ValidationReport(checked=validation.checked, failures=validation.failures,
                            exhaustive=exhaustive and not validation.full,
                            stopped_by_deadline=validation.stopped_by_deadline)
