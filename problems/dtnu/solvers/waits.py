"""The wait action of the R-TDC tree search (thesis §6.2.3.1-§6.2.3.3).

- :func:`wait_duration`: eligibility and period, rules 1-3 of §6.2.3.2 (rule 3 is
  the backward chaining of Figure 6.4, extended through contingency links by
  :func:`chained_times`).
- :func:`outcome_sets`: the sets ``H`` (certain to occur in the wait) and ``Z``
  (may occur in it or later) of §6.2.3.1; the ``2^l`` outcomes are ``H ∪ Y`` for
  every ``Y ⊆ Z``.
- :func:`reaction_candidates` / :func:`reactive_strategies`: the reactive wait
  strategies of §6.2.3.3.
- :func:`apply_wait`: the child DTNU of one outcome under one reactive strategy.

A wait covers ``[t, t + Δ)`` (the convention of
:mod:`~maneuver.problems.dtnu.strategies.tree`): an uncontrollable that may still occur
exactly at ``t + Δ`` is not certain to occur *in* the wait, so it is in ``Z``, not
``H`` (the thesis' closed reading would leave the executor without a child for
that case).  Occurrence times are then bounded by the closed hull of the wait's
part of ``B``, which covers every realization.
"""

from __future__ import annotations

import itertools

from maneuver.problems.dtnu.solvers.propagation import Placement, Propagator
from maneuver.problems.dtnu.solvers.state import (
    UNARY,
    Bound,
    CompiledDtnu,
    DtnuState,
    Intervals,
    clip_from,
    finite,
    merge_intervals,
)

#: Cap on backward-chaining steps of rule 3 per wait (only shortens the search
#: for a wait period; it cannot make a strategy unsound).
_CHAIN_STEPS = 5000

INF = float("inf")



def wait_duration(compiled: CompiledDtnu, state: DtnuState) -> int | None:
    """The wait period ``Δ`` at this node, or ``None`` when no wait is eligible.

    Eligible (§6.2.3.2) when an uncontrollable is activated or ``C'`` holds an
    absolute conjunct ``v ∈ [x, y]``.  ``Δ`` is the smallest positive finite
    ``value - t`` over: (1) the bounds of every activation interval in ``B``;
    (2) the bounds of every ``v ∈ [x, y]`` in ``C'``; (3) the values reached by
    chaining backwards in time from those bounds (:func:`chained_times`).
    Rule 1' (this implementation): an uncontrollable whose current piece of ``B`` is
    the single instant ``t`` adds the bounds ``t + x``, ``t + y`` of every conjunct
    ``v - u ∈ [x, y]``, as if it had occurred now — the thesis' closed waits would
    have caught it in the previous wait and decided right after.  When no candidate
    is positive but an uncontrollable must occur exactly now, any period catches it:
    one unit.
    """
    t = state.time
    assert state.constraints is not None
    values: list[Bound] = []
    window_ends: list[tuple[int, Bound, Bound]] = []
    for u, pieces in state.activated:
        for low, high in pieces:
            values += (low, high)
        window_ends.append((u, pieces[0][0], pieces[-1][1]))
    unary: list[tuple[int, Bound, Bound]] = []
    for constraint in state.constraints:
        for later, earlier, lower, upper in constraint:
            if earlier == UNARY:
                unary.append((later, lower, upper))
                values += (lower, upper)
    if not state.activated and not unary:
        return None
    # Rule 1': an uncontrollable that can occur exactly now and only now in its
    # current piece (the boundary left by a half-open wait) is treated as having
    # occurred at ``t``: the bounds it would give its neighbours are candidates.
    now = {u for u, pieces in state.activated if pieces[0] == (t, t)}
    if now:
        for constraint in state.constraints:
            for later, earlier, lower, upper in constraint:
                if earlier in now:
                    values += (t + lower, t + upper)
                elif later in now and earlier != UNARY:
                    values += (t - upper, t - lower)
    values += chained_times(compiled, state, unary, window_ends)
    best: Bound = INF
    for value in values:
        if finite(value) and t < value < best:
            best = value
    if finite(best):
        return int(best - t)
    if any(pieces[-1][1] <= t for _, pieces in state.activated):
        return 1
    return None


