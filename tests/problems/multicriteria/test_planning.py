"""Multi-criteria planning (thesis §5.2.3): PCO, PCMCO and the Pareto front against a
brute-force enumeration of walks on small terrains, bad mission files, stacks without a
model, and ``maneuver solve`` end to end."""

from __future__ import annotations

import itertools
import json
import math

import numpy as np
import pytest

from maneuver.budget import Budget
from maneuver.config import parse_stack_text
from maneuver.errors import ConfigError, InputError, ModelError
from maneuver.problems.multicriteria.cli import recognizes
from maneuver.problems.multicriteria.model import (
    MulticriteriaMission,
    mission_from_dict,
    read_multicriteria_mission,
)
from maneuver.problems.multicriteria.simulator import crossing_probability
from maneuver.problems.multicriteria.terrain import generate_terrain
from maneuver.problems.multicriteria.weather import Weather
from maneuver.stack import Stack

STORM = Weather(8, 7, 8)
MAX_STEPS = 9


def _mission(seed: int, nodes: int = 8) -> MulticriteriaMission:
    terrain = generate_terrain(nodes, seed, side=2000)
    ids = terrain.graph.node_ids
    return MulticriteriaMission.create(terrain, STORM, ids[0], ids[1], [ids[3], ids[5]])


def _brute_force(instance: MulticriteriaMission, max_steps: int
                 ) -> list[tuple[float, float, tuple]]:
    """Every walk start -> dest of at most ``max_steps`` edges through the mandatory
    nodes, with (distance, expected interventions), written independently of the
    package (node ids, the simulator's probabilities)."""
    terrain, mission = instance.terrain, instance.mission
    p = crossing_probability(terrain, instance.weather)
    graph = terrain.graph
    adjacency = {v: [] for v in graph.node_ids}
    for k, (t, h) in enumerate(zip(graph.edge_tails, graph.edge_heads, strict=True)):
        u, v = graph.node_ids[t], graph.node_ids[h]
        adjacency[u].append((v, k))
        adjacency[v].append((u, k))
    walks = []

    def extend(walk, distance, interventions):
        if walk[-1] == mission.dest and set(mission.mandatory) <= set(walk):
            walks.append((distance, interventions, tuple(walk)))
        if len(walk) > max_steps:
            return
        for nxt, k in adjacency[walk[-1]]:
            extend([*walk, nxt], distance + graph.edge_weights[k], interventions + 1 - p[k])

    extend([mission.start], 0.0, 0.0)
    return walks


def _front(points):
    """Non-dominated (distance, interventions) vectors, shortest first."""
    front = []
    for d, q, *_ in sorted(points):
        if not front or q < front[-1][1] - 1e-9:
            if front and math.isclose(front[-1][0], d, rel_tol=1e-12):
                continue
            front.append((d, q))
    return front


def _dominated(point, walks) -> bool:
    d, q = point
    return any(wd <= d + 1e-6 and wq <= q + 1e-9 and (wd < d - 1e-6 or wq < q - 1e-9)
               for wd, wq, _ in walks)


def _check_walk(instance, solution):
    """A solution's path is a walk of the terrain through every mandatory node, and its
    criteria are the path's (repeated traversals counted)."""
    terrain, mission = instance.terrain, instance.mission
    path = solution["path"]
    assert path[0] == mission.start and path[-1] == mission.dest
    assert set(mission.mandatory) <= set(path)
    index = terrain.graph.index
    edges = [terrain.edge_index(index[u], index[v]) for u, v in itertools.pairwise(path)]
    p = crossing_probability(terrain, instance.weather)
    assert solution["distance"] == pytest.approx(terrain.distance[edges].sum())
    assert solution["expected_interventions"] == pytest.approx((1 - p[edges]).sum())
    return len(path) - 1


