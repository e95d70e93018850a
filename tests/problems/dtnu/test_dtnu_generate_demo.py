"""``maneuver generate dtnu`` writes DTNUs of the thesis' generator (§6.2.5) that
``maneuver solve`` reads, and ``maneuver demo dtnu`` solves the shipped example."""

from __future__ import annotations

import json

import pytest

from maneuver.cli.main import main
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.formats.io import read_dtnus
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnus
from maneuver.problems.dtnu.strategies.tree import StrategyNode


def test_the_file_holds_the_generators_dtnus(tmp_path, capsys):
    path = tmp_path / "out" / "random.json"
    assert main(["generate", "dtnu", "--count", "4", "--controllables", "3-5",
                 "--uncontrollables", "0-2", "--disjuncts", "2-3", "--seed", "7",
                 "-o", str(path)]) == 0
    assert "4 DTNUs" in capsys.readouterr().out
    written = read_dtnus(path)
    expected = generate_dtnus(4, seed=7, config=GeneratorConfig(
        controllables=(3, 5), uncontrollables=(0, 2), disjuncts=(2, 3)))
    assert written == expected
    assert all(3 <= len(d.controllables) <= 5 and len(d.uncontrollables) <= 2
               for d in written)
    again = tmp_path / "again.json"
    assert main(["generate", "dtnu", "--count", "4", "--controllables", "3-5",
                 "--uncontrollables", "0-2", "--disjuncts", "2-3", "--seed", "7",
                 "-o", str(again)]) == 0
    assert again.read_text() == path.read_text()


def test_solve_reads_the_generated_file_and_every_strategy_is_valid(tmp_path, capsys):
    path = tmp_path / "small.json"
    assert main(["generate", "dtnu", "--count", "3", "--controllables", "3-4",
                 "--uncontrollables", "1", "--seed", "3", "-o", str(path)]) == 0
    capsys.readouterr()
    assert main(["solve", str(path), "--time-limit", "20", "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 3
    for dtnu, line in zip(read_dtnus(path), lines, strict=True):
        result = json.loads(line)
        assert result["status"] in {"controllable", "not_controllable", "unknown"}
        if result["status"] == "controllable":
            strategy = StrategyNode.from_json_dag(result["solution"]["strategy"])
            assert validate_strategy(dtnu, strategy, samples=100).ok


@pytest.mark.parametrize(("options", "fragments"), [
    (["--count", "0"], ["--count", "at least 1"]),
    (["--controllables", "5-2"], ["--controllables", "LOW <= HIGH"]),
    (["--controllables", "x"], ["--controllables", "LOW-HIGH"]),
    (["--uncontrollables", "-1"], ["--uncontrollables"]),
    (["--disjuncts", "0"], ["--disjuncts"]),
    (["--seed", "-1"], ["--seed"]),
])
def test_a_bad_option_is_one_line_and_nothing_is_written(tmp_path, options, fragments,
                                                          one_line_error):
    path = tmp_path / "never.json"
    assert main(["generate", "dtnu", *options, "-o", str(path)]) == 2
    one_line_error(*fragments)
    assert not path.exists()


def test_the_demo_solves_the_shipped_example(capsys):
    assert main(["demo", "dtnu"]) == 0
    out = capsys.readouterr().out
    assert "cimatti-figure-6-2.json" in out
    assert "cimatti-figure-6-2: controllable" in out
    assert "Schedule" in out
