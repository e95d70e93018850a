"""``maneuver solve`` on DTNU files and ``maneuver perroquet``, through a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

from maneuver.problems.dtnu.execution.controller import execute
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.formats.io import read_dtnus
from maneuver.problems.dtnu.scenarios.perroquet import perroquet
from maneuver.problems.dtnu.strategies.tree import StrategyNode

EXAMPLE = Path(__file__).resolve().parents[3] / "problems/dtnu/examples/cimatti-figure-6-2.json"


def run(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", *args],
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "MANEUVER_DISABLE_PLUGIN_AUTOLOAD": "1"})


def one_line_error(done, *fragments: str) -> None:
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("maneuver: error: "), done.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def test_every_dtnu_of_a_file_gets_one_json_line(tmp_path):
    source = read_dtnus(EXAMPLE)[0]
    from maneuver.problems.dtnu.formats.io import write_dtnus

    both = tmp_path / "two.json"
    write_dtnus([source, source], both)
    done = run("solve", str(both), "--stack", "dtnu/ts", "--time-limit", "20", "--json")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 2
    for line in lines:
        result = json.loads(line)
        assert result["status"] == "controllable"
        strategy = StrategyNode.from_json_dag(result["solution"]["strategy"])
        assert validate_strategy(source, strategy, samples=50).ok
        assert result["stats"]["validated_realizations"] > 0


def test_text_output_prints_the_strategy():
    done = run("solve", str(EXAMPLE), "--stack", "dtnu")
    assert done.returncode == 0, done.stderr
    first = done.stdout.splitlines()[0]
    assert first.endswith(": controllable"), first  # not "not_controllable"
    assert "Wait" in done.stdout


def test_perroquet_finds_a1_at_15_as_in_listing_6_1():
    done = run("perroquet", "--pairs", "3", "--delta", "10", "--delta1", "25", "--delta2", "65",
               "--dmax", "40", "--hmax", "40")
    assert done.returncode == 0, done.stderr
    assert "Schedule [0] at current time t = 15.00" in done.stdout


def test_perroquet_json_is_one_line_and_its_strategy_executes():
    done = run("perroquet", "--pairs", "4", "--json")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert len(lines) == 1
    result = json.loads(lines[0])
    assert result["status"] == "controllable"
    dtnu = perroquet(4, 10, 25, 65, 40, 40)
    strategy = StrategyNode.from_json_dag(result["solution"]["strategy"])
    for duration in (10, 25, 40):
        execution = execute(dtnu, strategy, {u: duration for u in dtnu.uncontrollables})
        assert not execution.violations, execution.violations
    assert validate_strategy(dtnu, strategy, samples=50).ok


def test_bad_perroquet_parameters_are_one_line():
    one_line_error(run("perroquet", "--pairs", "0"), "pairs")
    one_line_error(run("perroquet", "--delta1", "5"), "delta1")


def test_bad_dtnu_file_names_the_dtnu_and_constraint(tmp_path):
    data = json.loads(EXAMPLE.read_text())
    data["constraints"][0]["disjuncts"][0]["lower"] = 9
    data["constraints"][0]["disjuncts"][0]["upper"] = 1
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    one_line_error(run("solve", str(path), "--stack", "dtnu/ts"), str(path), "constraint")


def test_thesis_benchmark_file_solves_line_by_line(tmp_path):
    from maneuver.problems.dtnu.experiments.benchmark_data import (
        benchmark_file,
        find_benchmark_directory,
    )

    # --data's lookup without --data: $MANEUVER_DATA, else ../shared/benchmarks/dtnu-thesis
    # relative to the repository root; skipped only when neither is there (a wrong
    # $MANEUVER_DATA or a missing file fails)
    folder = find_benchmark_directory()
    if folder is None:  # the benchmarks are beside the repository, not part of it
        import pytest

        pytest.skip("thesis benchmarks not found (set MANEUVER_DATA to their data root)")
    text = benchmark_file("B1", folder).read_text()
    first = text.split("Set of controllables")[1:3]
    sample = tmp_path / "two.txt"
    sample.write_text("".join("Set of controllables" + part for part in first))
    done = run("solve", str(sample), "--stack", "dtnu/ts", "--time-limit", "10", "--json")
    assert done.returncode == 0, done.stderr
    statuses = [json.loads(line)["status"] for line in done.stdout.strip().splitlines()]
    assert len(statuses) == 2
    assert set(statuses) <= {"controllable", "not_controllable", "unknown"}