@pytest.mark.parametrize("seed", [0, 1, 3, 5])  # seed 0: a front of 5 points
def test_the_front_matches_brute_force_and_has_no_dominated_point(mc_host, mc_stack, seed):
    instance = _mission(seed)
    result = mc_stack("pareto", probabilities="simulator").solve(
        instance, Budget(time_limit=60))
    assert result.status == "optimal"
    walks = _brute_force(instance, MAX_STEPS)
    points = []
    for point in result.pareto:
        steps = _check_walk(instance, point.solution)
        assert steps <= MAX_STEPS  # so the enumeration holds every front walk
        points.append((point.objectives["distance"],
                       point.objectives["expected_interventions"]))
    for point in points:
        assert not _dominated(point, walks), point
    for a, b in itertools.permutations(points, 2):
        assert not (a[0] <= b[0] and a[1] <= b[1]), (a, b)
    expected = _front(walks)
    assert len(points) == len(expected)
    assert np.allclose(points, expected, rtol=1e-9, atol=1e-7)
    chosen = (result.objectives["distance"], result.objectives["expected_interventions"])
    assert chosen in points


@pytest.mark.parametrize("seed", [0, 1, 3, 5])  # seed 0: a front of 5 points
def test_pco_is_shortest_and_pcmco_is_pareto_optimal_on_the_front(mc_host, mc_stack, seed):
    instance = _mission(seed)
    walks = _brute_force(instance, MAX_STEPS)
    shortest = min(d for d, _, _ in walks)
    pco = mc_stack("pco").solve(instance, Budget(time_limit=60))
    assert pco.status == "optimal" and pco.objective == pytest.approx(shortest)
    _check_walk(instance, pco.solution)
    pcmco = mc_stack("pcmco", probabilities="simulator").solve(
        instance, Budget(time_limit=60))
    assert pcmco.status == "optimal"
    _check_walk(instance, pcmco.solution)
    point = (pcmco.objectives["distance"], pcmco.objectives["expected_interventions"])
    assert not _dominated(point, walks)
    assert point[0] == pytest.approx(shortest)
    assert point[1] <= pco.objectives["expected_interventions"] + 1e-9
    front = mc_stack("pareto", probabilities="simulator", choose="distance").solve(
        instance, Budget(time_limit=60))
    first = front.pareto[0].objectives
    assert point == pytest.approx((first["distance"], first["expected_interventions"]))
    assert front.objectives == pytest.approx(first)


@pytest.mark.parametrize("seed", [0, 3])
def test_pcmco_with_a_distance_slack_is_pareto_optimal_within_the_slack(mc_host, mc_stack, seed):
    instance = _mission(seed)
    walks = _brute_force(instance, MAX_STEPS)
    shortest = min(d for d, _, _ in walks)
    result = mc_stack("pcmco", probabilities="simulator", distance_slack=0.5).solve(
        instance, Budget(time_limit=60))
    _check_walk(instance, result.solution)
    point = (result.objectives["distance"], result.objectives["expected_interventions"])
    assert not _dominated(point, walks)
    assert point[0] <= 1.5 * shortest + 1e-6
    within = [q for d, q, _ in walks if d <= 1.5 * shortest]
    assert point[1] == pytest.approx(min(within))


def test_weighted_sum_and_enumeration_find_points_of_the_front(mc_host, mc_stack):
    instance = _mission(0)
    front = mc_stack("pareto", probabilities="simulator").solve(
        instance, Budget(time_limit=60))
    vectors = [(p.objectives["distance"], p.objectives["expected_interventions"])
               for p in front.pareto]
    weighted = mc_stack("pareto", probabilities="simulator", method="weighted_sum",
                      weights=9).solve(instance, Budget(time_limit=60))
    for point in weighted.pareto:
        vector = (point.objectives["distance"], point.objectives["expected_interventions"])
        assert any(np.allclose(vector, v, rtol=1e-9, atol=1e-7) for v in vectors), vector
    enumerated = mc_stack("pareto", probabilities="simulator", method="enumerate",
                        max_steps=MAX_STEPS).solve(instance, Budget(time_limit=60))
    assert enumerated.status == "feasible"  # bounded: it proves nothing beyond max_steps
    assert np.allclose([(p.objectives["distance"], p.objectives["expected_interventions"])
                        for p in enumerated.pareto], vectors, rtol=1e-9, atol=1e-7)


