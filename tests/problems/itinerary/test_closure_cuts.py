"""The separation routines of the closure MILP (``solvers/closure_cuts.py``) on random
fractional points, against brute force over every node subset (n <= 10).

Cuts that skip a family (say the 2-node sets) used to show only as time-outs."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from maneuver.problems.itinerary.solvers.closure_cuts import (
    CUT_EPSILON,
    TourGraph,
    blossom_rows,
    components,
    stoer_wagner_cuts,
    subtour_rows,
    support_weights,
)


def tour_graph(n: int, symmetric: bool) -> TourGraph:
    return TourGraph(np.ones((n, n)), symmetric, True, np.ones((n, n), dtype=bool))


def cycles_point(tour: TourGraph, rng: np.random.Generator, shortest: int) -> np.ndarray:
    """0/1 values of a union of disjoint cycles covering every node (each at least
    ``shortest`` long): degree 2 (in and out degree 1 when directed)."""
    n = tour.size
    nodes = rng.permutation(n)
    values = np.zeros(tour.tails.size)
    position = 0
    while position < n:
        left = n - position
        length = left if left < 2 * shortest else int(rng.integers(shortest, left - shortest + 1))
        cycle = nodes[position:position + length]
        for a, b in zip(cycle, np.roll(cycle, -1), strict=True):
            values[tour.index[a, b]] += 1.0
        position += length
    return values


def fractional_point(tour: TourGraph, rng: np.random.Generator) -> np.ndarray:
    """A convex combination of two or three cycle covers: degree 2, often fractional,
    often with violated subtours (2-cycles included when directed)."""
    shortest = 3 if tour.symmetric else 2
    covers = [cycles_point(tour, rng, shortest) for _ in range(int(rng.integers(2, 4)))]
    weights = rng.dirichlet(np.ones(len(covers)))
    return sum(w * c for w, c in zip(weights, covers, strict=True))


def cut_weight(weights: np.ndarray, subset: tuple[int, ...]) -> float:
    inside = np.zeros(weights.shape[0], dtype=bool)
    inside[list(subset)] = True
    return float(weights[np.ix_(inside, ~inside)].sum())


def all_subsets(n: int):
    """Every proper non-empty subset containing node 0 (its complement is the same cut)."""
    for size in range(1, n):
        for rest in itertools.combinations(range(1, n), size - 1):
            yield (0, *rest)


CASES = [(n, symmetric, seed) for n in (4, 5, 6, 8, 10) for symmetric in (True, False)
         for seed in range(6)]


@pytest.mark.parametrize(("n", "symmetric", "seed"), CASES)
def test_components_and_minimum_cuts_against_brute_force(n, symmetric, seed):
    rng = np.random.default_rng(1000 * n + seed + (0 if symmetric else 500))
    tour = tour_graph(n, symmetric)
    for values in (fractional_point(tour, rng),  # mostly connected
                   cycles_point(tour, rng, 3 if symmetric else 2)):  # often not
        check_components_and_cuts(n, support_weights(tour, values))


def check_components_and_cuts(n: int, weights: np.ndarray) -> None:
    cuts = {subset: cut_weight(weights, subset) for subset in all_subsets(n)}

    # connected components: every one is found, nothing else
    zero = [set(s) for s, w in cuts.items() if w <= 1e-12]
    zero_sides = zero + [set(range(n)) - s for s in zero]
    minimal = {frozenset(s) for s in zero_sides
               if not any(t < s for t in zero_sides)}
    found = {frozenset(int(v) for v in part) for part in components(weights)}
    assert found == (minimal if len(minimal) > 1 else set())

    # Stoer-Wagner: every returned set is violated, the global minimum is among them
    minimum = min(cuts.values())
    sets = stoer_wagner_cuts(weights, 2.0)
    for part in sets:
        assert cut_weight(weights, tuple(int(v) for v in part)) < 2.0 - CUT_EPSILON
    if minimum < 2.0 - CUT_EPSILON:
        assert sets, f"a violated subtour (cut {minimum}) was missed"
        assert min(cut_weight(weights, tuple(int(v) for v in part)) for part in sets) \
            == pytest.approx(minimum, abs=1e-9)
    else:
        assert not sets


@pytest.mark.parametrize(("n", "symmetric", "seed"), CASES)
def test_every_violated_subtour_gets_a_violated_row(n, symmetric, seed):
    """Each violated set, 2-node sets included, gives a row ``x(E(S)) <= |S| - 1``
    (written on the smaller side) that the point violates."""
    rng = np.random.default_rng(7000 * n + seed + (0 if symmetric else 500))
    tour = tour_graph(n, symmetric)
    values = fractional_point(tour, rng)
    weights = support_weights(tour, values)
    fixed_zero = np.zeros(values.size, dtype=bool)
    for subset in all_subsets(n):
        violated = cut_weight(weights, subset) < 2.0 - CUT_EPSILON
        rows = subtour_rows(tour, [np.array(subset)], fixed_zero)
        if not violated:
            continue
        assert rows is not None, f"violated set {subset} gave no row"
        upper, _, indices = rows
        assert len(upper) == 1
        side = set(subset) if 2 * len(subset) <= n else set(range(n)) - set(subset)
        assert upper[0] == len(side) - 1
        expected = {int(tour.index[a, b]) for a in side for b in side if a != b}
        assert set(indices.tolist()) == expected
        assert values[indices].sum() > upper[0] + CUT_EPSILON


def tour_values(tour: TourGraph, cycle: tuple[int, ...]) -> np.ndarray:
    values = np.zeros(tour.tails.size)
    for a, b in zip(cycle, (*cycle[1:], cycle[0]), strict=False):
        values[tour.index[a, b]] = 1.0
    return values


def comb_point(tour: TourGraph, handle: int, rng: np.random.Generator) -> np.ndarray:
    """Two odd cycles of ``x = 1/2`` joined by a perfect matching of ``x = 1`` (the
    prism for ``handle = 3``): degree 2, each cycle a violated blossom with
    ``handle`` disjoint teeth."""
    nodes = rng.permutation(2 * handle)
    first, second = nodes[:handle], nodes[handle:]
    values = np.zeros(tour.tails.size)
    for cycle in (first, second):
        for a, b in zip(cycle, np.roll(cycle, -1), strict=True):
            values[tour.index[a, b]] += 0.5
    for a, b in zip(first, second, strict=True):
        values[tour.index[a, b]] += 1.0
    return values


@pytest.mark.parametrize("handle", [3, 5])
@pytest.mark.parametrize("seed", range(4))
def test_blossoms_of_the_odd_component_family_are_found(handle, seed):
    rng = np.random.default_rng(seed)
    tour = tour_graph(2 * handle, True)
    values = comb_point(tour, handle, rng)
    rows = blossom_rows(tour, values, np.zeros(values.size, dtype=bool))
    assert rows is not None
    upper, starts, indices = rows
    assert len(upper) == 2  # one per odd cycle
    bounds = np.split(indices, starts[1:])
    for bound, row in zip(upper, bounds, strict=True):
        assert bound == handle + (handle - 1) / 2
        assert values[row].sum() > bound + CUT_EPSILON


@pytest.mark.parametrize("seed", range(20))
def test_blossom_rows_are_violated_and_valid_for_every_tour(seed):
    """Every returned row cuts the point and no Hamiltonian cycle (n = 7: all 360)."""
    rng = np.random.default_rng(seed)
    n = 7 if seed % 2 else 6
    tour = tour_graph(n, True)
    values = (comb_point(tour, 3, rng) if n == 6 and seed % 4 == 0
              else fractional_point(tour, rng))
    rows = blossom_rows(tour, values, np.zeros(values.size, dtype=bool))
    if rows is None:
        return
    upper, starts, indices = rows
    tours = [tour_values(tour, (0, *rest)) for rest in itertools.permutations(range(1, n))]
    for bound, row in zip(upper, np.split(indices, starts[1:]), strict=True):
        assert values[row].sum() > bound + CUT_EPSILON
        assert all(t[row].sum() <= bound + 1e-9 for t in tours)
