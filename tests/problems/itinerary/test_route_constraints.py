"""Route constraints (thesis §7.2, future work 1): excluded nodes, excluded edges and
crossing limits, checked against an independent brute force on small graphs.

The brute force below knows nothing of the routing graph or the flow model: it is a
uniform-cost search over states ``(node, mandatory nodes visited, crossings left per
edge)`` on the edge list as given, skipping excluded nodes and edges itself.  With
non-negative weights the first time it pops a final state is the optimum, and when it
exhausts the state space the mission is infeasible: both verdicts are proofs, so
every stack's answer, positive or negative, is compared with it.
"""

from __future__ import annotations

import heapq
import itertools
import json
import math
import pickle
import subprocess
import sys

import numpy as np
import pytest

from maneuver import Budget
from maneuver.errors import ConfigError, InputError
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.constraints import (
    ROUTE_FEATURES,
    RouteConstraints,
)
from maneuver.problems.itinerary.formats.io import (
    instance_from_dict,
    instance_to_dict,
    mission_from_dict,
    mission_to_dict,
)
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.specs import SolverSpec
from maneuver.stack import load_stack

EXACT_STACKS = ("itinerary/dp", "itinerary/bnb", "itinerary/bnb-plain", "itinerary/astar",
                "itinerary/default", "itinerary/closure_milp", "itinerary/flow")
FLOW_STACKS = ("itinerary/flow",)


def brute_force(graph: Graph, mission: Mission) -> tuple[float, list] | None:
    """``(cost, node-id path)`` of an optimal walk under the mission's constraints, read
    from the raw edge list, or ``None`` when no walk exists (module docstring)."""
    ids = graph.node_ids
    constraints = mission.constraints
    banned_nodes = set(constraints.excluded_nodes)
    banned_edges = set()
    for u, v in constraints.excluded_edges:
        banned_edges.add((u, v))
        if not graph.directed:
            banned_edges.add((v, u))
    edges = []  # (u, v, w, edge number) of every usable edge, as given
    for number, (t, h, w) in enumerate(zip(graph.edge_tails.tolist(),
                                           graph.edge_heads.tolist(),
                                           graph.edge_weights.tolist(), strict=True)):
        u, v = ids[t], ids[h]
        if u in banned_nodes or v in banned_nodes or (u, v) in banned_edges:
            continue
        edges.append((u, v, w, number))
    limit_of = {}
    for u, v, _weight, number in edges:
        limit = constraints.max_crossings
        for a, b, cap in constraints.edge_max_crossings:
            if (a, b) == (u, v) or (not graph.directed and (b, a) == (u, v)):
                limit = cap
        limit_of[number] = 10**6 if limit is None else limit
    out: dict = {}
    for u, v, w, number in edges:
        out.setdefault(u, []).append((v, w, number))
        if not graph.directed:
            out.setdefault(v, []).append((u, w, number))
    numbers = sorted(limit_of)
    slot = {number: i for i, number in enumerate(numbers)}
    wanted = frozenset(mission.mandatory)
    start = (mission.start, frozenset({mission.start}) & wanted,
             tuple(limit_of[n] for n in numbers))
    tie = itertools.count()
    queue = [(0.0, next(tie), start, [mission.start])]
    seen = set()
    while queue:
        cost, _, state, path = heapq.heappop(queue)
        node, visited, left = state
        if node == mission.dest and visited == wanted:
            return cost, path
        if state in seen:
            continue
        seen.add(state)
        for nxt, w, number in out.get(node, []):
            i = slot[number]
            if left[i] <= 0:
                continue
            after = (*left[:i], left[i] - 1, *left[i + 1:])
            heapq.heappush(queue, (cost + w, next(tie),
                                   (nxt, visited | ({nxt} & wanted), after),
                                   [*path, nxt]))
    return None


