"""R-TDC tree search (thesis §6.2.2-§6.2.3): known answers and a soundness check.

Every strategy found is executed by a small simulator written here (independent of
the search) against extreme, midpoint and sampled durations of every contingency
link, and every free constraint is checked exactly.
"""

from __future__ import annotations

import itertools
import random
from fractions import Fraction
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.solvers.ordering import (
    Action,
    CreationOrder,
    DecisionView,
    NodeOrder,
)
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc
from maneuver.problems.dtnu.solvers.state import CompiledDtnu, DtnuState, compile_dtnu
from maneuver.problems.dtnu.solvers.waits import wait_duration
from maneuver.problems.dtnu.strategies.tree import StrategyNode

F = Fraction


def thesis_benchmark_b1() -> Path:
    """B1's file (10-20.txt), found as ``maneuver bench dtnu`` finds it without --data:
    ``$MANEUVER_DATA``, else ``../shared/benchmarks/dtnu-thesis`` relative to the
    repository root.  Skipped only when neither is there."""
    from maneuver.problems.dtnu.experiments.benchmark_data import (
        benchmark_file,
        find_benchmark_directory,
    )

    folder = find_benchmark_directory()
    if folder is None:
        pytest.skip("thesis benchmark not available (set MANEUVER_DATA to its data root)")
    return benchmark_file("B1", folder)


# -- a private brute-force DTN solver -------------------------------------------------

def _stn(n: int, differences: list[Any]) -> list[Fraction] | None:
    inf = float("inf")
    dist = [[F(0) if i == j else inf for j in range(n)] for i in range(n)]
    for d in differences:
        if d.upper != inf:
            dist[d.earlier][d.later] = min(dist[d.earlier][d.later], d.upper)
        if d.lower != -inf:
            dist[d.later][d.earlier] = min(dist[d.later][d.earlier], -d.lower)
    for k in range(n):
        for i in range(n):
            for j in range(n):
                if dist[i][k] + dist[k][j] < dist[i][j]:
                    dist[i][j] = dist[i][k] + dist[k][j]
    if any(dist[i][i] < 0 for i in range(n)):
        return None
    return [-dist[i][0] for i in range(n)]  # earliest times, x_0 = 0


def brute_force_dtn(dtn: Any, deadline: Any) -> SimpleNamespace:
    for chosen in itertools.product(*[range(len(d)) for d in dtn.disjunctions]):
        picked = [d[i] for d, i in zip(dtn.disjunctions, chosen, strict=True)]
        if (values := _stn(dtn.n_variables, picked)) is not None:
            return SimpleNamespace(feasible=True, schedule=tuple(values), chosen=chosen)
    return SimpleNamespace(feasible=False, schedule=None, chosen=None)


# -- a private strategy simulator -----------------------------------------------------

def simulate(dtnu: DTNU, strategy: StrategyNode, durations: dict[str, Fraction]) -> None:
    """Execute ``strategy`` for one realization; assert every constraint holds."""
    times: dict[str, Fraction] = {}
    occurs: dict[str, Fraction] = {}
    links = {link.activator: [] for link in dtnu.links}
    for link in dtnu.links:
        links[link.activator].append(link.uncontrollable)

    def execute(a: str, when: Fraction) -> None:
        assert a in dtnu.controllables and a not in times, f"{a} executed twice"
        times[a] = when
        for u in links.get(a, ()):
            occurs[u] = when + durations[u]

    node, observed = strategy, set()
    while True:
        for a in node.schedule:
            execute(a, node.start)
        if node.is_leaf:
            for a, when in (node.leaf_schedule or {}).items():
                assert when >= node.start
                execute(a, when)
            break
        assert node.end is not None and node.end > node.start
        occurred: set[str] = set()
        while True:
            assert all(t >= node.start for u, t in occurs.items() if u not in observed | occurred)
            due = sorted((t, u) for u, t in occurs.items()
                         if u not in observed | occurred and t < node.end)
            if not due:
                break
            when, u = due[0]
            occurred.add(u)
            for a in node.reactions.get(u, ()):
                execute(a, when)
        observed |= occurred
        key = frozenset(occurred)
        assert key in node.children, f"no child for {sorted(key)} at {node.start}"
        child = node.children[key]
        assert child.start == node.end
        node = child
    assert set(times) == set(dtnu.controllables)
    assert set(occurs) == set(dtnu.uncontrollables)
    assert all(t < node.start for t in occurs.values()), "a leaf before every occurrence"
    every = {**times, **occurs}
    for constraint in dtnu.constraints:
        assert any(c.lower <= every[c.later] - (0 if c.earlier is None else every[c.earlier])
                   <= c.upper for c in constraint.conjuncts), (constraint, every)


