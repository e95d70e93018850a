"""Route constraints on multi-criteria missions (thesis §7.2, future work 1): excluded
nodes and edges and crossing limits hold in every path PCO, PCMCO and the Pareto
front return, and the front under constraints equals a brute-force enumeration that
applies the constraints itself."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.errors import InputError
from maneuver.problems.itinerary.constraints import RouteConstraints
from maneuver.problems.multicriteria.model import MulticriteriaMission, mission_from_dict
from maneuver.problems.multicriteria.simulator import crossing_probability
from maneuver.problems.multicriteria.terrain import generate_terrain
from maneuver.problems.multicriteria.weather import Weather

STORM = Weather(8, 7, 8)
MAX_STEPS = 9


def _constrained(seed: int, limit: int | None) -> MulticriteriaMission:
    terrain = generate_terrain(8, seed, side=2000)
    graph = terrain.graph
    ids = graph.node_ids
    terminals = {0, 1, 3, 5}
    free = [i for i in range(graph.n) if i not in terminals]
    rng = np.random.default_rng(seed)
    for _ in range(50):
        node = ids[int(rng.choice(free))]
        edge = int(rng.integers(graph.m))
        constraints = RouteConstraints(
            excluded_nodes=(node,),
            excluded_edges=((ids[int(graph.edge_tails[edge])],
                             ids[int(graph.edge_heads[edge])]),),
            max_crossings=limit)
        try:
            instance = MulticriteriaMission.create(terrain, STORM, ids[0], ids[1],
                                                   [ids[3], ids[5]], constraints=constraints)
        except InputError:
            continue
        if _walks(instance):
            return instance
    raise AssertionError("no feasible constrained mission drawn")


def _walks(instance: MulticriteriaMission) -> list[tuple[float, float, tuple]]:
    """Every walk of at most MAX_STEPS edges that obeys the constraints, enumerated on
    the terrain as given (the constraints applied here, not by the package)."""
    terrain, mission = instance.terrain, instance.mission
    constraints = mission.constraints
    p = crossing_probability(terrain, instance.weather)
    graph = terrain.graph
    banned = {frozenset(edge) for edge in constraints.excluded_edges}
    adjacency = {v: [] for v in graph.node_ids}
    for k, (t, h) in enumerate(zip(graph.edge_tails, graph.edge_heads, strict=True)):
        u, v = graph.node_ids[t], graph.node_ids[h]
        if u in constraints.excluded_nodes or v in constraints.excluded_nodes:
            continue
        if frozenset((u, v)) in banned:
            continue
        adjacency[u].append((v, k))
        adjacency[v].append((u, k))
    limit = constraints.max_crossings or MAX_STEPS + 1
    walks = []

    def extend(walk, used, distance, interventions):
        if walk[-1] == mission.dest and set(mission.mandatory) <= set(walk):
            walks.append((distance, interventions, tuple(walk)))
        if len(walk) > MAX_STEPS:
            return
        for nxt, k in adjacency[walk[-1]]:
            if used.get(k, 0) >= limit:
                continue
            extend([*walk, nxt], {**used, k: used.get(k, 0) + 1},
                   distance + graph.edge_weights[k], interventions + 1 - p[k])

    extend([mission.start], {}, 0.0, 0.0)
    return walks


def _front(walks):
    front = []
    for d, q, _ in sorted(walks):
        if not front or q < front[-1][1] - 1e-9:
            if front and abs(front[-1][0] - d) <= 1e-9 * max(1.0, d):
                continue
            front.append((d, q))
    return front


def _obeys(instance, path) -> bool:
    constraints = instance.mission.constraints
    if any(v in constraints.excluded_nodes for v in path):
        return False
    counts = {}
    for u, v in itertools.pairwise(path):
        counts[frozenset((u, v))] = counts.get(frozenset((u, v)), 0) + 1
    if any(counts.get(frozenset(edge), 0) for edge in constraints.excluded_edges):
        return False
    limit = constraints.max_crossings
    return limit is None or max(counts.values(), default=0) <= limit


@pytest.mark.parametrize(("seed", "limit"), [(0, None), (1, 1), (3, 2), (5, 1)])
def test_front_under_constraints_matches_brute_force(mc_host, mc_stack, seed, limit):
    instance = _constrained(seed, limit)
    walks = _walks(instance)
    result = mc_stack("pareto", probabilities="simulator").solve(
        instance, Budget(time_limit=60))
    assert result.status == "optimal"
    points = []
    for point in result.pareto:
        path = point.solution["path"]
        assert _obeys(instance, path), path
        assert len(path) - 1 <= MAX_STEPS
        points.append((point.objectives["distance"],
                       point.objectives["expected_interventions"]))
    assert np.allclose(points, _front(walks), rtol=1e-9, atol=1e-7)
    enumerated = mc_stack("pareto", probabilities="simulator", method="enumerate",
                        max_steps=MAX_STEPS).solve(instance, Budget(time_limit=60))
    assert np.allclose([(p.objectives["distance"], p.objectives["expected_interventions"])
                        for p in enumerated.pareto], _front(walks), rtol=1e-9, atol=1e-7)
    for point in enumerated.pareto:
        assert _obeys(instance, point.solution["path"])


@pytest.mark.parametrize("seed", [1, 3])
def test_pco_and_pcmco_obey_the_constraints(mc_host, mc_stack, seed):
    instance = _constrained(seed, 2)
    walks = _walks(instance)
    shortest = min(d for d, _, _ in walks)
    pco = mc_stack("pco").solve(instance, Budget(time_limit=60))
    assert pco.status == "optimal" and pco.objective == pytest.approx(shortest)
    assert _obeys(instance, pco.solution["path"])
    pcmco = mc_stack("pcmco", probabilities="simulator", probing=True).solve(
        instance, Budget(time_limit=60))
    assert _obeys(instance, pcmco.solution["path"])
    at_shortest = [q for d, q, _ in walks if d <= shortest * (1 + 1e-9) + 1e-7]
    assert pcmco.objectives["distance"] == pytest.approx(shortest)
    assert pcmco.objectives["expected_interventions"] == pytest.approx(min(at_shortest))


def test_an_exclusion_that_cuts_the_destination_off_is_infeasible(mc_host, mc_stack):
    terrain = generate_terrain(12, 0, side=2000)
    graph = terrain.graph
    ids = graph.node_ids
    start, visit = 0, 3
    dest = next(v for v in range(graph.n) if v not in (start, visit)
                and not {start, visit} & set(graph.neighbours(v).tolist()))
    around = tuple(ids[int(v)] for v in graph.neighbours(dest))
    instance = MulticriteriaMission.create(terrain, STORM, ids[start], ids[dest],
                                           [ids[visit]],
                                           constraints=RouteConstraints(excluded_nodes=around))
    assert not _walks(instance)  # the independent verdict
    for solver in ("pco", "pareto"):
        result = mc_stack(solver, **({"probabilities": "simulator"}
                                            if solver == "pareto" else {})).solve(
            instance, Budget(time_limit=30))
        assert result.status == "infeasible", solver


def test_mission_file_constraint_keys(mc_host):
    data = {"terrain": {"generate": {"nodes": 8, "seed": 0, "side": 2000}},
            "weather": {"rain": 8, "fog": 7, "wind": 8}, "start": 0, "dest": 1,
            "mandatory": [3], "max_crossings": 2, "excluded_nodes": [6]}
    instance = mission_from_dict(data, source="m.json")
    assert instance.mission.constraints.max_crossings == 2
    assert instance.mission.features() == ("excluded_nodes", "max_crossings")
    with pytest.raises(InputError) as error:
        mission_from_dict({**data, "excluded_nodes": [0]}, source="m.json")
    assert error.value.field == "excluded_nodes" and "m.json" in str(error.value)
    with pytest.raises(InputError) as error:
        mission_from_dict({**data, "max_crossings": 0}, source="m.json")
    assert error.value.field == "max_crossings"
