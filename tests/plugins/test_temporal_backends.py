"""Temporal backends (thesis §2.6, §6.2.2.1): exact STNs, and the MILP and SAT DTN
backends against brute force over disjunct choices."""

from __future__ import annotations

import itertools
import math
import random
from decimal import Decimal
from fractions import Fraction

import numpy as np
import pytest
from scipy.optimize import linprog

from maneuver.budget import Budget
from maneuver.plugins.backends.temporal import (
    DTN,
    Difference,
    DTNSolution,
    minimal_network,
    solve_dtn,
    solve_stn,
    to_time,
)
from maneuver.plugins.backends.temporal.milp import solve_dtn_milp
from maneuver.plugins.backends.temporal.stn import DifferencePool
from maneuver.plugins.backends.temporal.time_values import Time, is_finite, time_to_json
from maneuver.testing import needs_extra


def _random_bound(rng: random.Random, denominators: tuple[int, ...]) -> Fraction:
    return Fraction(rng.randint(-12, 12), rng.choice(denominators))


def _random_difference(rng: random.Random, n: int, denominators: tuple[int, ...] = (1,),
                       infinite: float = 0.2) -> Difference:
    later, earlier = rng.sample(range(n), 2) if n > 1 else (0, 0)
    a, b = sorted((_random_bound(rng, denominators), _random_bound(rng, denominators)))
    lower = -math.inf if rng.random() < infinite else a
    upper = math.inf if rng.random() < infinite else b
    if lower == -math.inf and upper == math.inf:
        upper = b
    return Difference(later, earlier, lower, upper)


def _random_stn(rng: random.Random, denominators: tuple[int, ...] = (1,)) -> tuple[
        int, list[Difference]]:
    n = rng.randint(2, 7)
    return n, [_random_difference(rng, n, denominators) for _ in range(rng.randint(1, 12))]


def _lp_feasible(n: int, differences: list[Difference]) -> bool:
    """Reference: scipy's LP on the (integer-scaled) data; an independent algorithm."""
    scale = math.lcm(1, *(b.denominator for d in differences for b in (d.lower, d.upper)
                          if isinstance(b, Fraction)))
    rows, rhs = [], []
    for d in differences:
        if d.later == d.earlier:
            if not d.lower <= 0 <= d.upper:
                return False
            continue
        for sign, bound in ((1, d.upper), (-1, -d.lower)):
            if math.isfinite(bound):
                row = np.zeros(n)
                row[d.later] += sign
                row[d.earlier] -= sign
                rows.append(row)
                rhs.append(float(bound * scale))
    if not rows:
        return True
    bounds = [(0, 0)] + [(None, None)] * (n - 1)
    result = linprog(np.zeros(n), A_ub=np.array(rows), b_ub=np.array(rhs), bounds=bounds,
                     method="highs")
    assert result.status in (0, 2)
    return result.status == 0


def _holds_exactly(schedule: tuple[Fraction, ...], differences: list[Difference]) -> bool:
    assert all(isinstance(value, Fraction) for value in schedule)
    assert schedule[0] == 0
    return all(d.holds(schedule) for d in differences)


# -- time values: one converter, one rule ----------------------------------------------


@pytest.mark.parametrize(("value", "expected"), [
    (3, Fraction(3)), (Fraction(7, 3), Fraction(7, 3)), (Decimal("2.50"), Fraction(5, 2)),
    ("3/2", Fraction(3, 2)), (" 0.1 ", Fraction(1, 10)), ("-4", Fraction(-4)),
    (0.1, Fraction(1, 10)), (20.5, Fraction(41, 2)), (1e-3, Fraction(1, 1000)),
    ("inf", math.inf), ("+Infinity", math.inf), ("-inf", -math.inf),
    (math.inf, math.inf), (-math.inf, -math.inf), (Decimal("-Infinity"), -math.inf),
])
def test_to_time_reads_every_exact_form(value: object, expected: Time) -> None:
    """Finite floats are read through their shortest decimal text (``0.1`` is
    ``1/10``, not its binary expansion); a finite result is always a Fraction."""
    converted = to_time(value)
    assert converted == expected
    assert isinstance(converted, Fraction) == math.isfinite(expected)


