"""``maneuver bench itinerary`` on a tiny configuration: CSV, report, PNG, resume."""

from __future__ import annotations

import csv
import subprocess
import sys

from maneuver.testing import needs_extra


def bench(out, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "maneuver.cli.main", "bench", "itinerary", "--out", str(out),
         "--time-limit", "20", *extra], capture_output=True, text=True, timeout=600)


def rows(path):
    with path.open() as handle:
        return list(csv.DictReader(handle))


def test_table_a_writes_csv_report_and_plot_and_resumes(tmp_path):
    needs_extra("matplotlib", "bench")
    out = tmp_path / "bench"
    done = bench(out, "--tables", "A", "--per-size", "1", "--references", "none",
                 "--stacks", "itinerary/dp,itinerary/bnb,itinerary/astar")
    assert done.returncode == 0, done.stderr
    measured = rows(out / "itinerary.csv")
    assert len(measured) == 5 * 3
    assert {row["status"] for row in measured} == {"optimal"}
    assert "avg visits (thesis B&B + GCN)" in done.stdout
    assert "98.6M" in done.stdout  # the thesis' DP figure printed beside ours
    assert (out / "itinerary-table-a.png").stat().st_size > 1000
    again = bench(out, "--tables", "A", "--per-size", "1", "--resume", "--references", "none",
                  "--stacks", "itinerary/dp,itinerary/bnb,itinerary/astar")
    assert again.returncode == 0, again.stderr
    assert rows(out / "itinerary.csv") == measured


def test_table_b_reports_targets(tmp_path):
    out = tmp_path / "bench"
    done = bench(out, "--tables", "B", "--scaling-counts", "12,50", "--scaling-per-size", "1",
                 "--references", "none")
    assert done.returncode == 0, done.stderr
    measured = rows(out / "itinerary.csv")
    assert {row["graph"] for row in measured} == {"random-1000", "terrain-200"}
    assert {row["stack"] for row in measured} == {"itinerary", "itinerary/closure_milp",
                                                 "itinerary/dp"}
    assert "500.00 ms" in done.stdout  # the |M| = 50 target


def test_references_run_beside_the_stacks_and_their_proofs_are_cross_checked(tmp_path):
    needs_extra("ortools", "bench")
    needs_extra("elkai", "bench")
    out = tmp_path / "bench"
    done = bench(out, "--tables", "A", "--per-size", "1", "--references", "cpsat,lkh3",
                 "--stacks", "itinerary/dp")
    # exit 0: every CP-SAT optimum equals Held-Karp's (a disagreement exits 1)
    assert done.returncode == 0, done.stderr
    measured = rows(out / "itinerary.csv")
    by_stack = {stack: [r for r in measured if r["stack"] == stack]
                for stack in ("itinerary/dp", "cpsat", "lkh3")}
    assert all(len(found) == 5 for found in by_stack.values())
    assert {r["status"] for r in by_stack["cpsat"]} == {"optimal"}
    assert {r["status"] for r in by_stack["lkh3"]} == {"feasible"}
    optimum = {r["k"]: float(r["objective"]) for r in by_stack["itinerary/dp"]}
    for row in by_stack["lkh3"]:
        assert float(row["objective"]) >= optimum[row["k"]] - 1e-9
    assert "avg time (reference)" in done.stdout


def test_an_unknown_reference_is_one_line(tmp_path):
    done = bench(tmp_path / "bench", "--tables", "A", "--references", "concorde")
    assert done.returncode == 2
    assert "--references" in done.stderr and "concorde" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1