def respects(graph: Graph, mission: Mission, path: list) -> bool:
    """An independent check of a returned node-id path against the constraints."""
    constraints = mission.constraints
    if any(v in constraints.excluded_nodes for v in path):
        return False
    counts: dict = {}
    for u, v in itertools.pairwise(path):
        key = (u, v) if graph.directed else frozenset((u, v))
        counts[key] = counts.get(key, 0) + 1
    for u, v in constraints.excluded_edges:
        if counts.get((u, v) if graph.directed else frozenset((u, v)), 0):
            return False
    for key, count in counts.items():
        limit = constraints.max_crossings
        for a, b, cap in constraints.edge_max_crossings:
            if key == ((a, b) if graph.directed else frozenset((a, b))):
                limit = cap
        if limit is not None and count > limit:
            return False
    return True


def walk_cost(graph: Graph, path: list) -> float:
    weight = {}
    for t, h, w in zip(graph.edge_tails.tolist(), graph.edge_heads.tolist(),
                       graph.edge_weights.tolist(), strict=True):
        u, v = graph.node_ids[t], graph.node_ids[h]
        weight[(u, v)] = w
        if not graph.directed:
            weight[(v, u)] = w
    return sum(weight[(u, v)] for u, v in itertools.pairwise(path))


def small_missions(directed: bool, count: int, seed: int, *, excluded_nodes: int,
                   excluded_edges: int, max_crossings: int | None) -> list[Mission]:
    graph = generators.random_connected_graph(7, 0.35, seed=seed, directed=directed)
    missions = generators.uniform_instances(graph, count, (1, 3), seed=seed)
    return generators.with_route_constraints(missions, seed, excluded_nodes=excluded_nodes,
                                             excluded_edges=excluded_edges,
                                             max_crossings=max_crossings)


@pytest.fixture(scope="module")
def stacks():
    return {name: load_stack(name) for name in EXACT_STACKS}


@pytest.mark.parametrize("directed", [False, True])
def test_exclusions_every_exact_stack_matches_brute_force(stacks, directed):
    missions = small_missions(directed, 6, 11, excluded_nodes=1, excluded_edges=2,
                              max_crossings=None)
    assert any(m.constraints.excluded_edges for m in missions)
    for mission in missions:
        expected = brute_force(mission.graph, mission)
        assert expected is not None  # the generator keeps exclusions feasible
        for name, stack in stacks.items():
            result = stack.solve(mission, Budget(time_limit=30))
            assert str(result.status) == "optimal", (name, result.message)
            path = result.solution["path"]
            assert respects(mission.graph, mission, path), (name, path)
            assert result.objective == pytest.approx(expected[0]), name
            assert walk_cost(mission.graph, path) == pytest.approx(expected[0]), name


def test_exclusions_change_the_answer():
    """A check that can fail: the excluded shortcut is the unconstrained optimum."""
    graph = Graph.from_edges(None, [("s", "m", 1), ("m", "d", 1), ("s", "x", 3),
                                    ("x", "m", 3), ("m", "y", 4), ("y", "d", 4)])
    free = Mission.create(graph, "s", "d", ["m"])
    banned = Mission.create(graph, "s", "d", ["m"],
                            constraints=RouteConstraints(excluded_edges=(("m", "s"),)))
    stack = load_stack("itinerary/dp")
    assert stack.solve(free).solution["path"] == ["s", "m", "d"]
    result = stack.solve(banned)
    assert result.solution["path"] == ["s", "x", "m", "d"]
    assert result.objective == 7