def test_the_front_on_a_larger_terrain_is_non_dominated_and_knee_is_on_it(mc_host, mc_stack):
    terrain = generate_terrain(25, 4, side=3000)
    ids = terrain.graph.node_ids
    instance = MulticriteriaMission.create(terrain, STORM, ids[0], ids[7], [ids[12], ids[20]])
    result = mc_stack("pareto", probabilities="simulator").solve(
        instance, Budget(time_limit=120))
    points = [(p.objectives["distance"], p.objectives["expected_interventions"])
              for p in result.pareto]
    assert points == sorted(points) and len(points) >= 2
    for a, b in itertools.pairwise(points):
        assert a[0] < b[0] and a[1] > b[1]  # strictly shorter means strictly riskier
    for point in result.pareto:
        _check_walk(instance, point.solution)
    assert result.stats["chosen_index"] in range(len(points))
    assert result.objectives == pytest.approx(
        result.pareto[result.stats["chosen_index"]].objectives)


GOOD = {"terrain": {"generate": {"nodes": 7, "seed": 0, "side": 2000}},
        "weather": {"rain": 1, "fog": 2, "wind": 3}, "start": 0, "dest": 1,
        "mandatory": [3]}


@pytest.mark.parametrize(("change", "field"), [
    ({"weather": {"rain": 11, "fog": 0, "wind": 0}}, "weather.rain"),
    ({"weather": {"rain": 1, "fog": 0}}, "weather.wind"),
    ({"terrain": {"generate": {"nodes": 2}}}, "terrain.generate.nodes"),
    ({"terrain": {"generate": {"nodes": 7, "side": -1}}}, "terrain.generate.side"),
    ({"terrain": 5}, "terrain"),
    ({"start": 99}, "start"),
    ({"mandatory": [0, 99]}, "mandatory"),
    ({"seed": -1}, "seed"),
    ({"weathr": {}}, "weathr"),
])
def test_bad_missions_are_refused_naming_the_field(change, field):
    with pytest.raises(InputError) as error:
        mission_from_dict({**GOOD, **change}, source="mission.json")
    assert error.value.field == field
    assert "mission.json" in str(error.value) and "\n" not in str(error.value)


def test_a_terrain_file_lacking_slopes_is_refused(tmp_path):
    terrain = {"directed": False, "nodes": [{"id": 0}, {"id": 1}],
               "edges": [{"source": 0, "target": 1, "weight": 5.0}]}
    (tmp_path / "t.json").write_text(json.dumps(terrain))
    (tmp_path / "m.json").write_text(json.dumps({**GOOD, "terrain": "t.json",
                                                 "mandatory": []}))
    with pytest.raises(InputError, match=r"edges\[0\]\.max_slope"):
        read_multicriteria_mission(tmp_path / "m.json")


def test_a_stack_that_needs_the_model_and_names_none_is_refused(mc_host, mc_stack):
    for solver in ("pcmco", "pareto"):
        with pytest.raises(ConfigError, match="maneuver train feasibility"):
            mc_stack(solver)
    mc_stack("pcmco", probabilities="simulator")  # the documented alternative


def test_a_missing_checkpoint_says_how_to_train_one(mc_host, tmp_path, monkeypatch):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    monkeypatch.chdir(tmp_path)
    text = ('problem = "multicriteria"\n[solver]\nname = "pcmco"\n[model]\n'
            'name = "feasibility_mlp"\ncheckpoint = "feasibility.pt"\n')
    with pytest.raises(ModelError, match=r"maneuver train feasibility --out feasibility\.pt"):
        Stack(parse_stack_text(text, "s.toml"), mc_host)


