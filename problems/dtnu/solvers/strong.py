"""Strong controllability, checked exactly before the R-TDC tree search (thesis §2.6).

A DTNU is *strongly controllable* (SC) when one fixed schedule of its controllables
satisfies every constraint for every duration of every contingency link.  Such a
schedule is an R-TDC strategy (wait until each time, execute, whatever happened),
so an SC DTNU is R-TDC controllable; checking SC first settles many instances at
once, and makes the search contain SC whatever its wait rules generate.

The check is a counterexample-guided loop over realizations, exact both ways:

1. For every constraint, a finite set of realizations of the uncontrollables it
   mentions (at first every combination of interval ends of their links).  For a
   realization ``ω`` the constraint is a disjunction over controllables only
   (``u = a + d_u``): all of them form a DTN, solved by the same leaf machinery as
   the search's DTN leaves (exact STN, enumeration, then the DTN backend, with the
   backend's schedule re-checked exactly).
2. No schedule for these realizations: no schedule works for all of them either,
   so the DTNU is **not** SC (a proof, whatever the backend's arithmetic: a
   backend's "infeasible" is only trusted as the backend is for DTN leaves).
3. A schedule ``X``: each constraint is checked for **every** realization, exactly:
   a realization violating it is a point outside the closed sets where each of its
   conjuncts holds, i.e. a solution of a small system of strict and non-strict
   difference constraints over the durations (:func:`uncovered_point`).  None for
   any constraint: ``X`` is SC.  Otherwise the counterexamples join their sets and
   the loop repeats (at most ``max_rounds`` times: then ``unknown``).

Different realizations may satisfy a disjunction through different disjuncts, as
Definition SC allows (the same schedule, not the same disjunct, for all outcomes).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction

from maneuver.budget import Deadline
from maneuver.problems.dtnu.solvers.leaf import Edge, LeafProblem, LeafSolver, solve_leaf
from maneuver.problems.dtnu.solvers.state import UNARY, Bound, CompiledDtnu, Conjunct, finite

INF = float("inf")

#: Side choices and link pieces tried per constraint when looking for a
#: counterexample; past it the check answers ``unknown`` (never a wrong answer).
_COMBINATION_CAP = 4096

#: Initial realizations per constraint: the product of interval ends, or of the
#: hull ends of each link when that product is larger than this.
_INITIAL_CAP = 256

Realization = tuple[Bound, ...]  # durations of a constraint's uncontrollables, in order


@dataclass
class StrongOutcome:
    """``status``: ``strong`` (``schedule`` works for every realization),
    ``not_strong`` (no fixed schedule exists) or ``unknown`` (budget or caps)."""

    status: str
    schedule: dict[int, Bound] | None = None
    rounds: int = 0
    realizations: int = 0
    reason: str = ""
    leaf_methods: dict[str, int] = field(default_factory=dict)



@dataclass(frozen=True)
class _Side:
    """A timepoint of a conjunct as ``controllable variable + duration``: ``variable``
    indexes the DTN (0: zero reference), ``duration`` indexes the constraint's
    uncontrollables (``None``: no duration)."""

    variable: int
    duration: int | None


class _ConstraintModel:
    """One constraint, its uncontrollables and the realizations it must hold for."""

    def __init__(self, compiled: CompiledDtnu, constraint: frozenset[Conjunct]) -> None:
        n = compiled.n_controllables
        self.conjuncts = tuple(sorted(constraint))
        self.uncontrollables = tuple(sorted({v for c in self.conjuncts for v in c[:2]
                                             if v != UNARY and v >= n}))
        position = {u: i for i, u in enumerate(self.uncontrollables)}
        self.pieces = [compiled.link_intervals[u] for u in self.uncontrollables]

        def side(v: int) -> _Side:
            if v == UNARY:
                return _Side(0, None)
            if v < n:
                return _Side(v + 1, None)
            return _Side(compiled.link_activator[v] + 1, position[v])

        self.sides = [(side(c[0]), side(c[1])) for c in self.conjuncts]
        self.realizations: list[Realization] = self._initial()

    def _initial(self) -> list[Realization]:
        if not self.uncontrollables:
            return [()]
        ends = [sorted({b for piece in pieces for b in piece if finite(b)})
                for pieces in self.pieces]
        if len(self.conjuncts) == 1 or math.prod(len(e) for e in ends) > _INITIAL_CAP:
            # A single conjunct is linear in the durations: the hull ends suffice.
            ends = [sorted({b for b in (pieces[0][0], pieces[-1][1]) if finite(b)})
                    for pieces in self.pieces]
        return [tuple(r) for r in itertools.product(*ends)]

    def rows(self) -> list[tuple[Edge, ...] | None]:
        """One DTN disjunction per realization (``None``: always true, left out)."""
        found = []
        for realization in self.realizations:
            row = self.row(realization)
            if row is not None:
                found.append(row)
        return found

    def row(self, realization: Realization) -> tuple[Edge, ...] | None:
        edges: list[Edge] = []
        for (later, earlier), (_, _, lower, upper) in zip(self.sides, self.conjuncts,
                                                          strict=True):
            shift = _duration(later, realization) - _duration(earlier, realization)
            if later.variable == earlier.variable:
                if lower <= shift <= upper:
                    return None
                continue
            edges.append((later.variable, earlier.variable, lower - shift, upper - shift))
        return tuple(sorted(set(edges), key=repr))

    def counterexample(self, values: Sequence[Bound]) -> Realization | None:
        """A realization under which ``values`` violates every conjunct, or ``None``.

        Raises :class:`_TooMany` past the combination cap."""
        if not self.uncontrollables:
            return None
        # Each conjunct, given the schedule: d_later - d_earlier ∈ [low, high] over
        # the durations (index 0 of the small system is the zero reference).
        conditions: list[tuple[int, int, Bound, Bound]] = []
        for (later, earlier), (_, _, lower, upper) in zip(self.sides, self.conjuncts,
                                                          strict=True):
            offset = values[later.variable] - values[earlier.variable]
            low, high = lower - offset, upper - offset
            dl = 0 if later.duration is None else later.duration + 1
            de = 0 if earlier.duration is None else earlier.duration + 1
            if dl == de:
                if low <= 0 <= high:
                    return None  # true for every realization
                continue
            conditions.append((dl, de, low, high))
        return uncovered_point(len(self.uncontrollables), self.pieces, conditions)


class _TooMany(Exception):
    """The counterexample search passed its cap."""


def _duration(side: _Side, realization: Realization) -> Bound:
    return 0 if side.duration is None else realization[side.duration]


# -- the exact counterexample search: strict difference constraints ----------------

#: ``x_target - x_source <= weight`` (``strict``: ``<``).
_Arc = tuple[int, int, Bound, bool]


def uncovered_point(count: int, pieces: Sequence[Sequence[tuple[Bound, Bound]]],
                    conditions: Sequence[tuple[int, int, Bound, Bound]]
                    ) -> Realization | None:
    """A point ``d`` of ``pieces[0] × ... × pieces[count-1]`` (each a union of closed
    intervals) where every ``d[l] - d[e] ∈ [low, high]`` of ``conditions`` is false;
    ``None`` when there is none.  Indices are 1-based, 0 is the constant 0.

    Every choice of a piece per duration and a side per condition (``< low`` or
    ``> high``) is a system of difference constraints with strict ones, solved
    exactly (:func:`strict_difference_solution`).
    """
    options: list[list[list[_Arc]]] = []
    for i, intervals in enumerate(pieces):
        choice = []
        for low, high in intervals:
            arcs: list[_Arc] = []
            if finite(high):
                arcs.append((0, i + 1, high, False))   # d_i - 0 <= high
            if finite(low):
                arcs.append((i + 1, 0, -low, False))   # 0 - d_i <= -low
            choice.append(arcs)
        options.append(choice)
    for later, earlier, low, high in conditions:
        choice = []
        if finite(low):
            choice.append([(earlier, later, low, True)])    # d_l - d_e < low
        if finite(high):
            choice.append([(later, earlier, -high, True)])  # d_e - d_l < -high
        if not choice:
            return None  # a conjunct true everywhere
        options.append(choice)
    if math.prod(len(o) for o in options) > _COMBINATION_CAP:
        raise _TooMany
    for combination in itertools.product(*options):
        arcs = [arc for group in combination for arc in group]
        point = strict_difference_solution(count + 1, arcs)
        if point is not None:
            return tuple(point[i] - point[0] for i in range(1, count + 1))
    return None


def strict_difference_solution(n: int, arcs: Sequence[_Arc]) -> list[Bound] | None:
    """Exact values ``x`` with ``x_t - x_s <= w`` (``< w`` when strict) for every arc.

    Bellman-Ford on lexicographic weights ``(w, -1 if strict else 0)``: the system is
    feasible iff no cycle has a negative weight or a zero weight through a strict
    arc.  The solution is then ``W + ε S`` for the distances ``(W, S)`` and an ``ε``
    small enough for every arc, computed exactly.
    """
    weight: list[Bound] = [0] * n
    strict: list[int] = [0] * n
    for _ in range(n + 1):
        changed = False
        for source, target, w, is_strict in arcs:
            candidate = (weight[source] + w, strict[source] - (1 if is_strict else 0))
            if candidate < (weight[target], strict[target]):
                weight[target], strict[target] = candidate
                changed = True
        if not changed:
            break
    else:
        return None
    epsilon: Bound = Fraction(1)
    for source, target, w, is_strict in arcs:
        gap = weight[source] + w - weight[target]
        coefficient = strict[target] - strict[source] + (1 if is_strict else 0)
        if gap > 0 and coefficient > 0:
            epsilon = min(epsilon, Fraction(gap) / coefficient)
    epsilon = Fraction(epsilon) / 2
    return [weight[i] + epsilon * strict[i] for i in range(n)]


# -- the loop ------------------------------------------------------------------------


def check_strong(compiled: CompiledDtnu, leaf_solver: LeafSolver, deadline: Deadline, *,
                 max_rounds: int = 30, enumeration_limit: int = 64) -> StrongOutcome:
    """Is ``compiled`` strongly controllable from its start time?  See the module."""
    n = compiled.n_controllables
    models = [_ConstraintModel(compiled, c) for c in sorted(compiled.constraints, key=sorted)]
    start = compiled.start_time
    outcome = StrongOutcome("unknown")
    for round_number in range(1, max_rounds + 1):
        outcome.rounds = round_number
        if deadline.expired():
            outcome.reason = "time limit"
            return outcome
        rows: list[tuple[Edge, ...]] = [((a + 1, 0, start, INF),) for a in range(n)]
        for model in models:
            for row in model.rows():
                if not row:
                    outcome.status = "not_strong"
                    outcome.reason = "a constraint fails for an extreme realization whatever " \
                                     "the schedule"
                    outcome.realizations = sum(len(m.realizations) for m in models)
                    return outcome
                rows.append(row)
        outcome.realizations = sum(len(m.realizations) for m in models)
        problem = LeafProblem(tuple(range(n)), tuple(dict.fromkeys(rows)))
        answer = solve_leaf(problem, compiled, leaf_solver, deadline, enumeration_limit)
        outcome.leaf_methods[answer.method] = outcome.leaf_methods.get(answer.method, 0) + 1
        if answer.value is False:
            outcome.status = "not_strong"
            outcome.reason = f"no schedule works for {outcome.realizations} realizations"
            return outcome
        if answer.value is None or answer.schedule is None:
            outcome.reason = "the DTN of the realizations was left undecided"
            return outcome
        values: list[Bound] = [0] + [answer.schedule[a] for a in range(n)]
        found = False
        try:
            for model in models:
                point = model.counterexample(values)
                if point is not None:
                    model.realizations.append(point)
                    found = True
        except _TooMany:
            outcome.reason = "too many disjunct and interval combinations to verify"
            return outcome
        if not found:
            outcome.status = "strong"
            outcome.schedule = dict(answer.schedule)
            return outcome
    outcome.reason = f"no verdict after {max_rounds} rounds of counterexamples"
    return outcome
