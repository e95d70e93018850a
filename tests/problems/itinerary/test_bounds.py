"""The remaining-cost bounds never exceed the optimum of their sub-problem (§3.3.4-5)."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from maneuver.problems.itinerary.solvers.bounds import (
    minimum_spanning_tree_weight,
    mst_remaining,
    zeta_remaining,
)
from maneuver.problems.itinerary.testing import (
    COST_KINDS,
    random_terminal_costs,
    sub_problem_optimum,
)

KINDS = COST_KINDS





def random_subproblem(rng: np.random.Generator, k: int) -> tuple[int, np.ndarray]:
    """A tree node: current terminal (0 = root) and the mandatory terminals left."""
    if k == 0 or rng.random() < 0.25:
        return 0, np.arange(1, k + 1)
    current = int(rng.integers(1, k + 1))
    others = np.array([t for t in range(1, k + 1) if t != current])
    keep = rng.random(others.size) < 0.7
    return current, others[keep]


def zeta_by_the_book(costs: np.ndarray, current: int, remaining: np.ndarray) -> float:
    """Eq. 3.11 written literally (symmetric costs): min_1/min_2 over D \\ {x}."""
    dest = costs.shape[0] - 1
    terminals = [current, *remaining.tolist(), dest]

    def smallest(x: int) -> list[float]:
        return sorted(costs[x, y] for y in terminals if y != x)

    total = smallest(current)[0] + smallest(dest)[0]
    for r in remaining.tolist():
        first, second = smallest(r)[:2]
        total += first + second
    return total / 2


@pytest.mark.parametrize("kind", KINDS)
def test_bounds_never_exceed_the_subproblem_optimum(kind: str) -> None:
    rng = np.random.default_rng(KINDS.index(kind))
    for _ in range(120):
        k = int(rng.integers(0, 7))
        costs = random_terminal_costs(rng, k, kind)
        current, remaining = random_subproblem(rng, k)
        optimum = sub_problem_optimum(costs, current, remaining)
        assert zeta_remaining(costs, current, remaining) <= optimum + 1e-9
        assert mst_remaining(costs, current, remaining) <= optimum + 1e-9


@pytest.mark.parametrize("kind", ("metric", "nonmetric_symmetric", "start_is_dest"))
def test_zeta_is_equation_3_11_on_symmetric_costs(kind: str) -> None:
    rng = np.random.default_rng(11)
    for _ in range(100):
        k = int(rng.integers(1, 8))
        costs = random_terminal_costs(rng, k, kind)
        current, remaining = random_subproblem(rng, k)
        if remaining.size == 0:
            continue
        assert zeta_remaining(costs, current, remaining) == pytest.approx(
            zeta_by_the_book(costs, current, remaining), abs=1e-9)


def test_empty_remaining_set_gives_the_last_arc_exactly() -> None:
    rng = np.random.default_rng(5)
    for kind in KINDS:
        costs = random_terminal_costs(rng, 4, kind)
        for current in range(5):
            empty = np.array([], dtype=int)
            assert zeta_remaining(costs, current, empty) == costs[current, 5]
            assert mst_remaining(costs, current, empty) == costs[current, 5]


def test_zeta_is_tight_on_a_line() -> None:
    # terminals on a line, visited left to right: every min is the neighbour's arc.
    positions = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    costs = np.abs(positions[:, None] - positions[None, :])
    assert zeta_remaining(costs, 0, np.array([1, 2, 3])) == pytest.approx(4.0)


def test_spanning_tree_counts_zero_weight_edges() -> None:
    rng = np.random.default_rng(2)
    for _ in range(50):
        n = int(rng.integers(1, 9))
        weights = np.where(rng.random((n, n)) < 0.5, 0.0, rng.integers(1, 9, (n, n)))
        weights = np.minimum(weights, weights.T).astype(float)
        np.fill_diagonal(weights, 0.0)
        graph = nx.Graph()
        graph.add_nodes_from(range(n))
        graph.add_weighted_edges_from(
            (i, j, weights[i, j]) for i in range(n) for j in range(i + 1, n))
        reference = nx.minimum_spanning_tree(graph).size(weight="weight")
        assert minimum_spanning_tree_weight(weights) == pytest.approx(reference)


@settings(max_examples=60, deadline=None)
@given(arrays(np.int64, st.tuples(st.integers(2, 8)).map(lambda t: (t[0], t[0])),
              elements=st.integers(0, 6)),
       st.data())
def test_bounds_are_admissible_on_arbitrary_integer_costs(raw: np.ndarray,
                                                           data: st.DataObject) -> None:
    costs = raw.astype(float)
    np.fill_diagonal(costs, 0.0)
    k = costs.shape[0] - 2
    current = data.draw(st.integers(0, k))
    pool = [t for t in range(1, k + 1) if t != current]
    chosen = data.draw(st.lists(st.sampled_from(pool), unique=True) if pool else st.just([]))
    remaining = np.array(sorted(chosen) if current else pool, dtype=int)
    optimum = sub_problem_optimum(costs, current, remaining)
    assert zeta_remaining(costs, current, remaining) <= optimum + 1e-9
    assert mst_remaining(costs, current, remaining) <= optimum + 1e-9