@pytest.mark.parametrize("directed", [False, True])
@pytest.mark.parametrize("limit", [1, 2])
@pytest.mark.parametrize("name", ["itinerary/flow", "itinerary"])
def test_crossing_limits_match_brute_force(directed, limit, name):
    """The flow model and the default stack (closure first, then the flow model when
    the closure walk breaks a limit) against the brute force."""
    stack = load_stack(name)
    missions = small_missions(directed, 8, 5 + limit, excluded_nodes=0, excluded_edges=1,
                              max_crossings=limit)
    verdicts = set()
    for mission in missions:
        expected = brute_force(mission.graph, mission)
        result = stack.solve(mission, Budget(time_limit=30))
        if expected is None:
            assert str(result.status) == "infeasible", result.solution
            verdicts.add("infeasible")
            continue
        assert str(result.status) == "optimal", result.message
        assert respects(mission.graph, mission, result.solution["path"])
        assert result.objective == pytest.approx(expected[0])
        verdicts.add("optimal")
    assert "optimal" in verdicts


def test_default_stack_certifies_the_closure_walk_or_branches():
    """Both ways of the default stack are taken and each gives the brute-force optimum
    and bound: the closure optimum when its walk respects the limits, the branching on
    the edges it crosses too often otherwise."""
    stack = load_stack("itinerary")
    ways = set()
    for seed in range(3):
        for mission in small_missions(False, 8, 40 + seed, excluded_nodes=0,
                                      excluded_edges=0, max_crossings=1):
            expected = brute_force(mission.graph, mission)
            result = stack.solve(mission, Budget(time_limit=30))
            if expected is None:
                assert str(result.status) == "infeasible"
                continue
            assert result.objective == pytest.approx(expected[0])
            assert result.bound == pytest.approx(expected[0])
            ways.add(result.stats["chosen_solver"].endswith("_then_branching"))
    assert ways == {False, True}


def test_crossing_limit_forces_a_detour_and_an_infeasible_verdict():
    # a mandatory leaf "m" hangs on one edge: it must be crossed twice
    graph = Graph.from_edges(None, [("s", "a", 1), ("a", "m", 1), ("a", "d", 1),
                                    ("s", "b", 2), ("b", "d", 2)])
    once = Mission.create(graph, "s", "d", ["m"],
                          constraints=RouteConstraints(max_crossings=1))
    assert brute_force(graph, once) is None
    for name in ("itinerary", "itinerary/flow"):
        result = load_stack(name).solve(once)
        assert str(result.status) == "infeasible", name
        assert "crossing limits" in result.message
    stack = load_stack("itinerary/flow")
    # the edge s-a may be crossed once only: going out and back needs the b detour
    graph2 = Graph.from_edges(None, [("s", "a", 1), ("a", "m", 1), ("a", "d", 5),
                                     ("s", "d", 1)])
    limited = Mission.create(graph2, "s", "d", ["m"], constraints=RouteConstraints(
        edge_max_crossings=(("a", "s", 1),)))
    free = load_stack("itinerary/dp").solve(Mission.create(graph2, "s", "d", ["m"]))
    assert free.solution["path"] == ["s", "a", "m", "a", "s", "d"]
    answer = stack.solve(limited)
    assert answer.solution["path"] == ["s", "a", "m", "a", "d"]
    assert answer.objective == brute_force(graph2, limited)[0] == 8


def test_every_named_stack_supports_or_refuses_crossing_limits():
    graph = Graph.from_edges(None, [(0, 1, 1), (1, 2, 1), (2, 0, 1), (2, 3, 1)])
    mission = Mission.create(graph, 0, 3, [1], constraints=RouteConstraints(max_crossings=2))
    from maneuver.plugin_host import build_plugin_host
    from maneuver.stack import named_stacks

    host = build_plugin_host()
    checked = 0
    for name in named_stacks(host):
        if not name.startswith("itinerary/"):
            continue
        try:
            stack = load_stack(name, host=host)
        except ConfigError:  # an extra that is not installed
            continue
        checked += 1
        if "max_crossings" in stack.solver_spec.supports:
            result = stack.solve(mission, Budget(time_limit=20))
            assert respects(graph, mission, result.solution["path"])
            assert result.objective == pytest.approx(brute_force(graph, mission)[0])
        else:
            with pytest.raises(ConfigError, match=r"cannot express max_crossings.*flow"):
                stack.solve(mission)
    assert checked >= 10


