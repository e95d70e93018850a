"""Numbers no terrain or mission can have: one line naming the field and the value.

A terrain side of ``inf``, ``1e308`` or ``1e-300`` metres used to reach the Delaunay
triangulation and end in a Qhull traceback; an integer of hundreds of digits in
``max_crossings`` or ``weather.rain`` used to end in an ``OverflowError``; and
``"max_crossings": null`` was read as "no limit", which the file format does not say
(the key is left out for that).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from maneuver.errors import ConfigError, InputError, short_int, value_text
from maneuver.problems.multicriteria.model import mission_from_dict
from maneuver.problems.multicriteria.terrain import MAX_SIDE, MIN_SIDE, side_problem

HUGE = 10**400
MISSION = {"terrain": {"generate": {"nodes": 10, "seed": 0, "side": 5000.0}},
           "weather": {"rain": 1.0, "fog": 0.0, "wind": 3.0},
           "start": 1, "dest": 2, "mandatory": [6]}


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("side", [float("inf"), float("nan"), 1e308, 1e-300, 0.5, 0.0,
                                  -3.0, HUGE, True, "6000"])
def test_impossible_sides_are_refused(side) -> None:
    assert side_problem(side) is not None
    mission = {**MISSION, "terrain": {"generate": {"nodes": 10, "seed": 0, "side": side}}}
    with pytest.raises(InputError) as error:
        mission_from_dict(mission, source="m.json")
    assert error.value.field == "terrain.generate.side"
    assert len(str(error.value)) < 200


@pytest.mark.parametrize("side", [MIN_SIDE, 6000, MAX_SIDE])
def test_sides_in_range_build_a_terrain(side) -> None:
    assert side_problem(side) is None
    mission = {**MISSION, "terrain": {"generate": {"nodes": 10, "seed": 0, "side": side}}}
    assert mission_from_dict(mission, source="m.json").terrain.graph.n == 10


@pytest.mark.parametrize("command", [("generate", "multicriteria", "--count", "1"),
                                     ("train", "feasibility")])
@pytest.mark.parametrize("side", ["inf", "1e308", "1e-300"])
def test_the_commands_refuse_impossible_sides_on_one_line(tmp_path: Path, capsys, command,
                                                          side: str) -> None:
    from maneuver.cli.main import main

    code = main([*command, "--side", side, "-o" if command[0] == "generate" else "--out",
                 str(tmp_path / ("out" if command[0] == "generate" else "x.pt"))])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "--side" in lines[0], err


@pytest.mark.parametrize(("key", "value", "field"), [
    ("max_crossings", None, "max_crossings"),
    ("max_crossings", HUGE, "max_crossings"),
    ("max_crossings", 0, "max_crossings"),
    ("weather", {"rain": HUGE, "fog": 0.0, "wind": 3.0}, "weather.rain"),
    ("weather", {"rain": -HUGE, "fog": 0.0, "wind": 3.0}, "weather.rain"),
])
def test_impossible_mission_values_are_refused(key: str, value, field: str) -> None:
    with pytest.raises(InputError) as error:
        mission_from_dict({**MISSION, key: value}, source="m.json")
    assert error.value.field == field
    assert len(str(error.value)) < 250


def test_a_huge_value_in_a_file_is_one_short_line_from_the_cli(tmp_path: Path) -> None:
    path = tmp_path / "m.json"
    path.write_text(json.dumps({**MISSION, "max_crossings": HUGE}))
    done = _cli("solve", str(path))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "field 'max_crossings'" in done.stderr
    assert "(401 digits)" in done.stderr and len(done.stderr) < 300


def test_value_text_shortens_what_cannot_be_shown_whole() -> None:
    assert value_text(12) == "12" and value_text("a") == "'a'"
    assert short_int(HUGE) == "10000000000000000000... (401 digits)"
    assert value_text(HUGE) == short_int(HUGE)
    beyond = 10**5000  # Python refuses to write this int as text
    assert value_text(beyond) == "an integer of about 5001 digits"
    long = value_text("x" * 10_000)
    assert len(long) < 120 and "10002 characters" in long
    assert "(got an integer of about 5001 digits)" in str(ConfigError("bad", value=beyond))