@pytest.mark.parametrize("value", [True, False, math.nan, Decimal("NaN"), "nan", "1/0",
                                   "ten", None, [1], object()])
def test_to_time_refuses_what_is_no_time(value: object) -> None:
    with pytest.raises(ValueError, match="time value"):
        to_time(value)


def test_time_json_form_round_trips() -> None:
    for value in (Fraction(3), Fraction(-7, 4), math.inf, -math.inf):
        assert to_time(time_to_json(value)) == value
    assert time_to_json(Fraction(6, 2)) == 3 and time_to_json(Fraction(1, 3)) == "1/3"
    assert is_finite(Fraction(0)) and not is_finite(math.inf)


# -- model -------------------------------------------------------------------------


def test_times_are_exact() -> None:
    assert to_time(3) == Fraction(3) and isinstance(to_time(3), Fraction)
    assert to_time("0.1") == Fraction(1, 10)
    assert to_time("-inf") == -math.inf and to_time(math.inf) == math.inf
    assert Difference(1, 0, 0.1, "3/2").lower == Fraction(1, 10)  # the same rule
    with pytest.raises(ValueError):
        Difference(1, 0, math.inf, math.inf)
    with pytest.raises(ValueError):
        DTN(2, ((Difference(2, 0, 0, 1),),))
    difference = Difference(1, 0, 1, 2)
    assert difference.lower == Fraction(1) and isinstance(difference.upper, Fraction)
    assert Difference(1, 1, -1, 1).trivial and Difference(1, 1, 1, 2).void
    assert Difference(1, 0, 3, 2).void and not Difference(1, 0).void


# -- STN ---------------------------------------------------------------------------


def test_stn_matches_lp_reference_and_schedules_are_exact() -> None:
    rng = random.Random(7)
    outcomes = {True: 0, False: 0}
    for _ in range(400):
        n, differences = _random_stn(rng, denominators=(1, 2, 3, 7))
        schedule, cycle = solve_stn(n, differences)
        expected = _lp_feasible(n, differences)
        assert (schedule is not None) == expected
        outcomes[expected] += 1
        network = minimal_network(n, differences)
        assert (network is not None) == expected
        if schedule is not None:
            assert cycle is None
            assert _holds_exactly(schedule, differences)
            assert network is not None
            for i in range(n):  # earliest where bounded below by zero (Floyd-Warshall)
                if network[i][0] != math.inf:
                    assert schedule[i] == -network[i][0]
                else:
                    assert schedule[i] <= 0
        else:
            assert cycle and len(set(cycle)) == len(cycle)
            learned = [differences[k] for k in cycle]
            assert not _lp_feasible(n, learned)  # the learned clause is valid
            assert solve_stn(n, learned)[0] is None
    assert min(outcomes.values()) > 50


def test_stn_brute_force_on_integer_grid() -> None:
    """Feasibility of integer STNs on 3 variables equals a grid search (the constraint
    matrix is totally unimodular, so integer data has integer solutions in [-S, S])."""
    rng = random.Random(3)
    for _ in range(200):
        differences = [_random_difference(rng, 3, infinite=0.3) for _ in range(rng.randint(1, 5))]
        span = sum(abs(b) for d in differences for b in (d.lower, d.upper) if math.isfinite(b))
        grid = range(-int(span), int(span) + 1)
        brute = any(all(d.holds((0, a, b)) for d in differences) for a in grid for b in grid)
        assert (solve_stn(3, differences)[0] is not None) == brute


def test_minimal_network_bounds_are_tight() -> None:
    differences = [Difference(1, 0, Fraction(1, 2), 3), Difference(2, 1, 1, 2),
                   Difference(2, 0, -math.inf, Fraction(7, 2))]
    network = minimal_network(3, differences)
    assert network is not None
    assert network[0][2] == Fraction(7, 2) and -network[2][0] == Fraction(3, 2)
    assert network[0][1] == Fraction(5, 2) and network[2][2] == 0
    assert minimal_network(2, [Difference(1, 0, 2, 3), Difference(0, 1, -1, 0)]) is None


