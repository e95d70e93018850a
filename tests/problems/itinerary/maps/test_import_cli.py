"""``maneuver import``: its ``run`` called directly."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from maneuver.errors import InputError
from maneuver.problems.itinerary.formats.io import read_graph
from maneuver.problems.itinerary.maps import example_map, import_cli, read_map

#: The TNTP networks (academic research only) are not shipped: they lie in the
#: project's shared data folder beside the repository.
SHARED_MAPS = Path(__file__).resolve().parents[4] / ".." / "shared" / "maps"


def need_tntp(name: str) -> Path:
    path = SHARED_MAPS / name
    if not path.is_file():
        pytest.skip(f"{name} (a TNTP network, academic use only, not shipped) is not in "
                    f"{SHARED_MAPS.resolve()}")
    return path


def parse(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="maneuver import")
    import_cli.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_import_graphml_to_json_and_back(tmp_path, capsys):
    src = example_map("west-oakland.graphml")
    out = tmp_path / "oakland.json"
    assert import_cli.run(parse(str(src), str(out)), None) == 0
    line = capsys.readouterr().out.strip()
    assert "\n" not in line
    for fragment in ("47 nodes", "99 directed edges", "weight 'length'",
                     "7 parallel edges dropped", "lon/lat"):
        assert fragment in line
    back = read_map(out)
    original = read_map(src)
    assert back.graph == original.graph and back.geographic and back.weight == "length"
    assert (back.graph.positions == original.graph.positions).all()
    data = json.loads(out.read_text())
    assert data["nodes"][0]["id"] == original.graph.node_ids[0]  # an int, as typed
    assert read_graph(out) == original.graph


def test_import_tntp_keeps_the_zone_centroids(tmp_path, capsys):
    src = need_tntp("Anaheim_net.tntp")
    out = tmp_path / "anaheim.json"
    assert import_cli.run(parse(str(src), str(out), "--weight", "free_flow_time"), None) == 0
    assert "38 no-through zone centroids" in capsys.readouterr().out
    back = read_map(out)
    assert back.no_through == tuple(range(1, 39)) and back.weight == "free_flow_time"
    assert back.graph == read_map(src, weight="free_flow_time").graph


def test_undirected_import(tmp_path, capsys):
    src = example_map("bavaria-extract.graphml")
    out = tmp_path / "bavaria.json"
    import_cli.run(parse(str(src), str(out), "--undirected"), None)
    assert "undirected edges" in capsys.readouterr().out
    assert not read_map(out).graph.directed


def test_directed_and_undirected_exclude_each_other():
    with pytest.raises(SystemExit):
        parse("a.graphml", "b.json", "--directed", "--undirected")
    assert parse("a.graphml", "b.json").directed is None
    assert parse("a.graphml", "b.json", "--directed").directed is True


def test_import_errors_are_input_errors(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        import_cli.run(parse(str(tmp_path / "absent.graphml"), str(tmp_path / "o.json")), None)
    src = tmp_path / "g.json"
    src.write_text('{"nodes": [], "edges": []}')
    with pytest.raises(InputError, match="overwrite"):
        import_cli.run(parse(str(src), str(src)), None)
    with pytest.raises(InputError, match="unknown graph file extension"):
        import_cli.run(parse(str(src), str(tmp_path / "o.osm")), None)
