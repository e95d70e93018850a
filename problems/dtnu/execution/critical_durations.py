"""The durations of a link at which an R-TDC strategy can break (thesis §6.2.1).

A strategy reacts to what it observes at the wait boundaries and fixed times of its
tree, and each constraint bound makes critical the times at a given distance from a
timepoint already fixed.  Given where an activator fell, :class:`CriticalDurations`
lists the durations of its link that hit one of those instants or miss it by a tiny
exact ``epsilon`` on either side, and :func:`common_scale` gives the integer scale on
which the fast replay of :mod:`~maneuver.problems.dtnu.execution.replay` meets them.
The validator (:mod:`~maneuver.problems.dtnu.execution.strategy_validator`) plays
nature on these durations.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Iterator, Mapping
from fractions import Fraction

from maneuver.plugins.backends.temporal.time_values import is_finite
from maneuver.problems.dtnu.execution.controller import in_link
from maneuver.problems.dtnu.model import DTNU, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

__all__ = ["RANDOM_DENOMINATORS", "CriticalDurations", "common_scale", "strategy_nodes"]

RANDOM_DENOMINATORS = (7, 60, 1000, 997 * 991)
"""The denominators of :meth:`CriticalDurations.random_duration`."""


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
        denominator = rng.choice(RANDOM_DENOMINATORS)
        return low_value + (high_value - low_value) * Fraction(rng.randint(0, denominator),
                                                               denominator)


def common_scale(dtnu: DTNU, critical: CriticalDurations) -> int:
    """An integer ``D`` such that nearly every time a replay meets is a multiple of
    ``1 / D``: the denominators of every number of the DTNU and the strategy, the
    interval midpoints and ``epsilon``, times the denominators of the random draws
    (a draw divides an interval of the links into 7, 60... parts) and ``1024**3`` for
    the finer ``epsilon`` of :meth:`CriticalDurations.candidates` (three levels of it).
    A time that still falls between raises :class:`Inexact` and the validation runs
    again on fractions, so the scale only decides speed, never a verdict."""
    scale = 2
    numbers: list[Fraction] = [*critical.fixed, critical.epsilon, critical.far]
    for values in (*critical.offsets.values(), *critical.absolute.values()):
        numbers.extend(values)
    for link in dtnu.links:
        numbers.extend(critical.interval_points(link))
    for constraint in dtnu.constraints:
        for conjunct in constraint.conjuncts:
            numbers.extend(b for b in (conjunct.lower, conjunct.upper) if is_finite(b))
    for number in numbers:
        scale = math.lcm(scale, Fraction(number).denominator)
    return scale * math.lcm(*RANDOM_DENOMINATORS) * 1024**3
