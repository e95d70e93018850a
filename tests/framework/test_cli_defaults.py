"""The framework names no problem: ``solve`` without ``--stack`` and ``demo`` without a
problem ask the registered problems (their ``recognizes`` and ``default_stack``)."""

from __future__ import annotations

import json
from pathlib import Path

import maneuver.problems.dtnu.formats.io as dtnu_io
from maneuver.cli.main import main
from maneuver.problems.itinerary.cli import example_mission_path


def one_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


def test_a_dtnu_file_is_solved_by_the_dtnu_default_stack(capsys):
    path = Path(dtnu_io.EXAMPLES) / "cimatti-figure-6-2.json"
    assert main(["solve", str(path), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["status"] == "controllable" and result["solver"] == "rtdc"


def test_a_mission_file_is_solved_by_the_itinerary_default_stack(capsys):
    assert main(["solve", str(example_mission_path()), "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["status"] == "optimal" and result["solver"] == "auto"


def test_a_file_of_no_known_problem_is_one_line(tmp_path, capsys):
    path = tmp_path / "notes.json"
    path.write_text(json.dumps({"hello": 1}))
    assert main(["solve", str(path)]) == 2
    line = one_line(capsys)
    assert str(path) in line and "not a file of any known problem" in line
    assert "dtnu" in line and "itinerary" in line and "--stack" in line


def test_a_mission_missing_a_field_still_names_the_field(tmp_path, capsys):
    data = json.loads(example_mission_path().read_text())
    del data["start"]
    path = tmp_path / "m.json"
    path.write_text(json.dumps(data))
    assert main(["solve", str(path)]) == 2
    assert "start" in one_line(capsys)


def test_demo_without_a_problem_runs_every_problem_demo(capsys):
    assert main(["demo"]) == 0
    assert "status:  optimal" in capsys.readouterr().out