def test_solvers_declare_only_known_features():
    from maneuver.plugin_host import build_plugin_host

    host = build_plugin_host()
    for entry in host.registry.entries("solver"):
        if entry.spec.applies("itinerary"):
            assert set(entry.spec.supports) <= set(ROUTE_FEATURES), entry.spec.name
    flow = host.registry.get(SolverSpec, "flow", problem="itinerary")
    assert set(flow.supports) == set(ROUTE_FEATURES)


def test_solve_many_refuses_before_any_work():
    graph = Graph.from_edges(None, [(0, 1, 1), (1, 2, 1)])
    ok = Mission.create(graph, 0, 2, [1])
    limited = Mission.create(graph, 0, 2, [1], constraints=RouteConstraints(max_crossings=1))
    solved = []
    stack = load_stack("itinerary/dp")
    with pytest.raises(ConfigError, match="max_crossings"):
        for item in stack.solve_many([ok, limited]):
            solved.append(item)
    assert solved == []


def test_gcn_stacks_respect_exclusions():
    pytest.importorskip("torch")
    missions = small_missions(False, 3, 3, excluded_nodes=2, excluded_edges=1,
                              max_crossings=None)
    for name in ("itinerary/bnb-gcn", "itinerary/flow-gcn", "itinerary/astar-gcn"):
        stack = load_stack(name)
        for mission in missions:
            result = stack.solve(mission, Budget(time_limit=30))
            assert respects(mission.graph, mission, result.solution["path"]), name
            if str(result.status) == "optimal":
                assert result.objective == pytest.approx(brute_force(mission.graph,
                                                                     mission)[0])


def test_flow_gcn_drops_an_incumbent_that_breaks_a_limit():
    pytest.importorskip("torch")
    graph = Graph.from_edges(None, [("s", "a", 1), ("a", "m", 1), ("a", "d", 5),
                                    ("s", "d", 1)])
    mission = Mission.create(graph, "s", "d", ["m"], constraints=RouteConstraints(
        edge_max_crossings=(("s", "a", 1),)))
    result = load_stack("itinerary/flow-gcn").solve(mission)
    assert result.solution["path"] == ["s", "a", "m", "a", "d"]
    assert "incumbent_dropped" in result.stats


# -- files and errors -----------------------------------------------------------------------

def test_instance_and_mission_files_round_trip():
    graph = Graph.from_edges(None, [(0, 1, 1), (1, 2, 1), (2, 3, 1), (3, 0, 1), (1, 3, 2)])
    constraints = RouteConstraints(excluded_nodes=(2,), excluded_edges=((0, 3),),
                                   max_crossings=2, edge_max_crossings=((1, 3, 1),))
    mission = Mission.create(graph, 0, 3, [1], constraints=constraints, name="x")
    data = json.loads(json.dumps(instance_to_dict(mission)))
    assert data["excluded_nodes"] == [2] and data["edge_max_crossings"] == [[1, 3, 1]]
    again = instance_from_dict(data, graph)
    assert again == mission and again.constraints == mission.constraints
    whole = mission_from_dict(json.loads(json.dumps(mission_to_dict(mission))))
    assert whole.constraints == mission.constraints
    assert pickle.loads(pickle.dumps(mission)).routing_graph == mission.routing_graph
    assert Mission.create(graph, 0, 3, [1]) != mission
    assert instance_to_dict(Mission.create(graph, 0, 3, [1])).keys() == {
        "start", "dest", "mandatory"}


