"""Itinerary input limits: big missions, overflowing weights,
generation caps, the text output, the DP's memory cap, warnings on directed graphs."""

from __future__ import annotations

import argparse
import itertools
import math
import time
import warnings

import numpy as np
import pytest

from maneuver.budget import Budget, Deadline
from maneuver.errors import ConfigError, InputError
from maneuver.problems.itinerary import generators, instance_batches
from maneuver.problems.itinerary.cli import format_result, generate
from maneuver.problems.itinerary.formats.io import read_graph, write_graph
from maneuver.problems.itinerary.model import MAX_TOTAL_WEIGHT, Graph, Mission
from maneuver.problems.itinerary.solvers import held_karp as held_karp_module
from maneuver.problems.itinerary.solvers.astar import _MinimumSpanningTreeHeuristic
from maneuver.problems.itinerary.solvers.branch_and_bound import solve_branch_and_bound
from maneuver.problems.itinerary.solvers.held_karp import held_karp
from maneuver.problems.itinerary.solvers.heuristics import nearest_neighbour_two_opt
from maneuver.problems.itinerary.solvers.node_bounds import (
    MinimumSpanningTreeNodeBound,
    ZetaNodeBound,
)
from maneuver.result import Status
from maneuver.stack import load_stack
from maneuver.testing import exact_stacks, plugin_host_for_tests, shipped_stacks, stack_or_skip


def check_walk(mission: Mission, result) -> None:
    """A real walk start..dest through every mandatory node, costing what it claims."""
    graph = mission.graph
    path = result.solution["path"]
    assert path[0] == mission.start and path[-1] == mission.dest
    assert set(mission.mandatory) <= set(path)
    weights = {(int(t), int(h)): float(w) for t, h, w in
               zip(graph.arc_tails, graph.arc_heads, graph.arc_weights, strict=True)}
    index = graph.index
    total = sum(weights[(index[a], index[b])] for a, b in itertools.pairwise(path))
    assert total == pytest.approx(result.objective, rel=1e-9, abs=1e-9)


# 1. Any number of mandatory nodes --------------------------------------------------

@pytest.fixture(scope="module")
def mission_300():
    graph = generators.random_connected_graph(400, 0.02, seed=8)
    return generators.uniform_instances(graph, 1, 300, seed=8)[0]


@pytest.mark.parametrize("name", shipped_stacks(plugin_host_for_tests(), "itinerary"))
def test_every_shipped_stack_takes_300_mandatory_nodes(pm, mission_300, name):
    """From 64 mandatory nodes on, bnb / bnb-plain / astar raised OverflowError (bit
    masks in int64 arrays): every stack now answers within its budget, never raises."""
    stack = stack_or_skip(name, pm)
    started = time.perf_counter()
    result = stack.solve(mission_300, Budget(time_limit=1))
    elapsed = time.perf_counter() - started
    assert result.status in (Status.OPTIMAL, Status.FEASIBLE, Status.UNKNOWN)
    assert elapsed < 20, f"{name} took {elapsed:.1f} s on a 1 s budget"
    if result.solution is not None:
        check_walk(mission_300, result)


