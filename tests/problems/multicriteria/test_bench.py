"""``maneuver bench multicriteria`` (thesis Tables 5.1-5.2, §5.2.4): a tiny run, resume,
one-line refusals."""

from __future__ import annotations

import csv

import pytest

pytest.importorskip("torch", reason="needs the 'learn' extra: pip install 'maneuver[learn]'")
pytest.importorskip("scipy")

import maneuver.cli.main as cli
from maneuver.problems.multicriteria.experiments.bench import CSV_FIELDS, METHODS
from maneuver.problems.multicriteria.experiments.bench_report import CLASSES, statistics
from maneuver.specs import BenchmarkSpec

TINY = ["--nodes", "16", "--per-class", "2", "--train-batches", "2", "--fronts", "1",
        "--time-limit", "30"]


@pytest.fixture
def run_cli(mc_host, monkeypatch):
    monkeypatch.setattr(cli, "build_plugin_host", lambda **kw: mc_host)
    return cli.main


@pytest.fixture(scope="module")
def tiny_run(mc_host, tmp_path_factory):
    out = tmp_path_factory.mktemp("bench")
    original = cli.build_plugin_host
    cli.build_plugin_host = lambda **kw: mc_host
    try:
        code = cli.main(["bench", "multicriteria", *TINY, "--out", str(out)])
    finally:
        cli.build_plugin_host = original
    return code, out


def _rows(out):
    with open(out / "multicriteria.csv", newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_benchmark_is_registered(mc_host):
    assert mc_host.registry.get(BenchmarkSpec, "multicriteria").name == "multicriteria"


def test_a_tiny_run_writes_both_methods_for_every_mission(tiny_run):
    code, out = tiny_run
    assert code == 0
    rows = _rows(out)
    assert list(rows[0]) == list(CSV_FIELDS)
    assert len(rows) == 2 * len(CLASSES) * len(METHODS)
    keys = {(r["weather_class"], r["instance"], r["method"]) for r in rows}
    assert keys == {(c, str(i), m) for c in CLASSES for i in range(2) for m in METHODS}
    for row in rows:
        assert float(row["distance"]) > 0
        assert int(row["interventions"]) >= 0
        assert int(row["interventions"]) <= int(row["edges"])
    assert (out / "feasibility.pt").is_file()  # the model trained inside


def test_pcmco_with_slack_is_never_shorter_than_pco(tiny_run):
    rows = _rows(tiny_run[1])
    by = {(r["weather_class"], r["instance"], r["method"]): r for r in rows}
    for (name, number, method), row in by.items():
        if method == "pco":
            other = by[(name, number, "mlp+pcmco")]
            assert float(other["distance"]) >= float(row["distance"]) - 1e-6
            assert (row["rain"], row["fog"], row["wind"]) == \
                   (other["rain"], other["fog"], other["wind"])


def test_the_report_holds_both_tables_and_the_pngs(tiny_run):
    out = tiny_run[1]
    text = (out / "multicriteria.txt").read_text()
    assert "Table 5.1 layout" in text and "Table 5.2 layout" in text
    assert "PCO" in text and "MLP + PCMCO" in text
    assert "[4463 / 4246 / 840, 1.6 / 2 / 1.1]" in text  # the thesis beside
    for name in CLASSES:
        assert f"{name} weather (2 paired missions)" in text
    assert text.count("t = ") >= 3 and "chi2" in text
    assert "Pareto fronts" in text
    pytest.importorskip("matplotlib")
    assert (out / "multicriteria.png").stat().st_size > 0
    assert (out / "multicriteria-fronts.png").stat().st_size > 0


def test_resume_keeps_the_rows(tiny_run, mc_host, monkeypatch, capsys):
    out = tiny_run[1]
    before = _rows(out)
    path = out / "multicriteria.csv"
    lines = path.read_text().splitlines(keepends=True)
    lines[1] = lines[1].rstrip("\r\n") + "kept-marker\n"  # a mark in the first row's note
    path.write_text("".join(lines[:-2]))  # the last two rows lost
    monkeypatch.setattr(cli, "build_plugin_host", lambda **kw: mc_host)
    assert cli.main(["bench", "multicriteria", *TINY, "--out", str(out), "--resume"]) == 0
    after = _rows(out)
    assert len(after) == len(before)
    assert after[0]["note"] == "kept-marker"  # read back, not measured again
    assert after[1:-2] == before[1:-2]  # the other kept rows untouched, in place
    key = lambda r: (r["weather_class"], r["instance"], r["method"])  # noqa: E731
    assert sorted(map(key, after)) == sorted(map(key, before))


def test_the_statistics_on_known_pairs():
    pairs = {i: {"pco": {"distance": d, "interventions": a},
                 "mlp+pcmco": {"distance": d + 100 + 10 * i, "interventions": b}}
             for i, (d, a, b) in enumerate([(1000, 2, 0), (1200, 1, 0), (900, 3, 1),
                                            (1100, 2, 1)])}
    t_cell, chi_cell = statistics(pairs)
    assert t_cell.startswith("t = ") and float(t_cell.split()[2].rstrip(",")) > 10
    assert chi_cell.startswith("chi2 = ") and "dof 2" in chi_cell


def test_each_class_draws_its_missions_from_the_pool_as_the_thesis_did():
    """Thesis §5.2.4: 200 Algorithm 1 instances, 50 drawn at random per weather type."""
    import argparse

    from maneuver.problems.multicriteria.experiments.bench import missions_of
    from maneuver.problems.multicriteria.terrain import generate_terrain

    args = argparse.Namespace(instances=12, per_class=5, mandatory=2, seed=3)
    plan = argparse.Namespace(terrain=generate_terrain(16, 3), name="t")
    drawn = missions_of(plan, args)
    assert [name for name, _, _ in drawn] == [c for c in CLASSES for _ in range(5)]
    per_class = {c: [m.mission for name, _, m in drawn if name == c] for c in CLASSES}
    pool = {m.mission for _, _, m in drawn}
    assert len(pool) <= 12
    for name, missions in per_class.items():
        assert len(set(missions)) == 5, name  # no mission twice in one class
    assert len({tuple(map(id, m)) for m in per_class.values()}) == len(CLASSES)
    again = missions_of(plan, args)
    assert [(n, k, m.mission, m.weather) for n, k, m in again] == [
        (n, k, m.mission, m.weather) for n, k, m in drawn]


@pytest.mark.parametrize("flag,value", [("--per-class", "0"), ("--distance-slack", "-1"),
                                        ("--instances", "0"),
                                        ("--nodes", "2"), ("--fronts", "-1"),
                                        ("--model", "no-such.pt"), ("--per-class", "300")])
def test_a_bad_option_is_one_line_and_exit_2(run_cli, tmp_path, capsys, flag, value):
    code = run_cli(["bench", "multicriteria", "--out", str(tmp_path), flag, value])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and flag in err
    assert not (tmp_path / "multicriteria.csv").exists()
