"""``maneuver bench itinerary``: bad options refused up front, what was written said,
targets marked met or missed, thesis times with units, damaged CSVs on ``--resume``."""

from __future__ import annotations

import io

import pytest

from maneuver.cli.main import main
from maneuver.problems.itinerary.experiments import bench

TINY = ("--tables", "A", "--per-size", "1", "--time-limit", "0.2", "--stacks", "itinerary/dp")


@pytest.mark.parametrize(("option", "value"), [
    ("--time-limit", "-1"), ("--time-limit", "0"), ("--time-limit", "inf"),
    ("--workers", "0"), ("--workers", "-2"), ("--per-size", "0"), ("--per-size", "-1"),
    ("--scaling-per-size", "0"), ("--tables", "C"), ("--tables", "AC"),
    ("--scaling-counts", "0,50"), ("--scaling-counts", "x"), ("--stacks", "itinerary/nope"),
    ("--stacks", "dtnu/ts"), ("--stacks", ","), ("--seed", "-1"),
])
def test_bad_option_is_one_line_exit_2_and_writes_nothing(tmp_path, one_line_error, option,
                                                          value):
    out = tmp_path / "out"
    tables = "AB" if option in ("--scaling-counts", "--scaling-per-size") else "A"
    argv = ["bench", "itinerary", "--out", str(out), "--tables", tables, option, value]
    assert main(argv) == 2
    one_line_error(option)
    assert not out.exists()


def test_out_pointing_at_a_file_is_refused(tmp_path, one_line_error):
    target = tmp_path / "a-file"
    target.write_text("x")
    assert main(["bench", "itinerary", "--out", str(target), *TINY]) == 2
    one_line_error("--out", "is a file")
    assert main(["bench", "itinerary", "--out", str(target / "below"), *TINY]) == 2
    one_line_error("--out")


def test_without_matplotlib_says_what_was_written(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(bench, "pyplot_or_none", lambda: None)
    out = tmp_path / "out"
    assert main(["bench", "itinerary", "--out", str(out), *TINY]) == 0
    wrote = [line for line in capsys.readouterr().out.splitlines()
             if line.startswith("wrote ")]
    assert wrote == [f"wrote {out / 'itinerary.csv'} and {out / 'itinerary.txt'}"]
    assert not list(out.glob("*.png"))


def test_with_matplotlib_names_each_png(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "out"
    assert main(["bench", "itinerary", "--out", str(out), *TINY]) == 0
    stdout = capsys.readouterr().out
    assert f"and {out / 'itinerary-table-a.png'}" in stdout
    assert "table-b" not in stdout and "the PNG plots" not in stdout


def entry(k_asked, median, timeouts=0):
    return {"count": 3, "timeouts": timeouts, "mean_seconds": median,
            "median_seconds": median, "mean_visits": None, "k_asked": k_asked}


def test_table_b_marks_each_target_met_or_missed():
    summary = {("B", "random-1000", "itinerary/closure_milp", 50): entry(50, 0.2),
               ("B", "terrain-200", "itinerary/closure_milp", 100): entry(100, 3.62),
               ("B", "terrain-200", "itinerary/closure_milp", 198): entry(200, 10.0, 1),
               ("B", "random-1000", "itinerary/closure_milp", 20): entry(20, 0.1)}
    out = io.StringIO()
    bench.print_table_b(summary, out)
    lines = out.getvalue().splitlines()
    row = {line.split()[2]: line for line in lines if line.startswith(("random", "terrain"))}
    assert row["50"].endswith("-> met") and "500.00 ms" in row["50"]
    assert row["100"].endswith("-> missed") and "3.00 s" in row["100"]
    assert row["198"].endswith("-> missed") and "15.00 s" in row["198"]  # a time-out
    assert "->" not in row["20"]  # no target at |M| = 20
    assert lines[-1] == ("targets: 1 met, 2 missed: terrain-200 itinerary/closure_milp |M|=100, "
                         "terrain-200 itinerary/closure_milp |M|=198")


def test_thesis_times_carry_their_unit():
    out = io.StringIO()
    bench.print_table_a({}, ["itinerary/dp", "itinerary/astar"], out)
    text = out.getvalue()
    assert "0.26 s" in text and "30.52 s" in text and "2.7 s" in text
    thesis_dp = next(line for line in text.splitlines() if "avg time (thesis DP)" in line)
    assert thesis_dp.split()[4:] == ["-", "0.26", "s", "30.52", "s", "T/O", "T/O"]


def test_resume_drops_a_torn_last_row_and_measures_it_again(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["bench", "itinerary", "--out", str(out), *TINY]) == 0
    path = out / "itinerary.csv"
    whole = path.read_text()
    lines = whole.splitlines(keepends=True)
    path.write_text("".join(lines[:-1]) + lines[-1][:12])  # a row cut mid-way
    capsys.readouterr()
    assert main(["bench", "itinerary", "--out", str(out), "--resume", *TINY]) == 0
    assert f"maneuver: warning: dropped a torn last row of {path}" in capsys.readouterr().err
    again = path.read_text().splitlines()
    assert len(again) == len(lines)
    assert again[:-1] == [line.rstrip("\r\n") for line in lines[:-1]]
    assert again[-1].split(",")[:5] == lines[-1].rstrip("\r\n").split(",")[:5]


def test_resume_refuses_a_foreign_csv(tmp_path, one_line_error):
    out = tmp_path / "out"
    out.mkdir()
    (out / "itinerary.csv").write_text("benchmark,file,instance\nB1,10-20.txt,0\n")
    assert main(["bench", "itinerary", "--out", str(out), "--resume", *TINY]) == 2
    one_line_error(str(out / "itinerary.csv"), "missing columns table, graph, k,")
    assert (out / "itinerary.csv").read_text() == "benchmark,file,instance\nB1,10-20.txt,0\n"
