"""The coverage check: a constraint that no strategy can satisfy for every
occurrence of its uncontrollables (a dead-node test beyond the constraint check of
thesis §6.2.3.6).

The constraint check of §6.2.3.6 declares a node dead only once every conjunct of a
constraint is false.  Many constraints of the thesis' benchmarks are lost much
earlier, as soon as the search starts: ``u - b1 ∈ [56, 72] ∨ u - b3 ∈ [85, 95]``
with ``u`` occurring anywhere in a window of 37 units asks two controllables,
which must be executed *before* ``u`` (the lower bounds are positive), to cover 37
units of possible occurrence times with intervals of 16 and 10 units.  The tree
search only learns it by failing every schedule of every other controllable.

**The test.**  A constraint of ``C'`` qualifies when each of its conjuncts mentions
exactly one uncontrollable ``u``, not occurred yet, in one of the forms

- ``u ∈ [x, y]``, or
- ``u - a ∈ [x, y]`` with ``a`` the activator of ``u``, or
- ``u - b ∈ [x, y]`` with ``b`` a controllable and ``x > 0``.

Write ``w_k = y - x`` for conjunct ``k`` and ``M_u`` for the measure (total length)
of the times ``u`` may still take (``B ∩ [t, +inf)`` of §6.2.2.1 once activated,
else the durations of its link).  The constraint is violated for every strategy
when ``Σ_k w_k / M_{u_k} < 1`` (with one uncontrollable: when the widths add up to
less than ``M_u``).

**Why it is sound** (for every R-TDC strategy the search could build from the
node, whatever its wait rules: a finite tree, so every set below is a finite union
of boxes).  Fix the durations of every uncontrollable but one, ``u``.  Two runs of
the strategy that differ only by ``u``'s duration are identical strictly before the
earlier of their two occurrences of ``u``: nothing else differs (at most that
``u`` has not occurred yet, which is the same in both).  So the activator ``a`` is
executed at one time ``T_a`` in every such run.  Let ``D_k`` be the occurrence
times of ``u`` where conjunct ``k`` holds.  For ``u - b ∈ [x, y]`` with ``x > 0``,
``b`` is executed strictly before ``u`` in each run of ``D_k``; for two of them,
``u0 < u1``, ``b`` is executed before ``u0`` in the first, hence at the same time
``s`` in the second, so ``b`` has one time ``s`` over all of ``D_k`` and ``D_k ⊆
[s + x, s + y]``.  The other two forms give ``D_k ⊆ [x, y]`` and ``D_k ⊆ T_a +
[x, y]``.  So, the other durations fixed, conjunct ``k`` holds on a set of ``u_k``'s
values of measure at most ``w_k``; integrating over the others (Fubini), it holds
on at most the fraction ``w_k / M_{u_k}`` of all realizations of the constraint's
uncontrollables, and the conjuncts together must hold on all of them.  The R-TDC
conventions only make a controller observe less (waits) or react at the same
instant (reactions, excluded by ``x > 0``), so the argument holds for each of
them: a node failing the test has no strategy, and the verdict is the one the
full subtree would have given.
"""

from __future__ import annotations

from fractions import Fraction

from maneuver.problems.dtnu.solvers.state import UNARY, Bound, CompiledDtnu, DtnuState, finite

INF = float("inf")


def _terms(compiled: CompiledDtnu, constraint: frozenset[tuple[int, int, Bound, Bound]]
           ) -> list[tuple[int, Bound]] | None:
    """``(u, w_k)`` per conjunct of a qualifying constraint (see the module), else
    ``None``."""
    n = compiled.n_controllables
    terms: list[tuple[int, Bound]] = []
    for later, earlier, lower, upper in constraint:
        # stored with later > earlier: an uncontrollable paired with a controllable is
        # always ``later``; a conjunct between two uncontrollables, or over
        # controllables only, does not qualify.
        if later < n or (earlier != UNARY and earlier >= n):
            return None
        if not (earlier == UNARY or earlier == compiled.link_activator[later] or lower > 0):
            return None
        # a conjunct that never holds covers nothing (never a negative width)
        terms.append((later, max(upper - lower, 0)))
    return terms or None


def coverage_violated(compiled: CompiledDtnu, state: DtnuState) -> bool:
    """True when a constraint of ``C'`` fails the coverage test (see the module):
    no strategy satisfies it for every occurrence of its uncontrollables."""
    assert state.constraints is not None
    activation = state.activation()
    for constraint in state.constraints:
        terms = _terms(compiled, constraint)
        if terms is None:
            continue
        share = Fraction(0)
        for u, width in terms:
            if u not in state.waiting or not finite(width):
                break
            pieces = activation.get(u, compiled.link_intervals[u])
            measure = sum(high - low for low, high in pieces)
            if not finite(measure):
                # an unbounded window: on a bounded part of length L the conjunct
                # covers at most w_k / L, as small as wanted
                continue
            if measure <= 0:
                break
            share += Fraction(width, measure)
        else:
            if share < 1:
                return True
    return False
