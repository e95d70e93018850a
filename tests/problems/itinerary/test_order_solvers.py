"""Exact order solvers meet brute force; heuristics and budgets behave (thesis §3.3.4-5)."""

from __future__ import annotations

import itertools
import time
from itertools import product

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary.paths.prepared import PreparedMission
from maneuver.problems.itinerary.paths.terminals import OrderSolution, check_order, order_cost
from maneuver.problems.itinerary.solvers.branch_and_bound import solve_branch_and_bound
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.problems.itinerary.solvers.held_karp import held_karp
from maneuver.problems.itinerary.solvers.heuristics import (
    nearest_neighbour_order,
    nearest_neighbour_two_opt,
    or_opt,
    two_opt,
)
from maneuver.problems.itinerary.testing import COST_KINDS, random_terminal_costs
from maneuver.specs import BoundSpec
from maneuver.testing import plugin_host_for_tests

KINDS = COST_KINDS
VARIANTS = [(bound, dominance, seeded) for bound, dominance, seeded in
            product(("zeta", "mst", "none"), (False, True), (False, True))]
REGISTRY = plugin_host_for_tests().registry


def branch_and_bound(costs: np.ndarray, deadline: Deadline, bound: str = "zeta",
                     **options) -> OrderSolution:
    """The B&B core with the registered bound ``bound``, prepared on ``costs``
    (``"none"``: cut on the cost so far only)."""
    node_bound = None
    if bound != "none":
        spec = REGISTRY.get(BoundSpec, bound, problem="itinerary")
        node_bound = spec.factory(spec.config()).prepare(
            PreparedMission.of_terminal_costs(costs))
    return solve_branch_and_bound(costs, deadline, bound=node_bound, **options)




def assert_consistent(costs: np.ndarray, solution: OrderSolution) -> None:
    check_order(costs, solution.order)
    assert solution.cost == pytest.approx(order_cost(costs, solution.order), abs=1e-9)
    assert solution.bound <= solution.cost + 1e-9


def solve_variant(costs: np.ndarray, bound: str, dominance: bool, seeded: bool,
                  deadline: Deadline | None = None) -> OrderSolution:
    seed = nearest_neighbour_two_opt(costs) if seeded else None
    return branch_and_bound(costs, deadline or Deadline(), incumbent=seed, bound=bound,
                                  dominance=dominance)


@pytest.mark.parametrize("kind", KINDS)
def test_exact_solvers_equal_brute_force_on_small_instances(kind: str) -> None:
    rng = np.random.default_rng(100 + KINDS.index(kind))
    for index in range(72):
        k = index % 8
        costs = random_terminal_costs(rng, k, kind)
        reference = brute_force_order(costs)
        assert_consistent(costs, reference)
        solutions = [held_karp(costs, Deadline())]
        # every B&B variant on every instance up to k = 6; one variant in turn at k = 7.
        variants = VARIANTS if k < 7 else [VARIANTS[index % len(VARIANTS)]]
        solutions += [solve_variant(costs, *variant) for variant in variants]
        for solution in solutions:
            assert solution.proven_optimal
            assert solution.cost == pytest.approx(reference.cost, abs=1e-9)
            assert solution.bound == pytest.approx(reference.cost, abs=1e-9)
            assert_consistent(costs, solution)


@pytest.mark.parametrize("kind", ("metric", "asymmetric", "directed_metric"))
def test_exact_solvers_agree_up_to_twelve_terminals(kind: str) -> None:
    rng = np.random.default_rng(7 + KINDS.index(kind))
    for k in (8, 9, 10, 11, 12) * 2:
        costs = random_terminal_costs(rng, k, kind)
        reference = held_karp(costs, Deadline())
        assert_consistent(costs, reference)
        variants = [("zeta", True, True), ("zeta", True, False), ("mst", True, True)]
        if k <= 10:
            variants.append(("zeta", False, True))
        for variant in variants:
            solution = solve_variant(costs, *variant, deadline=Deadline(Budget(time_limit=20)))
            assert solution.proven_optimal, variant
            assert solution.cost == pytest.approx(reference.cost, rel=1e-9), variant
            assert_consistent(costs, solution)