def test_routing_graph_keeps_nodes_and_maps_edges():
    graph = generators.terrain_graph(20, seed=2)
    ids = graph.node_ids
    mission = Mission.create(graph, ids[0], ids[1], [ids[2]], constraints=RouteConstraints(
        excluded_nodes=(ids[5],),
        excluded_edges=((ids[int(graph.edge_tails[0])], ids[int(graph.edge_heads[0])]),)))
    routing = mission.routing
    assert routing.graph.node_ids == graph.node_ids
    np.testing.assert_array_equal(routing.graph.positions, graph.positions)
    assert 0 not in routing.edges
    np.testing.assert_array_equal(routing.graph.edge_weights, graph.edge_weights[routing.edges])
    assert routing.graph.neighbours(graph.index[ids[5]]).size == 0
    assert all(ids[5] not in (ids[int(t)], ids[int(h)])
               for t, h in zip(routing.graph.edge_tails, routing.graph.edge_heads,
                               strict=True))


GRAPH = Graph.from_edges(None, [(0, 1, 1), (1, 2, 1), (2, 3, 1), (0, 3, 5)])


@pytest.mark.parametrize(("constraints", "field", "words"), [
    (RouteConstraints(excluded_nodes=(0,)), "excluded_nodes", "cannot be excluded"),
    (RouteConstraints(excluded_nodes=(2,)), "excluded_nodes", "cannot be excluded"),
    (RouteConstraints(excluded_nodes=(9,)), "excluded_nodes", "unknown node"),
    (RouteConstraints(excluded_nodes=(1, 1)), "excluded_nodes", "twice"),
    (RouteConstraints(excluded_nodes=(True,)), "excluded_nodes", "unknown node"),
    (RouteConstraints(excluded_edges=((0, 2),)), "excluded_edges", "no edge"),
    (RouteConstraints(excluded_edges=((0, 1, 2),)), "excluded_edges", "pair"),
    (RouteConstraints(excluded_edges=((0, 1), (1, 0))), "excluded_edges", "twice"),
    (RouteConstraints(max_crossings=0), "max_crossings", r"integer from 1 to 2\*\*53"),
    (RouteConstraints(max_crossings=True), "max_crossings", r"integer from 1 to 2\*\*53"),
    (RouteConstraints(max_crossings=2**53 + 1), "max_crossings", r"from 1 to 2\*\*53"),
    (RouteConstraints(edge_max_crossings=((0, 1, 0),)), "edge_max_crossings", "from 1 to"),
    (RouteConstraints(edge_max_crossings=((0, 1, 1.5),)), "edge_max_crossings", "from 1 to"),
    (RouteConstraints(edge_max_crossings=((0, 1, 10**400),)), "edge_max_crossings",
     r"from 1 to 2\*\*53"),
    (RouteConstraints(excluded_edges=((0, 1),), edge_max_crossings=((1, 0, 2),)),
     "edge_max_crossings", "excluded and limited"),
])
def test_bad_constraints_name_the_field(constraints, field, words):
    with pytest.raises(InputError, match=words) as caught:
        Mission.create(GRAPH, 0, 3, [2], constraints=constraints, source="m.json")
    assert caught.value.field == field
    assert "m.json" in str(caught.value)


def test_directed_excluded_edge_is_the_arc_itself():
    graph = Graph.from_edges(None, [(0, 1, 1), (1, 0, 1), (1, 2, 1)], directed=True)
    Mission.create(graph, 0, 2, [], constraints=RouteConstraints(excluded_edges=((1, 0),)))
    with pytest.raises(InputError, match="no arc"):
        Mission.create(graph, 0, 2, [], constraints=RouteConstraints(
            excluded_edges=((2, 1),)))


