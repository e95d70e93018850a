"""The generic depth-first branch and bound engine on a toy assignment problem."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuver.budget import Budget
from maneuver.search import DepthFirstBranchAndBound, Incumbent


class Assignment:
    """Assign worker i (depth i) to a distinct task; node = (assigned tasks tuple, cost)."""

    def __init__(self, costs: np.ndarray) -> None:
        self.costs = costs
        self.n = costs.shape[0]

    def root(self):
        return ((), 0.0)

    def children(self, node):
        tasks, cost = node
        worker = len(tasks)
        free = [t for t in range(self.n) if t not in tasks]
        free.sort(key=lambda t: self.costs[worker, t])
        return [((*tasks, t), cost + self.costs[worker, t]) for t in free]

    def is_leaf(self, node):
        return len(node[0]) == self.n

    def cost(self, node):
        return node[1]

    def solution(self, node):
        return node[0]


class RowMinimumBound:
    """Admissible: every remaining worker pays at least its cheapest task."""

    def __init__(self, costs):
        self.row_min = costs.min(axis=1)

    def remaining(self, node):
        return float(self.row_min[len(node[0]):].sum())


def brute_force(costs):
    n = costs.shape[0]
    return min(sum(costs[i, p[i]] for i in range(n)) for p in itertools.permutations(range(n)))


@settings(max_examples=60, deadline=None)
@given(st.integers(1, 6), st.integers(0, 10_000), st.booleans())
def test_engine_finds_the_optimum(n, seed, with_bound):
    costs = np.random.default_rng(seed).integers(0, 20, size=(n, n)).astype(float)
    problem = Assignment(costs)
    engine = DepthFirstBranchAndBound(problem, RowMinimumBound(costs) if with_bound else None)
    outcome = engine.run(Budget().start())
    assert outcome.complete
    assert outcome.incumbent.cost == pytest.approx(brute_force(costs))
    tasks = outcome.incumbent.solution
    assert sorted(tasks) == list(range(n))
    assert sum(costs[i, t] for i, t in enumerate(tasks)) == pytest.approx(outcome.incumbent.cost)


def test_bound_prunes_and_counts():
    costs = np.random.default_rng(3).integers(1, 50, size=(7, 7)).astype(float)
    plain = DepthFirstBranchAndBound(Assignment(costs)).run(Budget().start())
    bounded = DepthFirstBranchAndBound(Assignment(costs), RowMinimumBound(costs)).run(
        Budget().start())
    assert bounded.incumbent.cost == pytest.approx(plain.incumbent.cost)
    assert bounded.nodes < plain.nodes
    assert bounded.pruned > 0


def test_optimal_initial_incumbent_is_kept_and_proven():
    costs = np.random.default_rng(4).integers(1, 50, size=(6, 6)).astype(float)
    best = brute_force(costs)
    outcome = DepthFirstBranchAndBound(Assignment(costs), RowMinimumBound(costs)).run(
        Budget().start(), Incumbent(best, "given", "test"))
    assert outcome.complete and outcome.incumbent.source == "test"
    assert outcome.incumbent_updates == 0


def test_node_limit_stops_with_incomplete_outcome():
    costs = np.random.default_rng(5).integers(1, 50, size=(9, 9)).astype(float)
    outcome = DepthFirstBranchAndBound(Assignment(costs)).run(
        Budget(node_limit=100).start(), check_every=10)
    assert not outcome.complete
    assert outcome.nodes <= 110