@settings(max_examples=40, deadline=None)
@given(arrays(np.int64, st.integers(2, 8).map(lambda n: (n, n)), elements=st.integers(0, 9)))
def test_solvers_agree_on_arbitrary_integer_costs(raw: np.ndarray) -> None:
    costs = raw.astype(float)
    np.fill_diagonal(costs, 0.0)
    optimum = brute_force_order(costs).cost
    assert held_karp(costs, Deadline()).cost == optimum
    for bound in ("zeta", "mst"):
        for dominance in (False, True):
            solution = branch_and_bound(costs, Deadline(), bound=bound,
                                              dominance=dominance)
            assert solution.cost == optimum


def test_trivial_sizes() -> None:
    for k in (0, 1):
        costs = random_terminal_costs(np.random.default_rng(k), k, "asymmetric")
        expected = tuple(range(1, k + 1))
        for solution in (brute_force_order(costs), held_karp(costs, Deadline()),
                         branch_and_bound(costs, Deadline()),
                         nearest_neighbour_two_opt(costs)):
            assert solution.order == expected
            assert solution.proven_optimal
            assert solution.cost == pytest.approx(order_cost(costs, expected))


def test_brute_force_refuses_large_instances() -> None:
    with pytest.raises(ValueError, match="exceeds"):
        brute_force_order(np.zeros((12, 12)))


def test_held_karp_states_and_memory_cap() -> None:
    costs = random_terminal_costs(np.random.default_rng(3), 10, "asymmetric")
    solved = held_karp(costs, Deadline())
    assert solved.stats["states"] == 10 * 2**9
    capped = held_karp(costs, Deadline(), max_states=1000)
    assert not capped.proven_optimal
    assert capped.stats["skipped"] == "memory"
    assert_consistent(costs, capped)
    assert capped.bound <= solved.cost + 1e-9


def test_held_karp_is_fast_at_twelve() -> None:
    costs = random_terminal_costs(np.random.default_rng(4), 12, "asymmetric")
    started = time.perf_counter()
    held_karp(costs, Deadline())
    assert time.perf_counter() - started < 0.5


def test_budgets_return_unproven_valid_orders() -> None:
    costs = random_terminal_costs(np.random.default_rng(9), 13, "asymmetric")
    optimum = held_karp(costs, Deadline()).cost
    tiny_time = Budget(time_limit=1e-9)
    for solution in (
        held_karp(costs, tiny_time.start()),
        branch_and_bound(costs, Budget(node_limit=1).start()),
        branch_and_bound(costs, Budget(node_limit=300).start(), bound="none"),
        branch_and_bound(costs, tiny_time.start(), dominance=True),
        branch_and_bound(costs, Budget(node_limit=1).start(),
                               incumbent=nearest_neighbour_two_opt(costs)),
    ):
        assert not solution.proven_optimal
        assert_consistent(costs, solution)
        assert solution.bound <= optimum + 1e-9
    assert held_karp(costs, tiny_time.start()).stats["skipped"] == "time"


def test_seeded_incumbent_is_kept_when_optimal() -> None:
    costs = random_terminal_costs(np.random.default_rng(12), 8, "metric")
    optimum = brute_force_order(costs)
    solution = branch_and_bound(costs, Deadline(), incumbent=optimum)
    assert solution.proven_optimal
    assert solution.cost == pytest.approx(optimum.cost)
    assert solution.stats["incumbent_updates"] == 0


def test_dominance_cuts_and_keeps_the_optimum() -> None:
    costs = random_terminal_costs(np.random.default_rng(21), 9, "asymmetric")
    plain = branch_and_bound(costs, Deadline())
    memo = branch_and_bound(costs, Deadline(), dominance=True)
    assert memo.cost == pytest.approx(plain.cost)
    assert memo.stats["dominance_pruned"] > 0
    assert memo.stats["nodes"] < plain.stats["nodes"]