@pytest.mark.parametrize(("extra", "field"), [
    ({"excluded_nodes": 3}, "excluded_nodes"),
    ({"excluded_edges": [[0, 1, 2]]}, "excluded_edges"),
    ({"max_crossings": "2"}, "max_crossings"),
    ({"edge_max_crossings": [[0, 1]]}, "edge_max_crossings"),
    ({"excluded_nodes": [[1]]}, "excluded_nodes"),
    ({"excluded_nodes": [0]}, "excluded_nodes"),
])
def test_cli_bad_constraint_is_one_line(tmp_path, extra, field):
    graph_file = tmp_path / "g.json"
    from maneuver.problems.itinerary.formats.io import write_graph

    write_graph(GRAPH, graph_file)
    instance = tmp_path / "i.json"
    instance.write_text(json.dumps({"start": 0, "dest": 3, "mandatory": [2], **extra}))
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "solve",
                           str(graph_file), str(instance)], capture_output=True, text=True,
                          check=False)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0] and "i.json" in lines[0], done.stderr
    assert "Traceback" not in done.stderr


def test_cli_refuses_a_stack_that_cannot_express_limits(tmp_path):
    path = tmp_path / "m.json"
    mission = Mission.create(GRAPH, 0, 3, [2], constraints=RouteConstraints(max_crossings=1))
    path.write_text(json.dumps(mission_to_dict(mission)))
    run = [sys.executable, "-m", "maneuver.cli.main", "solve", str(path)]
    refused = subprocess.run([*run, "--stack", "itinerary/dp"], capture_output=True,
                             text=True, check=False)
    assert refused.returncode == 2
    assert "cannot express max_crossings" in refused.stderr and "flow" in refused.stderr
    assert len(refused.stderr.strip().splitlines()) == 1
    solved = subprocess.run([*run, "--stack", "itinerary/flow", "--json"],
                            capture_output=True, text=True, check=False)
    assert solved.returncode == 0, solved.stderr
    assert json.loads(solved.stdout)["solution"]["path"] == [0, 1, 2, 3]


def test_generator_cli_writes_constrained_feasible_instances(tmp_path):
    graph_file = tmp_path / "g.json"
    base = [sys.executable, "-m", "maneuver.cli.main", "generate", "itinerary"]
    subprocess.run([*base, "graph", "--nodes", "25", "--seed", "3", "-o", str(graph_file)],
                   check=True, capture_output=True)
    out = tmp_path / "inst"
    subprocess.run([*base, "instances", "--graph", str(graph_file), "--method", "uniform",
                    "--count", "4", "--mandatory", "3", "--exclude-nodes", "2",
                    "--exclude-edges", "3", "--max-crossings", "2", "-o", str(out)],
                   check=True, capture_output=True)
    from maneuver.problems.itinerary.formats.io import read_graph, read_instance

    graph = read_graph(graph_file)
    stack = load_stack("itinerary/flow")
    for path in sorted(out.glob("*.json")):
        mission = read_instance(path, graph)
        assert len(mission.constraints.excluded_nodes) == 2
        assert len(mission.constraints.excluded_edges) == 3
        assert mission.constraints.max_crossings == 2
        result = stack.solve(mission, Budget(time_limit=30))
        assert str(result.status) in ("optimal", "infeasible")
        if str(result.status) == "optimal":
            assert respects(graph, mission, result.solution["path"])
    bad = subprocess.run([*base, "instances", "--graph", str(graph_file), "--mandatory", "3",
                          "--max-crossings", "0", "-o", str(tmp_path / "x")],
                         capture_output=True, text=True, check=False)
    assert bad.returncode == 2 and "--max-crossings" in bad.stderr


def test_generated_constraints_are_seeded():
    graph = generators.terrain_graph(30, seed=4)
    missions = generators.uniform_instances(graph, 3, 3, seed=4)
    first = generators.with_route_constraints(missions, 9, excluded_nodes=3, excluded_edges=2)
    second = generators.with_route_constraints(missions, 9, excluded_nodes=3,
                                               excluded_edges=2)
    assert [m.constraints for m in first] == [m.constraints for m in second]
    other = generators.with_route_constraints(missions, 10, excluded_nodes=3,
                                              excluded_edges=2)
    assert [m.constraints for m in first] != [m.constraints for m in other]