def chained_times(compiled: CompiledDtnu, state: DtnuState,
                  unary: list[tuple[int, Bound, Bound]],
                  window_ends: list[tuple[int, Bound, Bound]]) -> list[Bound]:
    """Rule 3 of §6.2.3.2, extended to the times a fixed schedule needs.

    The thesis chains backwards from each bound ``(v, x)`` of a conjunct
    ``v ∈ [x, y]`` of ``C'`` through every conjunct ``v - v' ∈ [x', y']`` with
    ``x' >= 0`` (``v'`` no later than ``v``; both orientations of a stored conjunct
    are read) to ``(v', x - x')`` and ``(v', x - y')``, and so on.  Two more steps
    reach the times implied through contingency links:

    - **link, backwards**: a time ``x`` on an uncontrollable ``u`` not activated yet
      gives its unscheduled activator ``a`` the times ``x - d`` for each end ``d``
      of a piece of the link (``u ∈ [10, 10]`` with the link ``[5, 5]``: ``a = 5``);
    - **activation windows**: an activated ``u`` known to occur in ``[l, h]`` gives
      a timepoint ``v`` with ``u - v ∈ [x', y']`` the times ``h - y'`` and ``l - x'``
      (the interval where ``v`` satisfies the conjunct for every occurrence of
      ``u``), from which the chaining goes on.

    Times implied *forwards* through a link (a bound on ``a`` making ``u`` occur
    ``d`` later, which a third timepoint must precede) are not generated: on the
    thesis benchmarks they multiply short waits (10-20#29: decided in 2 s without
    them, undecided in 10 s with them).  A fixed schedule that needs them is found
    by the strong-controllability check (:mod:`~maneuver.problems.dtnu.solvers.strong`)
    that runs before the search, and on the time grid by the unit-wait widening
    (:func:`~maneuver.problems.dtnu.solvers.rtdc.solve_rtdc`) before any negative verdict.
    """
    t = state.time
    assert state.constraints is not None
    backward: dict[int, list[tuple[int, Bound, Bound]]] = {}
    for constraint in state.constraints:
        for later, earlier, lower, upper in constraint:
            if earlier == UNARY:
                continue
            if lower >= 0:
                backward.setdefault(later, []).append((earlier, lower, upper))
            if upper <= 0:
                backward.setdefault(earlier, []).append((later, -upper, -lower))
    link_back: dict[int, list[tuple[int, Bound]]] = {}
    activated = {u for u, _ in state.activated}
    for u in state.waiting - activated:
        a = compiled.link_activator[u]
        if a not in state.unscheduled:
            continue
        ends = {end for piece in compiled.link_intervals[u] for end in piece if finite(end)}
        for end in sorted(ends):
            link_back.setdefault(u, []).append((a, end))
    reached: list[Bound] = []
    todo: list[tuple[int, Bound]] = []

    def reach(v: int, value: Bound) -> None:
        if finite(value) and t < value:
            reached.append(value)
            todo.append((v, value))

    for v, lower, upper in unary:
        for bound in (lower, upper):
            if finite(bound) and bound > t:
                todo.append((v, bound))
    for u, low, high in window_ends:
        for v, lower, upper in backward.get(u, ()):
            reach(v, high - upper)
            reach(v, low - lower)
    seen: set[tuple[int, Bound]] = set()
    steps = 0
    while todo and steps < _CHAIN_STEPS:
        v, value = todo.pop()
        if (v, value) in seen:
            continue
        seen.add((v, value))
        for previous, lower, upper in backward.get(v, ()):
            steps += 1
            reach(previous, value - lower)
            reach(previous, value - upper)
        for activator, duration in link_back.get(v, ()):
            steps += 1
            reach(activator, value - duration)
    return reached


def outcome_sets(state: DtnuState, end: int) -> tuple[frozenset[int], frozenset[int]]:
    """``(H, Z)`` for a wait ``[t, end)``: uncontrollables certain to occur in it, and
    those that may occur in it or later (§6.2.3.1)."""
    certain: set[int] = set()
    possible: set[int] = set()
    for u, pieces in state.activated:
        if pieces[0][0] < end:
            (certain if pieces[-1][1] < end else possible).add(u)
    return frozenset(certain), frozenset(possible)


def outcomes(certain: frozenset[int], possible: frozenset[int]) -> list[frozenset[int]]:
    """Every ``Λ = H ∪ Y`` for ``Y ⊆ Z`` (``2^l`` of them), largest ``Y`` first."""
    ordered = sorted(possible)
    found = []
    for size in range(len(ordered), -1, -1):
        for subset in itertools.combinations(ordered, size):
            found.append(certain | frozenset(subset))
    return found