def test_stn_self_loops_and_unbounded_timepoints() -> None:
    assert solve_stn(2, [Difference(1, 1, 1, 2)]) == (None, [0])
    schedule, _ = solve_stn(3, [Difference(1, 2, 2, 5), Difference(2, 0, -math.inf, 4)])
    assert schedule is not None and _holds_exactly(schedule, [Difference(1, 2, 2, 5)])
    assert solve_stn(1, []) == ((Fraction(0),), None)


def test_stn_medium_networks() -> None:
    rng = random.Random(11)
    for n in (20, 60):
        truth = [Fraction(rng.randint(0, 400), 4) for _ in range(n)]
        truth[0] = Fraction(0)
        differences = []
        for _ in range(5 * n):
            i, j = rng.sample(range(n), 2)
            gap = truth[j] - truth[i]
            differences.append(Difference(j, i, gap - rng.randint(0, 5), gap + rng.randint(0, 5)))
        schedule, _ = solve_stn(n, differences)
        assert schedule is not None and _holds_exactly(schedule, differences)
        broken = [*differences, Difference(0, 0, 1, 2)]
        assert solve_stn(n, broken)[0] is None


def test_pool_warm_start_agrees() -> None:
    rng = random.Random(5)
    for _ in range(100):
        n, differences = _random_stn(rng, denominators=(1, 4))
        pool = DifferencePool(n, differences)
        cold, _ = pool.check(range(len(differences)))
        warm, _ = pool.check(range(len(differences)), [rng.randint(-50, 50) for _ in range(n)])
        assert (cold is None) == (warm is None)


# -- DTN ---------------------------------------------------------------------------


def _narrow_difference(rng: random.Random, n: int) -> Difference:
    later, earlier = rng.sample(range(n), 2)
    lower = Fraction(rng.randint(-8, 8), rng.choice((1, 2, 3)))
    upper = lower + Fraction(rng.randint(0, 6), rng.choice((1, 2)))
    if rng.random() < 0.15:
        return Difference(later, earlier, lower, math.inf)
    if rng.random() < 0.15:
        return Difference(later, earlier, -math.inf, upper)
    return Difference(later, earlier, lower, upper)


def _random_dtn(rng: random.Random) -> DTN:
    n = rng.randint(2, 8)
    disjunctions = tuple(
        tuple(_narrow_difference(rng, n) for _ in range(rng.randint(1, 3)))
        for _ in range(rng.randint(1, 6)))
    return DTN(n, disjunctions)


def _enumerate(dtn: DTN) -> bool:
    """Brute force over every choice of one disjunct per disjunction."""
    for choice in itertools.product(*(range(len(g)) for g in dtn.disjunctions)):
        if solve_stn(dtn.n_variables, dtn.chosen_differences(choice))[0] is not None:
            return True
    return False


def _check_solution(dtn: DTN, solution: DTNSolution, expected: bool) -> None:
    assert solution.feasible is expected
    if expected:
        assert solution.schedule is not None and solution.chosen is not None
        assert _holds_exactly(solution.schedule, dtn.chosen_differences(solution.chosen))
        assert dtn.satisfied_by(solution.schedule)
    else:
        assert solution.schedule is None


def test_milp_agrees_with_enumeration() -> None:
    rng = random.Random(17)
    for _ in range(250):
        dtn = _random_dtn(rng)
        _check_solution(dtn, solve_dtn_milp(dtn, Budget(10).start()), _enumerate(dtn))


def test_sat_agrees_with_enumeration_and_learns_valid_clauses() -> None:
    needs_extra("pysat", "sat")
    from maneuver.plugins.backends.temporal import sat

    rng = random.Random(19)
    seen = {True: 0, False: 0}
    for _ in range(400):
        dtn = _random_dtn(rng)
        expected = _enumerate(dtn)
        seen[expected] += 1
        _check_solution(dtn, sat.solve_dtn_sat(dtn, Budget(10).start()), expected)
        _check_solution(dtn, solve_dtn(dtn, None, "auto"), expected)
    assert min(seen.values()) > 40


