"""``maneuver plot RESULT.json GRAPH [INSTANCE]`` (``pictures.plot_cli``): on a result of
crisis-22 solved by ``itinerary/default``, with a mission file, a graph and an instance
file, or the graph alone; the wrong graph, the wrong instance and bad files are one-line
errors naming the file and the node or edge."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

pytest.importorskip("matplotlib", reason="pictures need matplotlib (the plot extra)")

from matplotlib.image import imread

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.graph_formats import write_graph
from maneuver.problems.itinerary.formats.io import write_instance
from maneuver.problems.itinerary.generators import terrain_graph
from maneuver.problems.itinerary.model import Graph
from maneuver.problems.itinerary.pictures import plot_cli
from maneuver.problems.itinerary.pictures.layout import SPRING_NOTE


def run(*argv) -> int:
    parser = argparse.ArgumentParser(prog="maneuver plot")
    plot_cli.add_arguments(parser)
    return plot_cli.run(parser.parse_args([str(a) for a in argv]), None)


@pytest.fixture
def files(crisis, tmp_path):
    """The result JSON as ``maneuver solve --json`` prints it, the graph and the
    instance of crisis-22 in files of their own."""
    mission, result = crisis
    (tmp_path / "result.json").write_text(result.to_json() + "\n", encoding="utf-8")
    write_graph(mission.graph, tmp_path / "graph.json")
    write_instance(mission, tmp_path / "instance.json")
    return tmp_path


def one_line_error(*argv) -> str:
    with pytest.raises(InputError) as error:
        run(*argv)
    text = str(error.value)
    assert "\n" not in text
    return text


def test_a_mission_file_as_the_graph(files, example_file, capsys):
    assert run(files / "result.json", example_file, "--out", files / "p.png",
               "--geojson", files / "p.geojson") == 0
    assert imread(files / "p.png").shape == (800, 800, 4)
    data = json.loads((files / "p.geojson").read_text(encoding="utf-8"))
    assert data["type"] == "FeatureCollection"
    assert f"wrote {files / 'p.png'}" in capsys.readouterr().out


def test_graph_and_instance_files_and_the_graph_alone(files, crisis):
    mission, result = crisis
    assert run(files / "result.json", files / "graph.json", files / "instance.json",
               "--geojson", files / "a.geojson") == 0
    assert run(files / "result.json", files / "graph.json", "--geojson", files / "b.geojson",
               "--out", files / "b.svg", "--size", "600x500") == 0
    a = json.loads((files / "a.geojson").read_text(encoding="utf-8"))
    b = json.loads((files / "b.geojson").read_text(encoding="utf-8"))
    assert a["features"][0]["properties"].pop("name") == mission.name  # from the instance
    assert a == b  # without the instance, the result's path ends and order say the same

    def mandatory(data):
        return {f["properties"]["node_id"] for f in data["features"]
                if f["properties"]["role"] == "mandatory"}

    assert mandatory(b) == set(mission.mandatory)
    assert (files / "b.svg").read_text(encoding="utf-8").count('id="leg-') == \
        len(result.solution["order"]) + 1


def test_the_wrong_graph_is_one_line_naming_the_file_and_node(files):
    other = terrain_graph(15, 3)  # nodes 0..14: crisis-22's path leaves it
    write_graph(other, files / "other.json")
    text = one_line_error(files / "result.json", files / "other.json", "--out", files / "p.png")
    assert "result.json" in text and "solution.path[" in text and "other.json" in text
    assert "is not a node" in text
    assert not (files / "p.png").exists()


def test_a_step_along_a_missing_edge_is_named(files, crisis):
    mission, result = crisis
    path = result.solution["path"]
    graph = mission.graph
    keep = {(graph.node_ids[t], graph.node_ids[h])
            for t, h in zip(graph.edge_tails, graph.edge_heads, strict=True)}
    a, b = path[0], path[1]
    cut = Graph.from_edges(graph.node_ids,
                           [(graph.node_ids[t], graph.node_ids[h], float(w))
                            for t, h, w in zip(graph.edge_tails, graph.edge_heads,
                                               graph.edge_weights, strict=True)
                            if {graph.node_ids[t], graph.node_ids[h]} != {a, b}],
                           positions=graph.positions)
    assert (a, b) in keep or (b, a) in keep
    write_graph(cut, files / "cut.json")
    text = one_line_error(files / "result.json", files / "cut.json", "--out", files / "p.png")
    assert f"no edge {a!r} -> {b!r}" in text and "solution.path[0]" in text


def test_the_same_graph_with_other_weights_is_refused(files, crisis):
    mission, _ = crisis
    graph = mission.graph
    doubled = Graph.from_arrays(graph.node_ids, graph.edge_tails, graph.edge_heads,
                                graph.edge_weights * 2, positions=graph.positions)
    write_graph(doubled, files / "doubled.json")
    text = one_line_error(files / "result.json", files / "doubled.json",
                          "--geojson", files / "p.geojson")
    assert "solution.cost" in text and "doubled.json" in text


def test_an_instance_of_another_mission_is_refused(files, crisis):
    mission, _ = crisis
    other = mission.graph.node_ids[0] if mission.start != mission.graph.node_ids[0] else \
        mission.graph.node_ids[1]
    (files / "wrong.json").write_text(json.dumps(
        {"start": other, "dest": mission.dest, "mandatory": list(mission.mandatory)}))
    text = one_line_error(files / "result.json", files / "graph.json", files / "wrong.json",
                          "--out", files / "p.png")
    assert "solution.path[0]" in text and "wrong.json" in text


def test_bad_result_files_and_missing_outputs(files):
    (files / "bad.json").write_text("{not json")
    assert "bad.json" in one_line_error(files / "bad.json", files / "graph.json",
                                        "--out", files / "p.png")
    assert "missing.json" in one_line_error(files / "missing.json", files / "graph.json",
                                            "--out", files / "p.png")
    assert "--out" in one_line_error(files / "result.json", files / "graph.json")
    assert "unknown picture extension" in one_line_error(
        files / "result.json", files / "graph.json", "--out", files / "p.gif")
    assert "--size" in one_line_error(files / "result.json", files / "graph.json",
                                      "--out", files / "p.png", "--size", "big")
    (files / "none.json").write_text(json.dumps({"status": "infeasible"}))
    assert "INSTANCE" in one_line_error(files / "none.json", files / "graph.json",
                                        "--out", files / "p.png")


def test_an_edge_list_graph_is_laid_out_and_refused_for_geojson(files, crisis, capsys):
    mission, _ = crisis
    graph = mission.graph
    lines = [f"{graph.node_ids[t]} {graph.node_ids[h]} {w:g}"
             for t, h, w in zip(graph.edge_tails, graph.edge_heads, graph.edge_weights,
                                strict=True)]
    (files / "graph.txt").write_text("\n".join(lines) + "\n")
    assert run(files / "result.json", files / "graph.txt", "--out", files / "p.png") == 0
    assert SPRING_NOTE in capsys.readouterr().out
    text = one_line_error(files / "result.json", files / "graph.txt",
                          "--geojson", files / "p.geojson")
    assert "graph.txt" in text and "positions" in text


MAPS = Path(__file__).resolve().parents[4] / ".." / "shared" / "maps"


@pytest.mark.skipif(not (MAPS / "west-oakland.graphml").exists(),
                    reason="../shared/maps/west-oakland.graphml (OSMnx test data) is absent")
def test_an_osmnx_graphml_gives_lon_lat_geojson(tmp_path):
    from maneuver.budget import Budget
    from maneuver.problems.itinerary.formats.io import read_graph
    from maneuver.problems.itinerary.model import Mission
    from maneuver.stack import load_stack

    source = MAPS / "west-oakland.graphml"
    graph = read_graph(source)
    ids = graph.node_ids
    mission = Mission.create(graph, ids[0], ids[10], [ids[5], ids[20], ids[30]])
    result = load_stack("itinerary/default").solve(mission, Budget(time_limit=30))
    assert result.status == "optimal"
    (tmp_path / "result.json").write_text(result.to_json())
    write_instance(mission, tmp_path / "instance.json")
    assert run(tmp_path / "result.json", source, tmp_path / "instance.json",
               "--out", tmp_path / "p.png", "--geojson", tmp_path / "p.geojson") == 0
    data = json.loads((tmp_path / "p.geojson").read_text(encoding="utf-8"))
    line = data["features"][0]
    assert line["properties"]["node_ids"] == result.solution["path"]  # OSM ids kept
    for lon, lat in line["geometry"]["coordinates"]:
        assert -122.4 < lon < -122.2 and 37.7 < lat < 37.9  # West Oakland, [lon, lat]