def test_brute_force_itself_on_a_hand_instance():
    """The reference must be right: a triangle with a leaf, solved by hand."""
    graph = Graph.from_edges(None, [(0, 1, 1), (1, 2, 1), (0, 2, 3), (2, 3, 1)])
    mission = Mission.create(graph, 0, 0, [3])
    assert brute_force(graph, mission) == (6.0, [0, 1, 2, 3, 2, 1, 0])
    limited = Mission.create(graph, 0, 0, [3], constraints=RouteConstraints(
        edge_max_crossings=((0, 1, 1),)))
    assert brute_force(graph, limited) == (7.0, [0, 1, 2, 3, 2, 0])
    cut = Mission.create(graph, 0, 0, [3], constraints=RouteConstraints(max_crossings=1))
    assert brute_force(graph, cut) is None


def test_agnostic_encoding_marks_excluded_nodes_unreachable():
    """The GCN's inputs on a constrained mission: the routing graph's adjacency has no
    arc at an excluded node and its distance columns mark it unreachable."""
    from maneuver.problems.itinerary.learning import encoding

    graph = generators.terrain_graph(15, seed=1)
    ids = graph.node_ids
    mission = Mission.create(graph, ids[0], ids[1], [ids[2]],
                             constraints=RouteConstraints(excluded_nodes=(ids[7],)))
    mask = np.zeros(graph.n, dtype=bool)
    mask[mission.required_indices] = True
    rows_from = encoding.distance_rows(mission.routing_graph, np.array([0]))
    rows_to = encoding.distance_rows(mission.routing_graph, np.array([1]), to_targets=True)
    features = encoding.agnostic_features_batch(np.array([0]), np.array([1]), mask[None],
                                                rows_from, rows_to)[0]
    excluded = graph.index[ids[7]]
    assert features[excluded, 3] == encoding.UNREACHABLE
    assert features[excluded, 4] == encoding.UNREACHABLE
    free_rows = encoding.distance_rows(graph, np.array([0]))
    assert np.isfinite(free_rows[0, excluded])  # on the given graph it is reachable
    adjacency = mission.routing_graph.adjacency_matrix(weighted=False)
    assert adjacency[[excluded]].nnz == 0


CONSTRAINT_HOSTILE = [None, True, 0, 1, -1, 2.5, "1", [], [0], [1], [1, 2], [[1, 2]],
                      [[1, 2, 1]], [[1, 2, 0]], [[1, 2, True]], [[1, 9]], [[[1], 2]],
                      [{"a": 1}], {"a": 1}, [1, 1], [[1, 2], [2, 1]], 10**30, [2**70]]


def test_hostile_constraint_values_are_a_mission_or_one_input_error():
    """Seeded combinations of hostile values in every constraint key: the reader gives a
    mission or an InputError naming a constraint key, never another exception."""
    import random

    rng = random.Random(5)
    keys = ("excluded_nodes", "excluded_edges", "max_crossings", "edge_max_crossings")
    outcomes = set()
    for _ in range(400):
        data = {"start": 0, "dest": 3, "mandatory": [2],
                **{key: rng.choice(CONSTRAINT_HOSTILE) for key in keys if rng.random() < 0.6}}
        try:
            mission = instance_from_dict(data, GRAPH, "h.json")
        except InputError as error:
            assert error.field in keys, (data, error)
            assert "h.json" in str(error) and "\n" not in str(error)
            outcomes.add("refused")
        else:
            assert set(mission.features()) <= set(ROUTE_FEATURES)
            outcomes.add("accepted")
    assert outcomes == {"refused", "accepted"}


