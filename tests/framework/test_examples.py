"""The shipped examples are reachable from any folder: listed, located, copied with
their notes and solved by name; a missing file is said before anything else; name
suggestions ignore case."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from maneuver.cli.main import main
from maneuver.examples import copy_examples, find_example, shipped_examples
from maneuver.plugin_host import build_plugin_host
from maneuver.registry import suggest


@pytest.fixture(scope="module")
def host():
    return build_plugin_host()


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_every_problem_with_examples_lists_installed_files(host):
    examples = shipped_examples(host)
    assert "itinerary/crisis-22.json" in examples
    assert "dtnu/cimatti-figure-6-2.json" in examples
    for name, path in examples.items():
        assert path.is_file(), name
        assert not path.name.lower().startswith(("readme", "attribution", "license"))
        assert path.suffix not in (".py", ".pyc")


def test_a_name_without_its_suffix_finds_the_file(host):
    assert find_example("dtnu/cimatti-figure-6-2", host).name == "cimatti-figure-6-2.json"


def test_an_unknown_example_suggests_the_closest(host, capsys):
    assert main(["solve", "--example", "itinerary/crisis"]) == 2
    line = one_line(capsys)
    assert "itinerary/crisis" in line and "did you mean 'itinerary/crisis-22'" in line


def test_solve_example_works_from_any_folder(tmp_path, capsys):
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["solve", "--example", "dtnu/cimatti-figure-6-2", "--json"]) == 0
    finally:
        os.chdir(cwd)
    assert json.loads(capsys.readouterr().out)["status"] == "controllable"


def test_examples_lists_names_and_prints_paths(capsys):
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    assert "itinerary/crisis-22.json" in out and "maneuver solve --example" in out
    assert main(["examples", "itinerary/crisis-22"]) == 0
    assert Path(capsys.readouterr().out.strip()).is_file()


def test_copy_keeps_folders_and_never_overwrites(tmp_path, host, capsys):
    written = copy_examples(["itinerary/crisis-22.json"], tmp_path, host)
    assert written == [tmp_path / "itinerary" / "crisis-22.json"]
    assert json.loads(written[0].read_text())["mandatory"]
    assert main(["examples", "--to", str(tmp_path)]) == 2
    assert "exists" in one_line(capsys)


def test_copy_brings_a_folders_notes_along(tmp_path, host):
    """Third-party data (maps) travels with its source and licence."""
    examples = shipped_examples(host)
    with_notes = [name for name, path in examples.items()
                  if any(p.name.lower().startswith(("readme", "attribution"))
                         for p in path.parent.iterdir())]
    assert with_notes, "the shipped maps carry their attribution"
    written = copy_examples([with_notes[0]], tmp_path, host)
    assert len(written) >= 2
    assert any(p.name.lower().startswith(("readme", "attribution")) for p in written)


def test_a_missing_file_is_said_first(tmp_path, capsys):
    missing = tmp_path / "nothere.json"
    assert main(["solve", str(missing)]) == 2
    assert one_line(capsys) == f"maneuver: error: {missing}: file not found"
    assert main(["solve", str(tmp_path)]) == 2
    assert "not a file" in one_line(capsys)
    assert main(["solve"]) == 2
    assert "--example" in one_line(capsys)


def test_suggestions_ignore_case(capsys):
    assert suggest("itinerary/BNB", ["itinerary/bnb", "itinerary", "dtnu/ts"]) == \
        "itinerary/bnb"
    assert suggest("ITINERARY/bnbx", ["itinerary/bnb", "dtnu/ts"]) == "itinerary/bnb"
    assert main(["solve", "--example", "itinerary/crisis-22", "--stack",
                 "itinerary/BNB"]) == 2
    assert "did you mean 'itinerary/bnb'" in one_line(capsys)


def test_generate_graph_creates_the_output_folder(tmp_path, capsys):
    out = tmp_path / "new" / "deeper" / "g.json"
    assert main(["generate", "itinerary", "graph", "--nodes", "8", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["nodes"]
    blocker = tmp_path / "file"
    blocker.write_text("x")
    capsys.readouterr()
    assert main(["generate", "itinerary", "graph", "--nodes", "8", "-o",
                 str(blocker / "g.json")]) == 2
    assert "is a file" in one_line(capsys)
