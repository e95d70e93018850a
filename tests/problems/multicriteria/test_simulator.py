"""The terrain and vehicle simulator (thesis §5.2.1): seeded, checked, consistent."""

from __future__ import annotations

import json

import numpy as np
import pytest

from maneuver.errors import InputError
from maneuver.problems.multicriteria import simulator
from maneuver.problems.multicriteria.simulator import crossing_probability, drive
from maneuver.problems.multicriteria.terrain import (
    COVERS,
    SURFACES,
    Terrain,
    generate_terrain,
    read_terrain,
    terrain_from_node_link,
    terrain_to_node_link,
)
from maneuver.problems.multicriteria.weather import Weather


def _traits(terrain: Terrain) -> list[np.ndarray]:
    return [terrain.distance, terrain.max_slope, terrain.surface, terrain.cover,
            terrain.roughness]


def test_a_generated_terrain_is_reproducible_for_a_seed():
    first, again, other = generate_terrain(40, 7), generate_terrain(40, 7), generate_terrain(40, 8)
    assert first.fingerprint() == again.fingerprint()
    for a, b in zip(_traits(first), _traits(again), strict=True):
        assert np.array_equal(a, b)
    assert first.fingerprint() != other.fingerprint()
    assert not np.array_equal(first.max_slope[:10], other.max_slope[:10])
    assert first.max_slope.min() >= 0 and first.max_slope.max() <= 35
    assert set(first.surface.tolist()) <= set(range(len(SURFACES)))
    assert set(first.cover.tolist()) <= set(range(len(COVERS)))


def test_a_drive_is_reproducible_for_a_seed():
    terrain = generate_terrain(30, 1)
    path = _walk(terrain, 12)
    weather = Weather(6, 7, 8)
    assert drive(terrain, path, weather, 11) == drive(terrain, path, weather, 11)
    outcomes = {tuple(t.success for t in drive(terrain, path, weather, s).traversals)
                for s in range(20)}
    assert len(outcomes) > 1  # the rule is stochastic


def _walk(terrain: Terrain, steps: int) -> list[int]:
    rng = np.random.default_rng(0)
    nodes = [0]
    for _ in range(steps):
        neighbours = terrain.graph.neighbours(nodes[-1])
        nodes.append(int(neighbours[rng.integers(neighbours.size)]))
    return [terrain.graph.node_ids[i] for i in nodes]


def test_failed_edges_are_those_the_per_edge_rule_fails_and_repeats_count():
    terrain = generate_terrain(30, 2)
    a = 0
    b = int(terrain.graph.neighbours(0)[0])
    path = [a, b, a, b, a]  # one edge, four traversals
    weather = Weather(9, 9, 9)
    report = drive(terrain, path, weather, 4)
    k = terrain.edge_index(a, b)
    p = float(crossing_probability(terrain, weather, [k])[0])
    assert len(report.traversals) == 4
    assert all(t.edge == k and t.probability == pytest.approx(p) for t in report.traversals)
    assert [t.success for t in report.traversals] == [t.draw < p for t in report.traversals]
    assert report.failed == [t for t in report.traversals if not t.success]
    assert report.interventions == len(report.failed)
    assert report.distance == pytest.approx(4 * terrain.distance[k])
    draws = np.random.default_rng(4).random(4)
    assert [t.draw for t in report.traversals] == pytest.approx(draws.tolist())


def _one_edge(slope: float, distance: float, surface: str, cover: str,
              roughness: float = 0.5) -> Terrain:
    return terrain_from_node_link({"nodes": [{"id": "a"}, {"id": "b"}], "edges": [
        {"source": "a", "target": "b", "weight": distance, "max_slope": slope,
         "surface": surface, "cover": cover, "roughness": roughness}]}, seed=0)


def test_the_interactions_of_the_rule():
    steep_clay, flat_clay = _one_edge(20, 200, "clay", "sparse"), _one_edge(1, 200, "clay",
                                                                            "sparse")
    dry, wet = Weather(0, 0, 0), Weather(9, 0, 0)
    # mud: rain only hurts where the edge climbs, and not on a paved one
    assert crossing_probability(steep_clay, wet)[0] < 0.1 < crossing_probability(
        steep_clay, dry)[0]
    assert crossing_probability(flat_clay, wet)[0] == pytest.approx(
        crossing_probability(flat_clay, dry)[0])
    paved = _one_edge(20, 200, "paved", "sparse")
    assert crossing_probability(paved, wet)[0] == pytest.approx(
        crossing_probability(paved, dry)[0])
    # fog: long edges only
    foggy = Weather(0, 9, 0)
    long_edge, short_edge = _one_edge(2, 900, "gravel", "forest"), _one_edge(2, 100, "gravel",
                                                                              "forest")
    assert crossing_probability(long_edge, foggy)[0] < 0.01
    assert crossing_probability(short_edge, foggy)[0] == pytest.approx(
        crossing_probability(short_edge, dry)[0])
    # wind: exposed edges far more than sheltered ones
    windy = Weather(0, 0, 10)
    exposed, sheltered = _one_edge(20, 200, "gravel", "open"), _one_edge(20, 200, "gravel",
                                                                          "forest")
    assert crossing_probability(exposed, windy)[0] < crossing_probability(sheltered, windy)[0]
    base = simulator.BASE_HAZARD + simulator.ROUGHNESS_HAZARD * 0.5
    assert crossing_probability(flat_clay, dry)[0] == pytest.approx(np.exp(-base))