def realizations(dtnu: DTNU, sampled: int = 150, cap: int = 400,
                 seed: int = 0) -> list[dict[str, Fraction]]:
    """Every combination of the extremes and midpoints of each link interval (capped),
    plus samples on a half-unit grid."""
    rng = random.Random(seed)
    per_link = []
    for link in dtnu.links:
        values = sorted({v for lo, hi in link.intervals for v in (lo, (lo + hi) / 2, hi)})
        per_link.append([(link.uncontrollable, v) for v in values])
    combos = [dict(c) for c in itertools.product(*per_link)]
    if len(combos) > cap:
        combos = rng.sample(combos, cap)
    for _ in range(sampled):
        choice = {}
        for link in dtnu.links:
            lo, hi = rng.choice(link.intervals)
            steps = int((hi - lo) * 2)
            choice[link.uncontrollable] = lo + F(rng.randint(0, steps), 2) if steps else lo
        combos.append(choice)
    return combos


def assert_sound(dtnu: DTNU, strategy: StrategyNode) -> None:
    """This file's own simulator, then the project's independent validator."""
    for durations in realizations(dtnu):
        simulate(dtnu, strategy, durations)
    report = validate_strategy(dtnu, strategy, samples=30)
    assert report.ok, report.failures[:1]


def solve(dtnu: DTNU, **options: Any) -> Any:
    """The search under test (the strong-controllability check, tested in its own
    file, would hand this file's exponential brute-force DTN solver big DTNs)."""
    options.setdefault("leaf_solver", brute_force_dtn)
    options.setdefault("strong_check", False)
    return solve_rtdc(dtnu, Budget(time_limit=10).start(), **options)


def conj(later: str, earlier: str | None, lower: Any, upper: Any) -> Conjunct:
    return Conjunct(later, earlier, F(lower), F(upper))


def make(controllables: str, uncontrollables: str, constraints: list[list[Conjunct]],
         links: list[tuple[str, list[tuple[int, int]], str]]) -> DTNU:
    return DTNU(tuple(controllables.split()), tuple(uncontrollables.split()),
                tuple(Constraint(tuple(c)) for c in constraints),
                tuple(ContingencyLink(a, tuple((F(x), F(y)) for x, y in ivs), u)
                      for a, ivs, u in links))


# -- known answers ----------------------------------------------------------------------

def test_plain_stn_is_controllable() -> None:
    stn = make("a b", "", [[conj("a", None, 1, 3)], [conj("b", "a", 2, 5)]], [])
    result = solve(stn)
    assert result.status == "controllable"
    assert_sound(stn, result.strategy)


def test_inconsistent_stn_is_not_controllable() -> None:
    stn = make("a b", "", [[conj("a", None, 0, 1)], [conj("b", "a", 5, 6)],
                           [conj("b", None, 0, 2)]], [])
    assert solve(stn).status == "not_controllable"


def test_exact_delay_after_an_uncontrollable_is_not_rtdc() -> None:
    """γ' of Figure 6.1: ``a - u ∈ [x, x]`` cannot be met with bounded occurrences."""
    gamma_prime = make("a1 a2", "u1", [[conj("a2", "u1", 2, 2)]], [("a1", [(1, 5)], "u1")])
    result = solve(gamma_prime)
    assert result.status == "not_controllable"
    assert result.stats["complete"]


def test_disjunctive_dtnu_with_one_uncontrollable() -> None:
    """``b`` must follow ``u`` within 2 (or be at 20, which ``b <= 9`` forbids)."""
    dtnu = make("a b", "u", [[conj("a", None, 0, 0)],
                             [conj("b", "u", 0, 2), conj("b", None, 20, 21)],
                             [conj("b", None, 0, 9)]], [("a", [(2, 6)], "u")])
    result = solve(dtnu)
    assert result.status == "controllable"
    assert_sound(dtnu, result.strategy)


def test_reaction_is_needed_when_b_must_precede_u_closely() -> None:
    dtnu = make("a b", "u", [[conj("a", None, 0, 0)], [conj("u", "b", 0, 1)]],
                [("a", [(0, 10)], "u")])
    result = solve(dtnu)
    assert result.status == "controllable"
    assert_sound(dtnu, result.strategy)

    def reactions(node: StrategyNode) -> bool:
        return bool(node.reactions) or any(reactions(c) for c in node.children.values())
    assert reactions(result.strategy)