@pytest.mark.parametrize("k", [5, 40, 62, 63, 64, 70, 130])
def test_node_bounds_beyond_int64_masks_match_the_fast_path(k):
    """The Python-int path (k > 62) lists the same terminals, and on k <= 62 gives the
    same vectors as the int64 fast path."""
    rng = np.random.default_rng(k)
    costs = rng.integers(1, 100, (k + 2, k + 2)).astype(float)
    np.fill_diagonal(costs, 0.0)
    for kind in (ZetaNodeBound, MinimumSpanningTreeNodeBound):
        bound, slow = kind(costs), kind(costs)
        assert (bound.terminal_bits is None) == (k > 62)
        slow.terminal_bits = None  # the Python-int path on every k
        for _ in range(5):
            visited = int.from_bytes(rng.bytes(k // 8 + 1), "little") & bound.full
            visited &= ~(1 << int(rng.integers(k)))  # at least one terminal remains
            expected = [t + 1 for t in range(k) if not visited >> t & 1]
            assert bound.remaining_terminals(visited).tolist() == expected
            assert slow.remaining_terminals(visited).tolist() == expected
            assert slow._vector(visited) == pytest.approx(bound._vector(visited))


def test_astar_heuristic_beyond_int64_masks():
    rng = np.random.default_rng(3)
    n, k = 90, 70
    dist = rng.integers(1, 50, (n, n)).astype(float)
    np.fill_diagonal(dist, 0.0)
    mandatory = np.arange(1, k + 1)
    heuristic = _MinimumSpanningTreeHeuristic(dist, mandatory, n - 1)
    assert heuristic.bits is None
    remaining = (1 << 69) | (1 << 3) | 1
    vector = heuristic.vector(remaining)
    nodes = mandatory[[0, 3, 69]]
    assert len(vector) == n and math.isfinite(vector[0])
    assert vector[0] >= dist[0, nodes].min()


def test_branch_and_bound_with_dominance_on_300_terminals():
    """The dominance key (visited << 8 | last) collided from k = 255 on."""
    rng = np.random.default_rng(5)
    k = 300
    costs = rng.integers(1, 100, (k + 2, k + 2)).astype(float)
    np.fill_diagonal(costs, 0.0)
    solution = solve_branch_and_bound(costs, Deadline(Budget(time_limit=0.5)),
                                      incumbent=nearest_neighbour_two_opt(costs),
                                      bound=ZetaNodeBound(costs), dominance=True)
    assert sorted(solution.order) == list(range(1, k + 1))


# 2. Weights whose sums overflow ----------------------------------------------------

def test_weights_whose_sum_overflows_are_refused(tmp_path):
    """a-b and b-c of 1e308 each made 'c' look unreachable (1e308 + 1e308 = inf)."""
    edges = [("a", "b", 1e308), ("b", "c", 1e308)]
    with pytest.raises(InputError, match="weight") as caught:
        Graph.from_edges(None, edges)
    assert caught.value.field == "weight" and caught.value.value == 1e308
    path = tmp_path / "huge.edgelist"
    path.write_text("a b 1e308\nb c 1e308\n")
    with pytest.raises(InputError, match=r"huge\.edgelist"):
        read_graph(path)


def test_weights_just_under_the_limit_solve_to_a_finite_cost(pm):
    graph = Graph.from_edges(None, [("a", "b", 0.4 * MAX_TOTAL_WEIGHT),
                                    ("b", "c", 0.5 * MAX_TOTAL_WEIGHT)])
    mission = Mission.create(graph, "a", "c", ["b"])
    for name in ("itinerary", "itinerary/bnb", "itinerary/astar"):
        result = load_stack(name, host=pm).solve(mission)
        assert result.status is Status.OPTIMAL
        assert result.objective == pytest.approx(0.9 * MAX_TOTAL_WEIGHT)


# 3. Generation caps ----------------------------------------------------------------

def _generate_args(graph_path, output, **overrides) -> argparse.Namespace:
    values = {"what": "instances", "graph": [graph_path], "method": "algorithm1",
              "gamma": 1, "count": None, "write_all": False, "mandatory": 3, "seed": 0,
              "missions": False, "output": output, "executor": "local",
              "executor_option": [], "workers": 1, "excluded_nodes": 0, "excluded_edges": 0,
              "max_crossings": None}
    values.update(overrides)
    return argparse.Namespace(**values)


@pytest.fixture()
def graph_file(tmp_path):
    path = tmp_path / "g.json"
    write_graph(generators.random_connected_graph(30, 0.15, seed=1), path)
    return path


def _job(graph_path, output, **overrides):
    values = {"graph": read_graph(graph_path), "source": str(graph_path),
              "method": "algorithm1", "gamma": 1, "count": None, "mandatory": 3, "seed": 0,
              "missions": False, "output": output}
    values.update(overrides)
    return instance_batches.InstanceJob(**values)


def test_algorithm1_honours_count(graph_file, tmp_path):
    _, written = instance_batches.generate_for_graph(
        _job(graph_file, tmp_path / "out", count=3))
    assert written == 3 and len(list((tmp_path / "out").iterdir())) == 3


def test_algorithm1_above_the_limit_is_refused_unless_all(graph_file, tmp_path,
                                                         monkeypatch):
    monkeypatch.setattr(instance_batches, "MAX_ALGORITHM1_INSTANCES", 5)
    with pytest.raises(InputError, match="--count N or pass --all"):
        instance_batches.generate_for_graph(_job(graph_file, tmp_path / "refused"))
    assert not (tmp_path / "refused").exists()  # nothing written
    _, written = instance_batches.generate_for_graph(
        _job(graph_file, tmp_path / "all", write_all=True))
    assert written > 5


def test_generate_command_caps_and_refuses_a_bad_count(graph_file, tmp_path, capsys):
    args = _generate_args(graph_file, tmp_path / "cli", count=2)
    assert generate(args) == 0
    assert len(list((tmp_path / "cli").iterdir())) == 2
    with pytest.raises(InputError, match="--count"):
        generate(_generate_args(graph_file, tmp_path / "zero", count=0))


def test_uniform_count_defaults_to_ten(graph_file, tmp_path):
    _, written = instance_batches.generate_for_graph(
        _job(graph_file, tmp_path / "u", method="uniform"))
    assert written == instance_batches.DEFAULT_UNIFORM_COUNT == 10


# 4. / 5. The text output ------------------------------------------------------------

def _small_mission() -> Mission:
    graph = Graph.from_edges(None, [("a", "b", 1), ("b", "c", 2), ("c", "d", 1),
                                    ("d", "e", 4), ("a", "e", 10)])
    return Mission.create(graph, "a", "e", ["c", "d"])


def test_text_order_is_the_mandatory_nodes_like_json(pm):
    mission = _small_mission()
    result = load_stack("itinerary", host=pm).solve(mission)
    text = format_result(mission, result)
    assert result.solution["order"] == ["c", "d"]
    assert "mandatory order: c -> d\n" in text
    assert "a -> c" not in text and "d -> e" not in text


def test_dp_skipped_for_memory_says_so_in_text(tmp_path, pm):
    stack_file = tmp_path / "dp.toml"
    stack_file.write_text('problem = "itinerary"\n[solver]\nname = "dp"\nmax_states = 10\n')
    graph = generators.random_connected_graph(20, 0.2, seed=2)
    mission = generators.uniform_instances(graph, 1, 6, seed=2)[0]
    result = load_stack(stack_file, host=pm).solve(mission)
    assert result.status is Status.FEASIBLE and result.stats["skipped"] == "memory"
    text = format_result(mission, result)
    assert "note:    search skipped:" in text and "max_states = 10" in text


@pytest.mark.parametrize("value", ["0", "-3", "true", "1e11"])
def test_dp_refuses_a_max_states_that_is_not_a_positive_integer(tmp_path, pm, value):
    stack_file = tmp_path / "dp.toml"
    stack_file.write_text(
        f'problem = "itinerary"\n[solver]\nname = "dp"\nmax_states = {value}\n')
    with pytest.raises(ConfigError, match="max_states"):
        load_stack(stack_file, host=pm)


def test_dp_with_a_huge_max_states_falls_back_at_once_when_memory_lacks(monkeypatch):
    """max_states = 1e11 ended in MemoryError after 40 s: the DP now checks what it
    would allocate against the memory available and falls back, saying why."""
    rng = np.random.default_rng(0)
    costs = rng.integers(1, 100, (32, 32)).astype(float)
    np.fill_diagonal(costs, 0.0)
    monkeypatch.setattr(held_karp_module, "available_memory", lambda: 1 << 30)
    started = time.perf_counter()
    solution = held_karp(costs, Deadline(), max_states=10 ** 11)
    assert time.perf_counter() - started < 5
    assert not solution.proven_optimal and solution.stats["skipped"] == "memory"
    assert "GiB" in solution.stats["skipped_detail"]
    assert sorted(solution.order) == list(range(1, 31))


def test_dp_that_runs_out_of_memory_falls_back(monkeypatch):
    def no_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(held_karp_module, "_held_karp", no_memory)
    rng = np.random.default_rng(1)
    costs = rng.integers(1, 100, (8, 8)).astype(float)
    np.fill_diagonal(costs, 0.0)
    solution = held_karp(costs, Deadline())
    assert solution.stats["skipped"] == "memory" and not solution.proven_optimal


# 6. No warnings on directed instances ----------------------------------------------

def _directed_missions(count: int):
    """Directed graphs that are not strongly connected: ``C`` holds ``inf``."""
    missions = []
    for seed in range(count):
        rng = np.random.default_rng(seed)
        n = 25
        edges = [(i, i + 1, float(rng.integers(1, 100))) for i in range(n - 1)]
        for _ in range(40):
            a, b = sorted(int(v) for v in rng.choice(n, 2, replace=False))
            edges.append((a, b, float(rng.integers(1, 100))))
        graph = Graph.from_edges(range(n), edges, directed=True)
        mandatory = [int(v) for v in rng.choice(np.arange(1, n - 1), 8, replace=False)]
        missions.append(Mission.create(graph, 0, n - 1, mandatory))
    missions.extend(generators.uniform_instances(
        generators.random_connected_graph(30, 0.05, seed=4, directed=True), 2, 8, seed=4))
    return missions


EXACT = set(exact_stacks(plugin_host_for_tests(), "itinerary"))


@pytest.mark.parametrize("name", shipped_stacks(plugin_host_for_tests(), "itinerary"))
def test_directed_instances_raise_no_warning(pm, name):
    """heuristics.py subtracted inf from inf (RuntimeWarning, and nan deltas); the
    nearest-neighbour order could also pick a visited terminal when every
    unvisited one was out of reach."""
    stack = stack_or_skip(name, pm)
    # a local search spends its whole budget: 1 s shows the warnings as well as 5
    seconds = 5 if name in EXACT else 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for mission in _directed_missions(3):
            result = stack.solve(mission, Budget(time_limit=seconds))
            assert result.status in (Status.OPTIMAL, Status.FEASIBLE, Status.INFEASIBLE)
            if result.solution is not None:
                check_walk(mission, result)


def test_heuristics_on_costs_with_inf_return_permutations():
    rng = np.random.default_rng(0)
    for _ in range(100):
        k = int(rng.integers(3, 12))
        costs = rng.integers(1, 100, (k + 2, k + 2)).astype(float)
        costs[rng.random((k + 2, k + 2)) < 0.4] = np.inf
        np.fill_diagonal(costs, 0.0)
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            solution = nearest_neighbour_two_opt(costs)
        assert sorted(solution.order) == list(range(1, k + 1))
