"""The DTNU node state of the R-TDC tree search (thesis §6.2.2.1).

A DTNU node at time ``t`` carries the schedule memory ``S``, the activation time
intervals ``B`` of activated uncontrollables and the propagated constraints ``C'``
(§6.2.3.5).  Once a timepoint is placed (scheduled at an exact time, executed
reactively or occurred in a wait) every conjunct that mentions it is rewritten with
tight bounds, so ``C'`` mentions only timepoints still to place.  The remaining
problem is therefore fully described by ``t``, the unscheduled controllables,
``B`` and ``C'``: that is the state, and its transposition key.

Times are exact.  The instance is rescaled once to integer time units (the least
common multiple of every bound's denominator): every time the search creates is a
sum or difference of those bounds, so the hot loops add and compare Python
integers; ``±inf`` stay floats.

A conjunct is the tuple ``(later, earlier, lower, upper)`` over timepoint indices
(controllables first, as :attr:`DTNU.timepoints`), ``earlier = UNARY`` for an
absolute one.  A binary conjunct is stored with ``later > earlier`` (flipped when
needed), so equal conjuncts compare equal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from maneuver.plugins.backends.temporal.time_values import INF, Time
from maneuver.problems.dtnu.model import DTNU

#: ``earlier`` of an absolute-time conjunct ``v ∈ [x, y]``.
UNARY = -1

Bound = int | float  # an integer time unit, or ±inf
Conjunct = tuple[int, int, Bound, Bound]
Intervals = tuple[tuple[Bound, Bound], ...]  # sorted, disjoint, closed
Constraints = frozenset[frozenset[Conjunct]]


def finite(value: Bound) -> bool:
    """True for a finite bound (``±inf`` are the only floats)."""
    return not isinstance(value, float)


def normalized(later: int, earlier: int, lower: Bound, upper: Bound) -> Conjunct:
    """A binary conjunct with ``later > earlier`` (the same relation, flipped)."""
    if earlier != UNARY and later < earlier:
        return (earlier, later, -upper, -lower)
    return (later, earlier, lower, upper)


def merge_intervals(pieces: list[tuple[Bound, Bound]]) -> Intervals:
    """Sort and merge overlapping or touching closed intervals (empty ones dropped)."""
    pieces = sorted(p for p in pieces if p[0] <= p[1])
    merged: list[tuple[Bound, Bound]] = []
    for low, high in pieces:
        if merged and low <= merged[-1][1]:
            if high > merged[-1][1]:
                merged[-1] = (merged[-1][0], high)
        else:
            merged.append((low, high))
    return tuple(merged)


def clip_from(intervals: Intervals, start: Bound) -> Intervals:
    """``intervals ∩ [start, +inf)``."""
    return tuple((max(low, start), high) for low, high in intervals if high >= start)


@dataclass(frozen=True)
class CompiledDtnu:
    """A DTNU in integer time units with index-based constraints and links."""

    dtnu: DTNU
    scale: int
    names: tuple[str, ...]
    n_controllables: int
    constraints: Constraints
    link_intervals: dict[int, Intervals]   # uncontrollable -> duration intervals
    link_activator: dict[int, int]         # uncontrollable -> its activator
    activates: dict[int, tuple[int, ...]]  # controllable -> uncontrollables it activates
    start_time: int

    @property
    def n_timepoints(self) -> int:
        return len(self.names)

    def to_time(self, value: Bound) -> Time:
        """Internal units back to an exact time."""
        if isinstance(value, float):
            return value
        return Fraction(value, self.scale)

    def min_delay(self, uncontrollable: int) -> Bound:
        """Smallest possible duration of the contingency link of ``uncontrollable``."""
        return self.link_intervals[uncontrollable][0][0]


def _denominator(value: Time) -> int:
    return 1 if isinstance(value, float) else value.denominator


def compile_dtnu(dtnu: DTNU, start_time: Time = Fraction(0)) -> CompiledDtnu:
    """Rescale ``dtnu`` to integer units and index its timepoints."""
    values: list[Time] = [start_time]
    for constraint in dtnu.constraints:
        for c in constraint.conjuncts:
            values += [c.lower, c.upper]
    for link in dtnu.links:
        for low, high in link.intervals:
            values += [low, high]
    scale = 1
    for value in values:
        scale = math.lcm(scale, _denominator(value))

    def unit(value: Time) -> Bound:
        if isinstance(value, float):
            return INF if value > 0 else -INF
        scaled = value * scale
        assert scaled.denominator == 1
        return int(scaled)

    index = dtnu.index
    constraints: set[frozenset[Conjunct]] = set()
    for constraint in dtnu.constraints:
        conjuncts: set[Conjunct] = set()
        satisfied = False
        for c in constraint.conjuncts:
            later = index[c.later]
            earlier = UNARY if c.earlier is None else index[c.earlier]
            lower, upper = unit(c.lower), unit(c.upper)
            if later == earlier:  # v - v = 0
                satisfied = satisfied or lower <= 0 <= upper
                continue
            if lower > upper:
                continue
            conjuncts.add(normalized(later, earlier, lower, upper))
        if not satisfied:
            constraints.add(frozenset(conjuncts))
    link_intervals: dict[int, Intervals] = {}
    link_activator: dict[int, int] = {}
    activates: dict[int, list[int]] = {}
    for link in dtnu.links:
        u = index[link.uncontrollable]
        link_intervals[u] = merge_intervals([(unit(lo), unit(hi)) for lo, hi in link.intervals])
        link_activator[u] = index[link.activator]
        activates.setdefault(index[link.activator], []).append(u)
    return CompiledDtnu(
        dtnu=dtnu, scale=scale, names=dtnu.timepoints,
        n_controllables=len(dtnu.controllables), constraints=frozenset(constraints),
        link_intervals=link_intervals, link_activator=link_activator,
        activates={a: tuple(sorted(us)) for a, us in activates.items()},
        start_time=int(unit(start_time)),
    )


@dataclass(frozen=True, slots=True)
class DtnuState:
    """A DTNU node: time, what is left to place, activation sets ``B`` and ``C'``.

    ``activated`` lists, by index, each activated uncontrollable that has not
    occurred with its possible occurrence times from now on (``B ∩ [t, +inf)``).
    ``waiting`` holds the uncontrollables not occurred yet (activated or not).
    ``constraints`` is ``None`` for a node whose ``C'`` holds a violated constraint.
    """

    time: int
    unscheduled: frozenset[int]
    waiting: frozenset[int]
    activated: tuple[tuple[int, Intervals], ...]
    constraints: Constraints | None

    @property
    def dead(self) -> bool:
        """A constraint can no longer be satisfied (§6.2.3.6, constraint check)."""
        return self.constraints is None

    def key(self) -> tuple[object, ...]:
        """Transposition key: two nodes with equal keys have the same subtree."""
        return (self.time, self.unscheduled, self.waiting, self.activated, self.constraints)

    def activation(self) -> dict[int, Intervals]:
        return dict(self.activated)