def test_cimatti_example_of_figure_6_2() -> None:
    dtnu = make("a0 a1 a2", "u3",
                [[conj("a1", "a0", 1, 6)], [conj("a2", "a0", 7, 10)],
                 [conj("u3", "a1", 0, 2), conj("u3", "a2", 0, 10)]],
                [("a0", [(5, 20)], "u3")])
    for order in (None, CreationOrder()):
        result = solve(dtnu, child_order=order)
        assert result.status == "controllable"
        assert_sound(dtnu, result.strategy)


def test_disjunctive_link_and_fractional_bounds() -> None:
    dtnu = make("a b c", "u",
                [[conj("u", "b", F(-1, 2), F(3, 2)), conj("c", None, 30, 31)],
                 [conj("c", "u", 1, 3)]],
                [("a", [(2, 4), (8, 9)], "u")])
    result = solve(dtnu, enumeration_limit=0)  # leaves through the leaf solver
    assert result.status == "controllable"
    assert_sound(dtnu, result.strategy)


def test_simulator_rejects_a_broken_strategy() -> None:
    dtnu = make("a b", "u", [[conj("a", None, 0, 0)], [conj("u", "b", 0, 1)]],
                [("a", [(0, 10)], "u")])
    broken = StrategyNode(start=F(0), schedule=("a", "b"), end=F(11),
                          children={frozenset({"u"}): StrategyNode(start=F(11),
                                                                   leaf_schedule={})})
    with pytest.raises(AssertionError):
        assert_sound(dtnu, broken)


def test_wait_period_rule_3_of_figure_6_4() -> None:
    """``v2 - v1 ∈ [1, 2]``, ``v3 - v2 ∈ [3, 5]``, ``v3 ∈ [t+9, t+10]``: wait 2."""
    dtnu = make("v1 v2 v3", "", [[conj("v2", "v1", 1, 2)], [conj("v3", "v2", 3, 5)],
                                 [conj("v3", None, 9, 10)]], [])
    compiled = compile_dtnu(dtnu)
    state = DtnuState(0, frozenset({0, 1, 2}), frozenset(), (), compiled.constraints)
    assert wait_duration(compiled, state) == 2


def test_child_order_must_be_a_permutation() -> None:
    dtnu = make("a b", "u", [[conj("a", None, 1, 3)], [conj("b", "u", 2, 5)]],
                [("a", [(1, 2)], "u")])

    class DropsTheWait:
        def prepare(self, compiled: CompiledDtnu) -> NodeOrder:
            def order(view: DecisionView) -> list[Action]:
                return [a for a in view.actions if a.kind != "wait"]
            return order
    with pytest.raises(ValueError, match="permutation"):
        solve(dtnu, child_order=DropsTheWait(), strong_check=False)


def test_child_order_is_prepared_once_per_solve() -> None:
    """``prepare`` runs once, on the compiled DTNU, before the tree search; the widened
    search reuses the prepared order; a strongly controllable DTNU never prepares it."""
    prepared: list[CompiledDtnu] = []
    nodes: list[int] = []

    class Counting:
        def prepare(self, compiled: CompiledDtnu) -> NodeOrder:
            prepared.append(compiled)
            base = CreationOrder().prepare(compiled)

            def order(view: DecisionView) -> list[Action]:
                assert view.compiled is compiled
                nodes.append(1)
                return list(base(view))
            return order

    # ``a`` within [1, 2] after ``u``: the rules' waits fail, the widened search finds it
    follow = make("c a", "u", [[conj("c", None, 0, 0)], [conj("a", "u", 1, 2)]],
                  [("c", [(0, 10)], "u")])
    outcome = solve(follow, child_order=Counting(), widen=True)
    assert outcome.status == "controllable"
    assert outcome.stats["widened_search"]["truth"] == "true"
    assert len(prepared) == 1 and prepared[0].dtnu is follow and len(nodes) > 1
    strong = make("a", "u", [[conj("a", None, 0, 3)]], [("a", [(1, 5)], "u")])
    prepared.clear()
    assert solve(strong, child_order=Counting(), strong_check=True,
                 leaf_solver=solve_dtn).status == "controllable"
    assert prepared == []


def test_budget_gives_unknown() -> None:
    dtnu = make("a0 a1 a2", "u3",
                [[conj("a1", "a0", 1, 6)], [conj("a2", "a0", 7, 10)],
                 [conj("u3", "a1", 0, 2), conj("u3", "a2", 0, 10)]],
                [("a0", [(5, 20)], "u3")])
    result = solve_rtdc(dtnu, Budget(node_limit=3).start(), leaf_solver=brute_force_dtn,
                        strong_check=False)
    assert result.status == "unknown" and result.strategy is None


# -- soundness on random DTNUs and on the thesis benchmark -------------------------------