def test_a_terrain_file_round_trips_with_every_trait(tmp_path):
    terrain = generate_terrain(25, 3)
    path = tmp_path / "terrain.json"
    path.write_text(json.dumps(terrain_to_node_link(terrain)))
    again = read_terrain(path, seed=99)  # every trait given: the seed draws none
    assert again.fingerprint() == terrain.fingerprint()
    for a, b in zip(_traits(terrain), _traits(again), strict=True):
        assert np.array_equal(a, b)


def test_missing_hidden_traits_are_drawn_from_the_seed():
    data = {"nodes": [{"id": 0}, {"id": 1}, {"id": 2}], "edges": [
        {"source": 0, "target": 1, "weight": 10, "max_slope": 3},
        {"source": 2, "target": 1, "weight": 12, "max_slope": 4.5, "surface": "clay"}]}
    first, again = terrain_from_node_link(data, 5), terrain_from_node_link(data, 5)
    assert np.array_equal(first.roughness, again.roughness)
    assert first.max_slope.tolist() == [3.0, 4.5]
    assert SURFACES[int(first.surface[first.edge_index(1, 2)])] == "clay"


def _file(tmp_path, edges, **top):
    path = tmp_path / "t.json"
    path.write_text(json.dumps({"nodes": [{"id": "a"}, {"id": "b"}, {"id": "c"}],
                                "edges": edges, **top}))
    return path


@pytest.mark.parametrize(("edges", "top", "expected"), [
    ([{"source": "a", "target": "b", "weight": 5}], {},
     r"field 'edges\[0\]\.max_slope': missing field"),
    ([{"source": "a", "target": "b", "weight": 5, "max_slope": 95}], {},
     r"field 'edges\[0\]\.max_slope': expected a number of degrees .* \(got 95\)"),
    ([{"source": "a", "target": "b", "weight": 5, "max_slope": "steep"}], {},
     r"edges\[0\]\.max_slope.*'steep'"),
    ([{"source": "a", "target": "b", "weight": 5, "max_slope": 1, "surface": "ice"}], {},
     r"edges\[0\]\.surface': expected one of paved, gravel, dirt, clay \(got 'ice'\)"),
    ([{"source": "a", "target": "b", "weight": 5, "max_slope": 1, "cover": 2}], {},
     r"edges\[0\]\.cover'"),
    ([{"source": "a", "target": "b", "weight": 5, "max_slope": 1, "roughness": 1.5}], {},
     r"edges\[0\]\.roughness': expected a number from 0 to 1"),
    ([{"source": "a", "target": "b", "weight": 5, "max_slope": 1},
      {"source": "b", "target": "a", "weight": 6, "max_slope": 1}], {},
     r"edges\[1\]': a terrain holds one edge per pair"),
    ([{"source": "a", "target": "b", "weight": 5, "max_slope": 1}], {"directed": True},
     r"field 'directed': a terrain graph must be undirected"),
    ([{"source": "a", "target": "a", "weight": 5, "max_slope": 1}], {},
     r"edges\[0\]': a terrain edge cannot be a self loop"),
    ([{"source": "a", "target": "z", "weight": 5, "max_slope": 1}], {},
     r"edges\[0\]\.target': edge names an unknown node"),
])
def test_a_graph_lacking_features_gets_one_clear_line(tmp_path, edges, top, expected):
    path = _file(tmp_path, edges, **top)
    with pytest.raises(InputError, match=expected) as caught:
        read_terrain(path, seed=0)
    assert str(path) in str(caught.value) and "\n" not in str(caught.value)


def test_other_graph_formats_and_bad_json_are_refused(tmp_path):
    edge_list = tmp_path / "t.edgelist"
    edge_list.write_text("a b 1\n")
    with pytest.raises(InputError, match="node-link JSON"):
        read_terrain(edge_list, seed=0)
    broken = tmp_path / "broken.json"
    broken.write_text('{"nodes": [], "nodes": []}')
    with pytest.raises(InputError, match="duplicate key"):
        read_terrain(broken, seed=0)


def test_a_path_must_follow_edges_of_known_nodes():
    terrain = _one_edge(1, 10, "dirt", "open")
    with pytest.raises(InputError, match=r"field 'path\[1\]': unknown node.*'x'"):
        drive(terrain, ["a", "x"], Weather(0, 0, 0), 0)
    with pytest.raises(InputError, match=r"field 'path\[2\]': no edge between 'b' and 'b'"):
        drive(terrain, ["a", "b", "b"], Weather(0, 0, 0), 0)
    assert drive(terrain, ["a"], Weather(0, 0, 0), 0).traversals == ()
