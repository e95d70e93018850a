"""Every exact itinerary stack against brute force and against each other (through Stack.solve).

Brute force for |M| <= 7, pairwise agreement up to |M| = 12, on seeded random and
terrain instances, directed and undirected; each result's path is checked to be a
real walk from start to dest through every mandatory node, costing what it claims.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.errors import MissingDependencyError
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths.prepared import prepare
from maneuver.problems.itinerary.solvers.brute_force import brute_force_order
from maneuver.result import Status
from maneuver.stack import load_stack
from maneuver.testing import (
    assert_same_optimum,
    exact_stacks,
    plugin_host_for_tests,
    stack_or_skip,
)


@pytest.fixture(scope="module")
def stacks(pm):
    """Every exact shipped stack (from the registry) that can run here, and the default."""
    names = exact_stacks(pm, "itinerary")
    assert {"itinerary/dp", "itinerary/bnb", "itinerary/astar", "itinerary/flow",
            "itinerary/closure_milp"} <= set(names)
    assembled = {"itinerary": load_stack("itinerary", host=pm)}
    for name in names:
        try:
            assembled[name] = load_stack(name, host=pm)
        except MissingDependencyError:  # reported by test_every_exact_stack_assembles
            continue
    return assembled


@pytest.mark.parametrize("name", exact_stacks(plugin_host_for_tests(), "itinerary"))
def test_every_exact_stack_assembles(pm, name):
    """Each exact stack of the matrix assembles here, or is skipped naming its extra
    (the matrix below then runs without it)."""
    stack = stack_or_skip(name, pm)
    assert stack.solver_spec.exact


def check_walk(mission: Mission, result) -> None:
    """The returned path is a walk start..dest through all mandatory nodes with that cost."""
    graph = mission.graph
    path = result.solution["path"]
    assert path[0] == mission.start and path[-1] == mission.dest
    assert set(mission.mandatory) <= set(path)
    weights = {}
    for t, h, w in zip(graph.arc_tails, graph.arc_heads, graph.arc_weights, strict=True):
        weights[(int(t), int(h))] = float(w)
    index = graph.index
    total = sum(weights[(index[a], index[b])] for a, b in itertools.pairwise(path))
    assert total == pytest.approx(result.objective, rel=1e-9, abs=1e-9)
    assert sorted(result.solution["order"], key=str) == sorted(mission.mandatory, key=str)


def random_missions(count: int, k_range: tuple[int, int], seed: int):
    rng = np.random.default_rng(seed)
    missions = []
    for number in range(count):
        kind = number % 4
        n = int(rng.integers(max(k_range[1] + 2, 8), max(k_range[1] + 2, 8) + 12))
        if kind == 0:
            graph = generators.random_connected_graph(n, 0.15, seed=int(rng.integers(1 << 30)))
        elif kind == 1:
            graph = generators.random_connected_graph(n, 0.2, seed=int(rng.integers(1 << 30)),
                                                      directed=True)
        elif kind == 2:
            graph = generators.terrain_graph(n, seed=int(rng.integers(1 << 30)))
        else:
            graph = generators.terrain_graph(n, seed=int(rng.integers(1 << 30)),
                                             method="geometric")
        k = int(rng.integers(k_range[0], k_range[1] + 1))
        missions.append(generators.uniform_instances(graph, 1, k,
                                                     seed=int(rng.integers(1 << 30)))[0])
    return missions


@pytest.mark.parametrize("chunk", range(8))
def test_exact_stacks_equal_brute_force_up_to_7(stacks, chunk):
    for mission in random_missions(28, (0, 7), seed=100 + chunk):
        prepared = prepare(mission)
        reference = brute_force_order(prepared.costs).cost if prepared.k else float(
            prepared.costs[0, -1])
        objectives = {}
        for name, stack in stacks.items():
            result = stack.solve(mission, Budget(time_limit=60))
            assert result.status is Status.OPTIMAL, (name, result.message)
            check_walk(mission, result)
            objectives[name] = result.objective
        objectives["brute_force"] = reference
        assert_same_optimum(objectives, context=f"{mission}")


@pytest.mark.parametrize("chunk", range(3))
def test_exact_stacks_agree_up_to_12(stacks, chunk):
    checked = 0
    for mission in random_missions(9, (8, 12), seed=7 + chunk):
        objectives = {}
        for name, stack in stacks.items():
            if name == "itinerary/bnb-plain" and mission.k > 10:
                continue  # the thesis' plain B&B is kept for the benchmark at this size
            result = stack.solve(mission, Budget(time_limit=120))
            assert result.status is Status.OPTIMAL, (name, result.message)
            check_walk(mission, result)
            objectives[name] = result.objective
        assert_same_optimum(objectives, context=f"k={mission.k}")
        checked += 1
    assert checked == 9


def test_mandatory_start_and_dest_are_trivially_visited(stacks):
    graph = generators.terrain_graph(12, seed=3)
    ids = graph.node_ids
    mission = Mission.create(graph, ids[0], ids[5], [ids[0], ids[5], ids[7]])
    costs = {name: stack.solve(mission).objective for name, stack in stacks.items()}
    plain = Mission.create(graph, ids[0], ids[5], [ids[7]])
    costs["without"] = stacks["itinerary/dp"].solve(plain).objective
    assert_same_optimum(costs)


def test_round_trip_mission(stacks):
    graph = generators.terrain_graph(15, seed=9)
    ids = graph.node_ids
    mission = Mission.create(graph, ids[2], ids[2], [ids[4], ids[9], ids[11]])
    costs = {}
    for name, stack in stacks.items():
        result = stack.solve(mission)
        check_walk(mission, result)
        costs[name] = result.objective
    assert_same_optimum(costs)


def test_unreachable_mandatory_node_is_infeasible_not_a_crash(stacks):
    from maneuver.problems.itinerary.model import Graph

    graph = Graph.from_edges(["a", "b", "c", "d"], [("a", "b", 1.0), ("c", "d", 2.0)])
    mission = Mission.create(graph, "a", "b", ["c"])
    for name, stack in stacks.items():
        result = stack.solve(mission)
        assert result.status is Status.INFEASIBLE, name
        assert "'c'" in result.message
        assert result.objective == math.inf


def test_time_limit_returns_an_incumbent_or_unknown_never_raises(stacks):
    graph = generators.random_connected_graph(300, 0.05, seed=1)
    mission = generators.uniform_instances(graph, 1, 40, seed=2)[0]
    for name, stack in stacks.items():
        result = stack.solve(mission, Budget(time_limit=0.05))
        assert result.status in (Status.FEASIBLE, Status.UNKNOWN, Status.OPTIMAL), name
        if result.status is Status.FEASIBLE:
            check_walk(mission, result)
            assert result.bound is None or result.bound <= result.objective + 1e-9