def single_reversal_improves(costs: np.ndarray, order: tuple[int, ...]) -> bool:
    base = order_cost(costs, order)
    for i in range(len(order)):
        for j in range(i + 1, len(order)):
            candidate = order[:i] + order[i:j + 1][::-1] + order[j + 1:]
            if order_cost(costs, candidate) < base - 1e-9:
                return True
    return False


def single_move_improves(costs: np.ndarray, order: tuple[int, ...]) -> bool:
    base = order_cost(costs, order)
    for length in (1, 2, 3):
        for i in range(len(order) - length + 1):
            segment, rest = order[i:i + length], order[:i] + order[i + length:]
            for position in range(len(rest) + 1):
                candidate = rest[:position] + segment + rest[position:]
                if order_cost(costs, candidate) < base - 1e-9:
                    return True
    return False


@pytest.mark.parametrize("kind", ("asymmetric", "metric", "zeros"))
def test_local_search_reaches_local_optima(kind: str) -> None:
    rng = np.random.default_rng(31 + KINDS.index(kind))
    for _ in range(25):
        k = int(rng.integers(2, 10))
        costs = random_terminal_costs(rng, k, kind)
        start = tuple(int(t) for t in rng.permutation(np.arange(1, k + 1)))
        reversed_ = two_opt(costs, start)
        check_order(costs, reversed_)
        assert order_cost(costs, reversed_) <= order_cost(costs, start) + 1e-9
        assert not single_reversal_improves(costs, reversed_)
        moved = or_opt(costs, start)
        check_order(costs, moved)
        assert not single_move_improves(costs, moved)
        combined = nearest_neighbour_two_opt(costs)
        assert_consistent(costs, combined)
        assert combined.bound == 0.0 and not combined.proven_optimal
        assert not single_reversal_improves(costs, combined.order)
        assert not single_move_improves(costs, combined.order)
        assert combined.cost <= order_cost(costs, nearest_neighbour_order(costs)) + 1e-9


def test_local_search_scales_to_two_hundred_terminals() -> None:
    rng = np.random.default_rng(8)
    points = rng.random((202, 2))
    costs = np.sqrt(((points[:, None] - points[None]) ** 2).sum(-1))
    costs = costs * (1 + 0.2 * rng.random(costs.shape))  # a little asymmetry
    np.fill_diagonal(costs, 0.0)
    started = time.perf_counter()
    solution = nearest_neighbour_two_opt(costs)
    assert time.perf_counter() - started < 2.0
    assert_consistent(costs, solution)
    assert solution.cost < order_cost(costs, nearest_neighbour_order(costs))


def test_local_search_respects_an_expired_deadline() -> None:
    costs = random_terminal_costs(np.random.default_rng(1), 30, "asymmetric")
    solution = nearest_neighbour_two_opt(costs, Budget(time_limit=1e-9).start())
    assert_consistent(costs, solution)


@pytest.mark.parametrize("k", [2, 3, 6, 9, 12])
def test_held_karp_one_pass_layers_equal_the_per_node_passes(k, monkeypatch):
    """The two layer schedules do the same float operations: same order, same cost,
    also with unreachable entries (directed graphs); both equal brute force."""
    from maneuver.problems.itinerary.solvers import held_karp as module

    rng = np.random.default_rng(k)
    for trial in range(4):
        costs = rng.integers(1, 60, size=(k + 2, k + 2)).astype(float)
        if trial % 2:
            costs[rng.random(costs.shape) < 0.15] = np.inf
            costs[0, 1:] = np.minimum(costs[0, 1:], 500.0)  # keep some walk finite
        one_pass = module.held_karp(costs, Budget().start())
        monkeypatch.setattr(module, "ONE_PASS_LAYERS_UP_TO", 0)
        per_node = module.held_karp(costs, Budget().start())
        monkeypatch.undo()
        assert one_pass.order == per_node.order and one_pass.cost == per_node.cost
        if k <= 9:
            best = min(order_cost(costs, order)
                       for order in itertools.permutations(range(1, k + 1)))
            assert one_pass.cost == best
