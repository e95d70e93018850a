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
    done = bench(out, "--tables", "A", "--per-size", "1",
                 "--stacks", "itinerary/dp,itinerary/bnb,itinerary/astar")
    assert done.returncode == 0, done.stderr
    measured = rows(out / "itinerary.csv")
    assert len(measured) == 5 * 3
    assert {row["status"] for row in measured} == {"optimal"}
    assert "avg visits (thesis B&B + GCN)" in done.stdout
    assert "98.6M" in done.stdout  # the thesis' DP figure printed beside ours
    assert (out / "itinerary-table-a.png").stat().st_size > 1000
    again = bench(out, "--tables", "A", "--per-size", "1", "--resume",
                  "--stacks", "itinerary/dp,itinerary/bnb,itinerary/astar")
    assert again.returncode == 0, again.stderr
    assert rows(out / "itinerary.csv") == measured


def test_table_b_reports_targets(tmp_path):
    out = tmp_path / "bench"
    done = bench(out, "--tables", "B", "--scaling-counts", "12,50", "--scaling-per-size", "1")
    assert done.returncode == 0, done.stderr
    measured = rows(out / "itinerary.csv")
    assert {row["graph"] for row in measured} == {"random-1000", "terrain-200"}
    assert {row["stack"] for row in measured} == {"itinerary/closure_milp", "itinerary/dp"}
    assert "500.00 ms" in done.stdout  # the |M| = 50 target