def test_learned_clauses_are_negative_cycles() -> None:
    needs_extra("pysat", "sat")
    from maneuver.plugins.backends.temporal import sat

    learned: list[tuple[int, list[Difference]]] = []
    original = DifferencePool.check

    def spy(self, members, potential=None):  # type: ignore[no-untyped-def]
        found, cycle = original(self, members, potential)
        if cycle is not None:
            learned.append((self.n, [self.differences[k] for k in cycle]))
        return found, cycle

    rng = random.Random(23)
    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(DifferencePool, "check", spy)
        for _ in range(150):
            sat.solve_dtn_sat(_random_dtn(rng))
    assert len(learned) > 50
    for n, differences in learned:
        assert not _lp_feasible(n, differences)


def test_stn_method_and_edge_cases() -> None:
    plain = DTN.from_stn(3, [Difference(1, 0, 1, 2), Difference(2, 1, 1, 1)])
    solution = solve_dtn(plain, None, "stn")
    assert solution.feasible and solution.schedule == (0, 1, 2)
    disjunctive = DTN(2, ((Difference(1, 0, 1, 2), Difference(1, 0, 5, 6)),))
    with pytest.raises(ValueError, match="real disjunctions"):
        solve_dtn(disjunctive, None, "stn")
    with pytest.raises(ValueError, match="unknown method"):
        solve_dtn(plain, None, "nope")  # type: ignore[arg-type]
    empty = DTN(2, ((),))
    for method in ("stn", "milp", "auto"):
        assert solve_dtn(empty, None, method).feasible is False  # type: ignore[arg-type]
    assert solve_dtn(DTN(1, ()), None, "milp").schedule == (0,)
    clash = DTN.from_stn(2, [Difference(1, 0, 2, 3), Difference(0, 1, 1, 4)])
    assert solve_dtn(clash, None, "stn").feasible is False


@pytest.mark.parametrize("method", ["stn", "milp", "sat", "auto"])
def test_tiny_deadline_gives_unknown(method: str) -> None:
    if method == "sat":
        needs_extra("pysat", "sat")
    rng = random.Random(29)
    dtn = DTN(6, tuple(tuple(_random_difference(rng, 6) for _ in range(
        1 if method == "stn" else 3)) for _ in range(8)))
    deadline = Budget(time_limit=1e-9).start()
    solution = solve_dtn(dtn, deadline, method)  # type: ignore[arg-type]
    assert solution.feasible is None and solution.schedule is None


# -- components --------------------------------------------------------------------


def test_backend_components() -> None:
    from maneuver.plugins.backends.temporal import components, plugin, sat

    specs = {spec.name: spec for spec in plugin.maneuver_register_backends()}
    assert set(specs) == {"stn", "dtn_milp", "dtn_sat", "dtn_auto"}
    assert all(spec.capabilities == ("dtn",) for spec in specs.values())
    assert specs["dtn_sat"].requires == ("pysat",) and specs["dtn_sat"].extra == "sat"
    assert (specs["dtn_sat"].requires, specs["dtn_sat"].extra) == (sat.REQUIRED_MODULES, sat.EXTRA)
    dtn = DTN(3, ((Difference(1, 0, 1, 2),),
                  (Difference(2, 1, 5, 6), Difference(1, 2, 1, 1))))
    for name, spec in specs.items():
        if not spec.available:
            continue
        backend = spec.factory(spec.config())
        assert backend.name == name
        if name == "stn":
            with pytest.raises(ValueError):
                backend.solve(dtn, Budget(5).start())
            continue
        solution = backend.solve(dtn, Budget(5).start())
        assert solution.feasible and solution.schedule is not None
        assert solution.schedule[:2] == (0, 1) and dtn.satisfied_by(solution.schedule)
    with pytest.raises(ValueError, match="unknown SAT solver"):
        components.DtnSatOptions(solver="nope")


def test_sat_backend_needs_python_sat(monkeypatch: pytest.MonkeyPatch) -> None:
    from maneuver.plugins.backends.temporal import dispatch, sat

    monkeypatch.setattr(sat, "available", lambda: False)
    dtn = DTN(2, ((Difference(1, 0, 1, 2), Difference(1, 0, 5, 6)),))
    with pytest.raises(ImportError, match=r"maneuver\[sat\]"):
        sat.solve_dtn_sat(dtn)
    assert dispatch.solve_dtn(dtn).stats["method"] == "milp"