def reaction_candidates(compiled: CompiledDtnu, state: DtnuState, occurring: frozenset[int],
                        duration: int) -> dict[int, tuple[int, ...]]:
    """Controllable ``φ`` -> the uncontrollables it may react to in this wait.

    §6.2.3.3 lets an unscheduled ``φ`` react to ``u`` when ``C'`` holds
    ``u - φ ∈ [0, y]``.  Executing ``φ`` the instant ``u`` occurs satisfies any
    conjunct between them whose interval contains 0, so every such conjunct
    qualifies.  A ``φ`` that activates a link shorter than the wait is left out: its
    uncontrollable could occur inside the same uninterruptible wait.
    """
    assert state.constraints is not None
    n = compiled.n_controllables
    found: dict[int, set[int]] = {}
    for constraint in state.constraints:
        for later, earlier, lower, upper in constraint:
            if earlier == UNARY or not lower <= 0 <= upper:
                continue
            if later in occurring and earlier < n:
                phi, u = earlier, later
            elif earlier in occurring and later < n:
                phi, u = later, earlier
            else:
                continue
            if any(compiled.min_delay(w) < duration for w in compiled.activates.get(phi, ())):
                continue
            found.setdefault(phi, set()).add(u)
    return {phi: tuple(sorted(us)) for phi, us in sorted(found.items())}


def reactive_strategies(candidates: dict[int, tuple[int, ...]]) -> list[dict[int, tuple[int, ...]]]:
    """Every reactive wait strategy ``R``: each candidate ``φ`` reacts to at most one
    of its uncontrollables (``2^s`` strategies when each has one), ``R = ∅`` first."""
    phis = list(candidates)
    strategies: list[dict[int, tuple[int, ...]]] = []
    for choice in itertools.product(*[(None, *candidates[phi]) for phi in phis]):
        reactions: dict[int, list[int]] = {}
        for phi, u in zip(phis, choice, strict=True):
            if u is not None:
                reactions.setdefault(u, []).append(phi)
        strategies.append({u: tuple(p) for u, p in sorted(reactions.items())})
    strategies.sort(key=lambda r: sum(len(p) for p in r.values()))
    return strategies


def occurrence_hull(pieces: Intervals, start: int, end: int) -> tuple[Bound, Bound]:
    """Closed hull of ``pieces ∩ [start, end)``: where an occurrence in the wait lies."""
    inside = [(max(low, start), min(high, end)) for low, high in pieces
              if low < end and high >= start]
    return inside[0][0], inside[-1][1]


def apply_wait(compiled: CompiledDtnu, propagator: Propagator, state: DtnuState,
               duration: int, reactions: dict[int, tuple[int, ...]],
               occurred: frozenset[int]) -> DtnuState:
    """The DTNU at ``t + Δ`` when exactly ``occurred`` occur in ``[t, t + Δ)`` under
    the reactive strategy ``reactions`` (§6.2.3.1, §6.2.3.3, §6.2.3.5)."""
    start, end = state.time, state.time + duration
    assert state.constraints is not None
    placed: dict[int, Placement] = {}
    activation: dict[int, Intervals] = {}
    reacted: set[int] = set()
    for u, pieces in state.activated:
        if u in occurred:
            low, high = occurrence_hull(pieces, start, end)
            placed[u] = (low, high, u)
            for phi in reactions.get(u, ()):
                placed[phi] = (low, high, u)
                reacted.add(phi)
                for w in compiled.activates.get(phi, ()):
                    window = merge_intervals([(low + x, high + y)
                                              for x, y in compiled.link_intervals[w]])
                    assert window[0][0] >= end
                    activation[w] = window
        else:
            remaining = clip_from(pieces, end)
            assert remaining, "an uncontrollable certain to occur was left out"
            activation[u] = remaining
    constraints, _, _ = propagator.reduce(state.constraints, placed, end, activation)
    return DtnuState(
        time=end,
        unscheduled=state.unscheduled - reacted,
        waiting=state.waiting - occurred,
        activated=tuple(sorted(activation.items())),
        constraints=constraints,
    )


def apply_schedule(compiled: CompiledDtnu, propagator: Propagator, state: DtnuState,
                   controllable: int) -> tuple[DtnuState, int, int]:
    """The DTNU after scheduling ``controllable`` now; with the constraints it
    satisfies and the conjuncts it makes false (§6.2.3.5, first case)."""
    t = state.time
    assert state.constraints is not None
    activation = dict(state.activated)
    for u in compiled.activates.get(controllable, ()):
        activation[u] = merge_intervals([(t + x, t + y) for x, y in compiled.link_intervals[u]])
    constraints, satisfied, killed = propagator.reduce(
        state.constraints, {controllable: (t, t, controllable)}, t, activation)
    child = DtnuState(
        time=t,
        unscheduled=state.unscheduled - {controllable},
        waiting=state.waiting,
        activated=tuple(sorted(activation.items())),
        constraints=constraints,
    )
    return child, satisfied, killed
