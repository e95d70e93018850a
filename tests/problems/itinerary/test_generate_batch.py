"""``maneuver generate itinerary instances`` over several graphs, through the executor."""

from __future__ import annotations

from pathlib import Path

import pytest

from maneuver.cli.main import main
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.formats.io import write_graph


def files_of(folder: Path) -> dict[str, str]:
    return {path.name: path.read_text() for path in sorted(folder.glob("*.json"))}


@pytest.fixture
def graphs(tmp_path):
    paths = []
    for seed in (1, 2, 3):
        path = tmp_path / f"terrain-{seed}.json"
        write_graph(generators.terrain_graph(18, seed=seed), path)
        paths.append(path)
    return paths


def test_several_graphs_give_the_files_each_gives_alone(tmp_path, graphs, capsys):
    batch = tmp_path / "batch"
    assert main(["generate", "itinerary", "instances", "--graph", *map(str, graphs),
                 "--mandatory", "4", "--gamma", "1", "--seed", "5", "-o", str(batch),
                 "--executor", "local", "--workers", "2"]) == 0
    for graph in graphs:
        alone = tmp_path / f"alone-{graph.stem}"
        assert main(["generate", "itinerary", "instances", "--graph", str(graph),
                     "--mandatory", "4", "--gamma", "1", "--seed", "5", "-o",
                     str(alone)]) == 0
        together = files_of(batch / graph.stem)
        assert together and together == files_of(alone)
    printed = capsys.readouterr().out
    assert printed.count("wrote ") == 3 + len(graphs)


def test_two_graphs_with_one_name_are_refused_before_any_work(tmp_path, graphs, capsys):
    other = tmp_path / "elsewhere"
    other.mkdir()
    twin = other / graphs[0].name
    twin.write_text(graphs[0].read_text())
    out = tmp_path / "out"
    code = main(["generate", "itinerary", "instances", "--graph", str(graphs[0]), str(twin),
                 "--mandatory", "3", "-o", str(out)])
    assert code == 2
    assert "share a name" in capsys.readouterr().err
    assert not out.exists()


def test_an_unknown_executor_is_one_line(tmp_path, graphs, capsys):
    code = main(["generate", "itinerary", "instances", "--graph", str(graphs[0]),
                 "--mandatory", "3", "-o", str(tmp_path / "o"), "--executor", "dusk"])
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "did you mean 'dask'" in err[0]