@pytest.mark.parametrize("name", ["multicriteria/pcmco", "multicriteria/pareto"])
def test_the_shipped_model_serves_the_stacks_from_any_directory(mc_host, tmp_path,
                                                                monkeypatch, name):
    """A fresh install plans with the MLP inside the package, and the MLP has learned
    the simulator's rule: fine weather crosses more edges than a storm."""
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    monkeypatch.chdir(tmp_path)
    from maneuver.problems.multicriteria.criteria import model_probabilities
    from maneuver.stack import resolve_stack

    stack = Stack(resolve_stack(name, mc_host), mc_host)
    model = stack.components.model
    assert model.architecture == "mlp-feasibility"
    terrain = generate_terrain(30, 2, side=3000)
    ids = terrain.graph.node_ids
    fine = MulticriteriaMission.create(terrain, Weather(0, 0, 0), ids[0], ids[1])
    storm = MulticriteriaMission.create(terrain, Weather(9, 9, 9), ids[0], ids[1])
    assert model_probabilities(fine, model).mean() > model_probabilities(storm, model).mean()
    truth = crossing_probability(terrain, STORM)
    guess = model_probabilities(MulticriteriaMission.create(terrain, STORM, ids[0], ids[1]),
                                model)
    assert np.corrcoef(truth, guess)[0, 1] > 0.5
    instance = _mission(0)
    result = stack.solve(instance, Budget(time_limit=60))
    assert result.status == "optimal"
    path = result.solution["path"]
    assert path[0] == instance.mission.start and path[-1] == instance.mission.dest
    assert set(instance.mission.mandatory) <= set(path)
    index = instance.terrain.graph.index
    edges = [instance.terrain.edge_index(index[u], index[v])
             for u, v in itertools.pairwise(path)]
    assert result.solution["distance"] == pytest.approx(instance.terrain.distance[edges].sum())


def test_maneuver_solve_pareto_end_to_end_with_a_tiny_model(run_cli, tmp_path, monkeypatch,
                                                            capsys):
    pytest.importorskip("torch", reason="needs the 'learn' extra")
    from maneuver.problems.multicriteria.learning.dataset import (
        generate_dataset,
        load_dataset,
    )
    from maneuver.problems.multicriteria.learning.training import (
        TrainingOptions,
        train_feasibility,
    )

    generate_dataset(generate_terrain(30, 0), tmp_path / "data", batches=4,
                     missions_per_batch=10, seed=0, progress=False)
    train_feasibility(load_dataset(tmp_path / "data"),
                      TrainingOptions(max_epochs=2, hidden=(8, 8, 4), batch_size=64),
                      checkpoint_path=tmp_path / "feasibility.pt", progress=False)
    mission = {**GOOD, "terrain": {"generate": {"nodes": 12, "seed": 3, "side": 3000}},
               "weather": {"rain": 8, "fog": 7, "wind": 8}, "mandatory": [4, 9]}
    (tmp_path / "mission.json").write_text(json.dumps(mission))
    assert recognizes(tmp_path / "mission.json")
    monkeypatch.chdir(tmp_path)
    assert run_cli(["solve", "mission.json", "--stack", "multicriteria/pareto",
                    "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["status"] == "optimal" and result["stats"]["probabilities"] == "model"
    assert set(result["objectives"]) == {"distance", "expected_interventions"}
    assert result["pareto"] and all(p["solution"]["path"][0] == 0 for p in result["pareto"])
    assert run_cli(["solve", "mission.json"]) == 0  # recognized: the default stack, PCO
    assert "solver:  pco" in capsys.readouterr().out


def test_a_bad_mission_file_is_one_line_and_exit_2(run_cli, tmp_path, capsys):
    (tmp_path / "m.json").write_text(json.dumps({**GOOD, "weather": {"rain": 1, "fog": 1,
                                                                     "wind": "x"}}))
    assert run_cli(["solve", str(tmp_path / "m.json"), "--stack", "multicriteria/pco"]) == 2
    err = capsys.readouterr().err.strip()
    assert "weather.wind" in err and len(err.splitlines()) == 1


def test_an_unreachable_destination_is_infeasible_for_every_solver(mc_host, mc_stack):
    terrain = {"directed": False, "nodes": [{"id": i} for i in range(4)],
               "edges": [{"source": 0, "target": 1, "weight": 5.0, "max_slope": 3},
                         {"source": 2, "target": 3, "weight": 5.0, "max_slope": 3}]}
    instance = mission_from_dict({**GOOD, "terrain": terrain, "dest": 3, "mandatory": []})
    for solver in ("pco", "pcmco", "pareto"):
        options = {} if solver == "pco" else {"probabilities": "simulator"}
        result = mc_stack(solver, **options).solve(instance, Budget(time_limit=10))
        assert result.status == "infeasible" and result.objectives is None