def random_dtnu(seed: int) -> DTNU:
    rng = random.Random(seed)
    n_a, n_u = rng.randint(2, 4), rng.randint(1, 2)
    cs = [f"a{i}" for i in range(n_a)]
    us = [f"u{i}" for i in range(n_u)]
    activators = rng.sample(cs, n_u)
    links = []
    for a, u in zip(activators, us, strict=True):
        lo = rng.randint(0, 4)
        ivs = [(lo, lo + rng.randint(0, 4))]
        if rng.random() < 0.3:
            start = ivs[0][1] + rng.randint(0, 3)
            ivs.append((start, start + rng.randint(0, 2)))
        links.append((a, ivs, u))
    constraints = []
    for _ in range(rng.randint(1, 4)):
        conjuncts = []
        for _ in range(rng.randint(1, 3)):
            v = rng.choice(cs + us)
            lo = rng.randint(-3, 12)
            hi = lo + rng.randint(0, 6)
            if rng.random() < 0.4:
                conjuncts.append(conj(v, None, max(lo, 0), max(hi, 0)))
            else:
                w = rng.choice([x for x in cs + us if x != v])
                conjuncts.append(conj(v, w, lo, hi))
        constraints.append(conjuncts)
    return make(" ".join(cs), " ".join(us), constraints, links)


def test_random_dtnus_give_sound_strategies() -> None:
    found = 0
    for seed in range(150):
        dtnu = random_dtnu(seed)
        result = solve_rtdc(dtnu, Budget(time_limit=2).start(), leaf_solver=brute_force_dtn,
                            enumeration_limit=seed % 3 * 8, strong_check=False)
        if result.status == "controllable":
            found += 1
            assert_sound(dtnu, result.strategy)
    assert found >= 30


def test_thesis_benchmark_strategies_are_sound() -> None:
    from maneuver.problems.dtnu.formats.io import read_dtnus

    dtnus = read_dtnus(thesis_benchmark_b1())[:12]
    found = 0
    for dtnu in dtnus:
        result = solve_rtdc(dtnu, Budget(time_limit=1).start(),
                            leaf_solver=lambda dtn, deadline: solve_dtn(dtn, deadline, "auto"))
        if result.status == "controllable":
            found += 1
            for durations in realizations(dtnu, sampled=60, cap=150):
                simulate(dtnu, result.strategy, durations)
            assert validate_strategy(dtnu, result.strategy, samples=30).ok
    assert found >= 6


def test_disjunctive_leaf_goes_through_the_leaf_solver() -> None:
    dtn = make("a b", "", [[conj("a", None, 1, 2), conj("a", None, 5, 6)],
                           [conj("b", "a", 3, 4), conj("b", None, 0, 1)],
                           [conj("b", None, 8, 9)]], [])
    calls = []

    def counting(dtn_: Any, deadline: Any) -> Any:
        calls.append(dtn_)
        return brute_force_dtn(dtn_, deadline)
    result = solve(dtn, leaf_solver=counting, enumeration_limit=0)
    assert result.status == "controllable" and len(calls) == 1
    assert_sound(dtn, result.strategy)
    backend = solve(dtn, leaf_solver=lambda d, dl: solve_dtn(d, dl, "auto"),
                    enumeration_limit=0)
    assert backend.status == "controllable"
    assert_sound(dtn, backend.strategy)


def test_a_wrong_leaf_schedule_is_never_trusted() -> None:
    dtn = make("a b", "", [[conj("a", None, 1, 2), conj("a", None, 5, 6)],
                           [conj("b", "a", 3, 4), conj("b", None, 100, 101)],
                           [conj("b", None, 200, 201), conj("b", "a", 0, 0)],
                           [conj("b", None, 300, 301), conj("a", "b", 7, 7)]], [])

    def lying(dtn_: Any, deadline: Any) -> Any:
        return SimpleNamespace(feasible=True, schedule=(F(0),) * dtn_.n_variables, chosen=None)
    result = solve(dtn, leaf_solver=lying, enumeration_limit=0)
    assert result.status == "unknown" and result.strategy is None


def test_answer_does_not_depend_on_order_or_transpositions() -> None:
    for seed in range(200, 260):
        dtnu = random_dtnu(seed)
        answers = set()
        for order, memoize in ((None, True), (CreationOrder(), False)):
            result = solve_rtdc(dtnu, Budget(time_limit=2).start(), leaf_solver=brute_force_dtn,
                                child_order=order, memoize=memoize, widen=False,
                                strong_check=False)
            if result.status != "unknown":
                answers.add(result.status)
        assert len(answers) <= 1, seed