def test_a_routing_graph_gets_terminal_rows_not_an_all_pairs_table():
    """Per-graph work stays per graph: a mission's own routing graph is not worth an
    all-pairs matrix (nor its room in the cache), even without a time limit."""
    from maneuver.problems.itinerary.paths.shortest_paths import cached_shortest_paths
    from maneuver.problems.itinerary.paths.terminal_paths import TerminalPaths

    graph = generators.terrain_graph(60, seed=8)
    ids = graph.node_ids
    mission = Mission.create(graph, ids[0], ids[1], [ids[2], ids[3]],
                             constraints=RouteConstraints(excluded_nodes=(ids[10],)))
    from maneuver.problems.itinerary.paths.prepared import prepare

    prepared = prepare(mission)
    assert isinstance(prepared.paths, TerminalPaths)
    assert cached_shortest_paths(mission.routing_graph) is None
    free = prepare(Mission.create(graph, ids[0], ids[1], [ids[2], ids[3]]))
    assert not isinstance(free.paths, TerminalPaths)  # the shared graph keeps its table
    result = load_stack("itinerary/dp").solve(mission)
    other = load_stack("itinerary/flow").solve(mission, Budget(time_limit=60))
    assert str(result.status) == str(other.status) == "optimal"
    assert result.objective == pytest.approx(other.objective)


def test_default_stack_out_of_time_in_the_flow_model_keeps_the_closure_bound(monkeypatch):
    """When the closure walk breaks a limit and the flow model finds no walk in time,
    the answer is ``unknown`` with the closure optimum as its proven bound."""
    from maneuver.problems.itinerary.components import automatic
    from maneuver.problems.itinerary.components.limit_branching import LimitOutcome
    from maneuver.problems.itinerary.solvers.flow import FlowOutcome

    def out_of_time(*args, **kwargs):
        return FlowOutcome(None, math.inf, False, -math.inf, {"status": "time_limit"})

    monkeypatch.setattr(automatic, "solve_flow_model", out_of_time)
    # the branching hands over to the flow model (as for a limit above two crossings)
    monkeypatch.setattr(automatic, "solve_within_limits", lambda *args, **kwargs:
                        LimitOutcome(None, math.inf, False, -math.inf, unsupported=True))
    # the mandatory leaf "m" hangs on a-m: the closure walk crosses that edge twice
    graph = Graph.from_edges(None, [("s", "a", 1), ("a", "m", 1), ("a", "d", 1),
                                    ("s", "b", 2), ("b", "d", 2)])
    mission = Mission.create(graph, "s", "d", ["m"],
                             constraints=RouteConstraints(edge_max_crossings=(("a", "m", 1),)))
    free = load_stack("itinerary/dp").solve(Mission.create(graph, "s", "d", ["m"]))
    result = load_stack("itinerary").solve(mission)
    assert str(result.status) == "unknown"
    assert result.bound == free.objective
    assert "flow model" in result.message


def test_a_repaired_walk_respects_the_limits_and_costs_what_it_says():
    """The repair of a closure walk that breaks a limit, checked by the independent
    count and the brute force (it is a heuristic: never below the optimum)."""
    from maneuver.problems.itinerary.components.limit_repair import repaired_walk
    from maneuver.problems.itinerary.paths.prepared import prepare
    from maneuver.problems.itinerary.paths.reduction import expand_order
    from maneuver.problems.itinerary.solvers.held_karp import held_karp

    repaired = 0
    for seed in range(6):
        for mission in small_missions(False, 8, 60 + seed, excluded_nodes=0,
                                      excluded_edges=0, max_crossings=1):
            prepared = prepare(mission)
            if prepared.infeasible_reason is not None:
                continue
            order = held_karp(prepared.costs, Budget().start()).order
            walk = expand_order(mission, prepared.paths, order)
            if mission.routing.crossings_within_limits(walk) is None:
                continue
            found = repaired_walk(mission, walk, Budget(time_limit=10).start())
            if found is None:
                continue
            path = [mission.graph.node_ids[i] for i in found[0]]
            assert respects(mission.graph, mission, path)
            assert walk_cost(mission.graph, path) == pytest.approx(found[1])
            assert found[1] >= brute_force(mission.graph, mission)[0] - 1e-9
            repaired += 1
    assert repaired > 0
