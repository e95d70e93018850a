"""Local search (thesis §4.3, Appendix B): O(1) move prices against full recomputation,
never worse than the start, local optimality, time limits, and the ``local`` solver's
certified bound against brute force."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.config import parse_stack_text
from maneuver.errors import ConfigError
from maneuver.problems.itinerary.generators import random_connected_graph, uniform_instances
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.paths.terminals import check_order, order_cost
from maneuver.problems.itinerary.solvers import closure_milp
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.problems.itinerary.solvers.local_search import (
    LocalSearchSettings,
    PathState,
    iterated_local_search,
    two_opt_descent,
)
from maneuver.stack import Stack
from maneuver.testing import plugin_host_for_tests, stack_or_skip

HOST = plugin_host_for_tests()


def _matrix(rng: np.random.Generator, size: int, symmetric: bool) -> np.ndarray:
    costs = rng.integers(1, 50, (size, size)).astype(float)
    if symmetric:
        costs = np.minimum(costs, costs.T)
    np.fill_diagonal(costs, 0.0)
    return costs


def _random_cases(seed: int, trials: int, sizes: tuple[int, int],
                  symmetric: bool) -> Iterator[tuple[np.ndarray, tuple[int, ...]]]:
    """``trials`` random cost matrices, each of a size drawn in ``[sizes[0], sizes[1])``,
    with a random order of its terminals (all but the start and the destination)."""
    rng = np.random.default_rng(seed)
    for _ in range(trials):
        size = int(rng.integers(*sizes))
        costs = _matrix(rng, size, symmetric)
        yield costs, tuple(int(t) for t in rng.permutation(np.arange(1, size - 1)))


def _cost_of(costs: np.ndarray, tour: list[int]) -> float:
    return float(costs[tour[:-1], tour[1:]].sum())


@pytest.mark.parametrize("symmetric", [False, True])
def test_move_prices_equal_full_recomputation(symmetric: bool) -> None:
    for costs, order in _random_cases(3, 5, (5, 12), symmetric):
        size = len(costs)
        state = PathState(costs, list(order), symmetric)
        last = size - 2
        for i in range(1, last + 1):
            for j in range(i + 1, last + 1):
                tour = state.tour.copy()
                tour[i:j + 1] = tour[i:j + 1][::-1]
                assert state.reversal_delta(i, j) == pytest.approx(
                    _cost_of(costs, tour) - state.cost)
        for i in range(1, last + 1):
            for j in range(i, min(i + 3, last + 1)):
                for gap in range(0, last + 1):
                    if i - 1 <= gap <= j:
                        continue
                    for reversed_ in (False, True):
                        probe = PathState(costs, state.tour[1:-1], symmetric)
                        delta = probe.move_delta(i, j, gap, reversed_)
                        probe.move(i, j, gap, reversed_, delta)
                        assert sorted(probe.tour) == list(range(size))
                        assert probe.cost == pytest.approx(_cost_of(costs, probe.tour))
                        assert [probe.position[t] for t in probe.tour] == list(range(size))
        for first in range(1, last):
            for middle in range(first + 1, last + 1):
                for end in range(middle + 1, last + 2):
                    probe = PathState(costs, state.tour[1:-1], symmetric)
                    probe.swap_segments(first, middle, end)
                    assert probe.cost == pytest.approx(_cost_of(costs, probe.tour))
                    if not symmetric:  # the prefix sums follow the move
                        assert probe.forward[-1] == pytest.approx(probe.cost)


@pytest.mark.parametrize("symmetric", [False, True])
def test_local_search_never_returns_worse_than_its_start(symmetric: bool) -> None:
    for trial, (costs, start) in enumerate(_random_cases(5, 20, (3, 40), symmetric)):
        if trial % 4 == 0 and len(costs) > 4:  # a directed closure with unreachable pairs
            costs[1, 2] = math.inf
        for settings in (LocalSearchSettings(max_kicks=0, or_opt=False),
                         LocalSearchSettings(max_kicks=0),
                         LocalSearchSettings(max_kicks=50, seed=trial)):
            outcome = iterated_local_search(costs, start, None, settings)
            check_order(costs, outcome.order)
            assert outcome.cost == order_cost(costs, outcome.order)
            assert outcome.cost <= order_cost(costs, start)


def test_two_opt_descent_ends_in_a_two_opt_local_optimum() -> None:
    for costs, start in _random_cases(7, 10, (6, 16), symmetric=False):
        size = len(costs)
        # full neighbour lists: every reversal is looked at
        settings = LocalSearchSettings(neighbours=size, or_opt=False, max_kicks=0)
        order = two_opt_descent(costs, start, settings=settings).order
        tour = [0, *order, size - 1]
        best = _cost_of(costs, tour)
        for i in range(1, size - 1):
            for j in range(i + 1, size - 1):
                trial = tour.copy()
                trial[i:j + 1] = trial[i:j + 1][::-1]
                assert _cost_of(costs, trial) >= best - 1e-9


def test_iterated_local_search_reaches_the_optimum_of_small_instances() -> None:
    rng = np.random.default_rng(11)
    reached = 0
    for _ in range(10):
        size = 10
        points = rng.random((size, 2))
        costs = np.linalg.norm(points[:, None] - points[None], axis=2)
        optimum = brute_force_order(costs).cost
        outcome = iterated_local_search(costs, tuple(range(1, size - 1)), None,
                                        LocalSearchSettings(max_kicks=200))
        assert outcome.cost >= optimum - 1e-9
        reached += outcome.cost <= optimum + 1e-9
    assert reached >= 8


def test_the_deadline_stops_the_kicks() -> None:
    rng = np.random.default_rng(1)
    costs = _matrix(rng, 202, symmetric=True)
    start = tuple(range(1, 201))
    began = time.perf_counter()
    outcome = iterated_local_search(costs, start, Budget(time_limit=0.3).start())
    elapsed = time.perf_counter() - began
    assert outcome.stats["kicks"] > 0
    assert elapsed < 0.3 + 2.0  # generous: a shared machine; unbounded kicks would not stop
    unlimited = iterated_local_search(costs, start, None, LocalSearchSettings(max_kicks=5))
    assert unlimited.stats["kicks"] == 5


def test_incumbents_are_reported_as_they_improve() -> None:
    rng = np.random.default_rng(2)
    costs = _matrix(rng, 80, symmetric=True)
    reported: list[float] = []
    outcome = iterated_local_search(costs, tuple(range(1, 79)), None,
                                    LocalSearchSettings(max_kicks=400), reported.append)
    assert reported, "improvements after the first descent are reported"
    assert reported == sorted(reported, reverse=True)
    assert reported[-1] == outcome.cost


# -- the solver ------------------------------------------------------------------------

def _missions(count: int, mandatory: int, seed: int, directed: bool = False):
    graph = random_connected_graph(18, 0.25, seed, directed=directed)
    return uniform_instances(graph, count, mandatory, seed=seed)


def _stack(text: str) -> Stack:
    return Stack(parse_stack_text('problem = "itinerary"\n' + text, "test.toml"), HOST)


@pytest.mark.parametrize("directed", [False, True])
def test_the_certified_bound_never_exceeds_the_optimum(directed: bool) -> None:
    stack = stack_or_skip("itinerary/local", HOST)
    prove = stack_or_skip("itinerary/local-prove", HOST)
    for mission in _missions(6, 7, seed=4, directed=directed):
        optimum = brute_force_order(prepare(mission).costs).cost
        # the local search kicks until its share of the limit ends: a short limit
        result = stack.solve(mission, Budget(time_limit=0.5))
        assert result.objective >= optimum - 1e-6
        assert result.bound <= optimum + 1e-6
        assert math.isfinite(result.bound)
        proven = prove.solve(mission, Budget(time_limit=5))
        assert proven.status == "optimal"
        assert proven.objective == pytest.approx(optimum)


def test_local_search_stacks_report_incumbents_and_a_gap() -> None:
    stack = stack_or_skip("itinerary/local", HOST)
    mission = _missions(1, 12, seed=8)[0]
    result = stack.solve(mission, Budget(time_limit=1))
    assert result.status in ("optimal", "feasible")
    assert result.stats["start_order"] == "nearest_neighbour"
    assert "bound_seconds" in result.stats
    assert result.gap is not None and result.gap >= 0


def test_a_local_stack_without_an_improver_is_refused() -> None:
    with pytest.raises(ConfigError, match="improver"):
        _stack('[solver]\nname = "local"\n[[heuristics]]\nname = "nearest_neighbour"\n')


def test_random_and_plain_two_opt_stacks_solve() -> None:
    text = ('[solver]\nname = "local"\nbound = "none"\n[[heuristics]]\nname = "random_order"\n'
            '[[heuristics]]\nname = "local_search"\nor_opt = false\nmax_kicks = 0\n')
    stack = _stack(text)
    mission = _missions(1, 9, seed=9)[0]
    first = stack.solve(mission, Budget(time_limit=5))
    again = stack.solve(mission, Budget(time_limit=5))
    assert first.status == "feasible" and first.objective == again.objective
    assert first.stats["start_order"] == "random_order"
    assert first.objective >= brute_force_order(prepare(mission).costs).cost - 1e-6


def test_fast_tsp_improver_on_symmetric_and_asymmetric_costs() -> None:
    stack = stack_or_skip("itinerary/local-fast", HOST)
    for directed in (False, True):
        mission = _missions(1, 9, seed=12, directed=directed)[0]
        optimum = brute_force_order(prepare(mission).costs).cost
        result = stack.solve(mission, Budget(time_limit=3))
        assert optimum - 1e-6 <= result.objective
        engine = result.stats["fast_tsp_stats"]["engine"]
        assert engine == ("local_search" if directed else "fast_tsp")


def test_parked_edges_give_the_same_optimum(monkeypatch: pytest.MonkeyPatch) -> None:
    """With few candidate edges per terminal, most edges are parked and priced in:
    the closure MILP still proves the brute-force optimum and its bound stays valid."""
    from maneuver.plugins.backends.highs import HighsBackend

    monkeypatch.setattr(closure_milp, "CANDIDATES", 2)
    rng = np.random.default_rng(13)
    for symmetric in (True, False):
        for _ in range(4):
            costs = _matrix(rng, 10, symmetric)
            # shortest-path closure: the metric the solver is given
            for middle in range(10):
                costs = np.minimum(costs, costs[:, [middle]] + costs[[middle], :])
            optimum = brute_force_order(costs).cost
            solution = closure_milp.solve_closure_milp(costs, Budget(20).start(),
                                                       HighsBackend())
            assert solution.proven_optimal and solution.cost == pytest.approx(optimum)
            relaxed = closure_milp.solve_closure_milp(costs, Budget(20).start(),
                                                      HighsBackend(), lp_only=True)
            assert relaxed.bound <= optimum + 1e-6


def test_patience_stops_a_search_that_finds_nothing_better() -> None:
    rng = np.random.default_rng(4)
    costs = _matrix(rng, 30, symmetric=True)
    outcome = iterated_local_search(costs, tuple(range(1, 29)), None,
                                    LocalSearchSettings(max_kicks=100000, patience=50))
    assert outcome.stats["kicks"] < 100000
    assert outcome.stats["kicks"] >= 50
