"""Constraint propagation with tight bounds (thesis §6.2.3.5) and the constraint
check (§6.2.3.6).

A timepoint is *placed* when it is scheduled at an exact time ``t`` (``[t, t]``),
occurs in a wait, or is executed reactively in a wait: it is then known only to lie
in a closed interval ``[low, high]``.  Placed timepoints that must coincide (a
controllable executed the instant an uncontrollable occurs, §6.2.3.3) share an
*anchor*: their difference is exactly 0.

Every conjunct is read for **all** values its placed timepoints may take (the
conservative reading: a strategy must hold for every realization):

- both sides placed: ``later - earlier ∈ [x, y]`` is true iff it holds over the
  whole box (``low_l - high_e >= x`` and ``high_l - low_e <= y``), or, with a
  shared anchor, iff ``0 ∈ [x, y]`` — this subsumes the thesis' exception for the
  conjunct ``u - φ ∈ [0, y]`` that required a reaction; otherwise it is false;
- one side placed in ``[low, high]``: the tight bound, ``v_j - v_i ∈ [x, y]`` with
  ``v_i`` placed becomes ``v_j ∈ [high + x, low + y]`` (and symmetrically);
- an absolute conjunct ``v ∈ [x, y]`` with ``v`` placed is true iff
  ``[low, high] ⊆ [x, y]``.

A conjunct that can no longer become true is dropped (*false*): an empty interval,
``v ∈ [x, y]`` for an unscheduled controllable with ``y < t``, an uncontrollable
whose remaining occurrence times miss ``[x, y]``, and a few bounds implied by
``a >= t`` for an unscheduled controllable ``a``.  A constraint whose conjuncts are
all false is violated: the node is dead.  A constraint with a true conjunct is
satisfied and leaves ``C'``; so does ``u ∈ [x, y]`` for an activated ``u`` whose
every possible occurrence time lies in ``[x, y]``.
"""

from __future__ import annotations

from maneuver.problems.dtnu.solvers.state import (
    UNARY,
    Bound,
    CompiledDtnu,
    Conjunct,
    Constraints,
    Intervals,
)

#: ``(low, high, anchor)``: a placed timepoint's closed time interval, and the
#: timepoint it coincides with (itself, unless executed in reaction to another).
Placement = tuple[Bound, Bound, int]

_TRUE, _FALSE, _LIVE = 1, 0, 2

INF = float("inf")


def placed_conjunct_holds(conjunct: Conjunct, placed: dict[int, Placement]) -> bool:
    """Truth of a conjunct whose timepoints are all placed (for every realization)."""
    later, earlier, lower, upper = conjunct
    low_l, high_l, anchor_l = placed[later]
    if earlier == UNARY:
        return lower <= low_l and high_l <= upper
    low_e, high_e, anchor_e = placed[earlier]
    if anchor_l == anchor_e:
        return lower <= 0 <= upper
    return low_l - high_e >= lower and high_l - low_e <= upper


class Propagator:
    """Rewrites ``C'`` after placements and at a new time (one per search)."""

    def __init__(self, compiled: CompiledDtnu) -> None:
        self.compiled = compiled
        self.n_controllables = compiled.n_controllables

    def _unary_status(self, v: int, lower: Bound, upper: Bound, time: int,
                      activation: dict[int, Intervals]) -> int:
        """Is ``v ∈ [lower, upper]`` (``v`` not placed) certainly true, dead or live?"""
        if lower > upper:
            return _FALSE
        if v < self.n_controllables:
            return _FALSE if upper < time else _LIVE
        pieces = activation.get(v)
        if pieces is None:  # not activated: occurs at least min-delay after now
            return _FALSE if upper < time + self.compiled.min_delay(v) else _LIVE
        if lower <= pieces[0][0] and pieces[-1][1] <= upper:
            return _TRUE
        for low, high in pieces:
            if low <= upper and high >= lower:
                return _LIVE
        return _FALSE

    def _latest(self, v: int, activation: dict[int, Intervals]) -> Bound:
        """Latest time an unplaced ``v`` may take, as far as is known now."""
        pieces = activation.get(v)
        return pieces[-1][1] if pieces is not None else INF

    def _binary_status(self, conjunct: Conjunct, time: int,
                       activation: dict[int, Intervals]) -> int:
        """Dead checks for ``later - earlier ∈ [x, y]`` with neither side placed.

        An unscheduled controllable is placed at ``>= time`` (exactly or in a wait).
        """
        later, earlier, lower, upper = conjunct
        if lower > upper:
            return _FALSE
        n = self.n_controllables
        if earlier < n and self._latest(later, activation) - time < lower:
            return _FALSE
        if later < n and time > self._latest(earlier, activation) + upper:
            return _FALSE
        return _LIVE

    def reduce(self, constraints: Constraints, placed: dict[int, Placement], time: int,
               activation: dict[int, Intervals]) -> tuple[Constraints | None, int, int]:
        """``C'`` after ``placed`` and at ``time``: (constraints or ``None`` when one is
        violated, constraints newly satisfied, conjuncts newly false)."""
        result: set[frozenset[Conjunct]] = set()
        satisfied = killed = 0
        for constraint in constraints:
            kept: list[Conjunct] = []
            done = False
            changed = False
            for conjunct in constraint:
                later, earlier, lower, upper = conjunct
                p_later = placed.get(later)
                if earlier == UNARY:
                    if p_later is not None:
                        status = _TRUE if lower <= p_later[0] and p_later[1] <= upper else _FALSE
                    else:
                        status = self._unary_status(later, lower, upper, time, activation)
                    new = conjunct
                else:
                    p_earlier = placed.get(earlier)
                    if p_later is not None and p_earlier is not None:
                        status = _TRUE if placed_conjunct_holds(conjunct, placed) else _FALSE
                        new = conjunct
                    elif p_earlier is not None:  # later ∈ [high_e + x, low_e + y]
                        new = (later, UNARY, p_earlier[1] + lower, p_earlier[0] + upper)
                        status = self._unary_status(later, new[2], new[3], time, activation)
                    elif p_later is not None:  # earlier ∈ [high_l - y, low_l - x]
                        new = (earlier, UNARY, p_later[1] - upper, p_later[0] - lower)
                        status = self._unary_status(earlier, new[2], new[3], time, activation)
                    else:
                        new = conjunct
                        status = self._binary_status(conjunct, time, activation)
                if status == _TRUE:
                    done = True
                    break
                if status == _FALSE:
                    killed += 1
                    changed = True
                    continue
                if new is not conjunct:
                    changed = True
                kept.append(new)
            if done:
                satisfied += 1
                continue
            if not kept:
                return None, satisfied, killed
            result.add(frozenset(kept) if changed else constraint)
        return frozenset(result), satisfied, killed

