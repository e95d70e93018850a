"""``maneuver bench local-search`` (thesis Table 4.2 layout) on a tiny
setting: CSV, text report with the thesis' table, PNG, ``--resume``; bad options
refused in one line; the reference solvers (LKH-3, OR-Tools) checked against brute
force when their libraries import; a missing library said, never fatal."""

from __future__ import annotations

import csv
import itertools

import numpy as np
import pytest

from maneuver.cli.main import main
from maneuver.problems.itinerary.experiments import local_search_bench, local_search_references
from maneuver.problems.itinerary.experiments.local_search_references import solve_reference
from maneuver.problems.itinerary.experiments.local_search_report import bound_violations, summarize
from maneuver.problems.itinerary.paths.terminals import order_cost
from maneuver.problems.itinerary.solvers.tour_matrices import open_path_matrix, tour_to_path
from maneuver.testing import needs_extra

TINY = ("--nodes", "60", "--sizes", "12,20", "--instances", "2", "--time-limit", "0.3",
        "--prove-sample", "1", "--prove-time-limit", "5")


def bench(out, *extra: str) -> int:
    return main(["bench", "local-search", "--out", str(out), *TINY, *extra])


def rows(path):
    with path.open(newline="") as handle:
        return list(csv.DictReader(handle))


def available(method: str) -> bool:
    """Whether the library of ``method`` imports here (the bench measures it then)."""
    module = {"2-opt/gcn": "torch", "local/gcn": "torch", "local-fast": "fast_tsp",
              "local-fast-prove": "fast_tsp",
              "lkh3": "elkai",
              "ortools": "ortools.constraint_solver.pywrapcp",
              "cpsat": "ortools.sat.python.cp_model"}.get(method)
    if module is None:
        return True
    try:
        __import__(module)
    except ImportError:
        return False
    return True


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("local-search")
    code = bench(out)
    return code, out


def test_tiny_run_writes_every_method_row_the_thesis_table_and_a_png(tiny_run, capsys):
    code, out = tiny_run
    assert code == 0
    measured = rows(out / "local-search.csv")
    expected = [m for m in local_search_bench.METHODS if available(m)]
    assert {r["method"] for r in measured} == set(expected)
    missions = {(r["k"], r["instance"]) for r in measured}
    assert {k for k, _ in missions} == {"12", "20"} and len(missions) == 4
    for k, instance in missions:
        here = sorted(r["method"] for r in measured
                      if (r["k"], r["instance"]) == (k, instance))
        want = [m for m in expected
                if m not in local_search_bench.PROVING or instance == "0"]
        assert here == sorted(want), (k, instance)
    for row in measured:
        assert float(row["cost"]) > 0 and float(row["seconds"]) >= 0, row
    best = {}
    for row in measured:
        key = (row["k"], row["instance"])
        best[key] = min(best.get(key, np.inf), float(row["cost"]))
    for row in measured:
        if row["status"] == "optimal":  # a proof holds for every method's cost
            assert float(row["cost"]) == best[(row["k"], row["instance"])], row
        if row["method"].startswith("2-opt/"):
            assert row["bound"] == "" and row["status"] == "feasible"
        if row["method"] in ("local", "local/gcn", "local-fast", "local-prove",
                             "local-fast-prove", "default", "default-prove", "cpsat"):
            assert float(row["bound"]) <= float(row["cost"]) + 1e-9
    if available("2-opt/gcn"):
        assert all(float(r["inference_seconds"]) > 0 for r in measured
                   if r["method"] in ("2-opt/gcn", "local/gcn"))
    report = (out / "local-search.txt").read_text()
    assert "thesis Table 4.2" in report
    assert "thesis GCN+2-OPT          2268       98 s" in report
    for method in ("2-opt/random", "2-opt/nn", "local", "local-prove"):
        assert f"  {method} " in report
    assert "|M| = 12 (2 missions)" in report and "|M| = 20 (2 missions)" in report
    if available("lkh3"):
        assert "  LKH-3 " in report
    needs_extra("matplotlib", "bench")
    png = out / "local-search.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_resume_keeps_the_rows_done_and_measures_only_the_others(tiny_run, capsys):
    code, out = tiny_run
    assert code == 0
    path = out / "local-search.csv"
    lines = path.read_text().splitlines(keepends=True)
    kept = lines[:-3]  # as if interrupted three rows before the end
    path.write_text("".join(kept))
    capsys.readouterr()
    assert bench(out, "--resume") == 0
    again = path.read_text().splitlines(keepends=True)
    assert len(again) == len(lines)
    assert again[:len(kept)] == kept  # timings included: those rows were not re-measured
    done = {tuple(line.split(",")[:4]) for line in again[len(kept):]}
    assert done == {tuple(line.split(",")[:4]) for line in lines[-3:]}
    assert "bench local-search: 3/3" in capsys.readouterr().err


@pytest.mark.parametrize(("option", "value"), [
    ("--sizes", "0,20"), ("--sizes", "x"), ("--sizes", "12,12"), ("--sizes", "59"),
    ("--instances", "0"), ("--time-limit", "-1"), ("--time-limit", "inf"),
    ("--prove-time-limit", "0"), ("--descent-time-limit", "0"), ("--prove-sample", "-1"),
    ("--nodes", "3"), ("--p", "0"), ("--p", "1.5"), ("--seed", "-1"), ("--workers", "0"),
    ("--methods", "2-opt/nope"), ("--methods", ","), ("--model", "no-such-model.pt"),
])
def test_bad_option_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, option, value):
    if option == "--model":  # the checkpoint is only looked for where torch imports
        needs_extra("torch", "learn")
    out = tmp_path / "out"
    assert bench(out, option, value) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("maneuver: error: "), err
    assert option in err[0], err[0]
    assert not out.exists()


def test_no_references_with_only_references_is_refused(tmp_path, capsys):
    assert bench(tmp_path / "out", "--methods", "lkh3", "--no-references") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--methods" in err[0], err


def test_graph_file_that_is_not_a_graph_is_one_line_exit_2(tmp_path, capsys):
    bad = tmp_path / "graph.json"
    bad.write_text("{}")
    assert bench(tmp_path / "out", "--graph", str(bad)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0], err


def test_a_missing_reference_library_is_said_and_not_fatal(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(local_search_bench, "reference_missing",
                        lambda method: f"{method}: not installed (test)")
    out = tmp_path / "out"
    assert bench(out, "--methods", "2-opt/nn,lkh3,ortools", "--sizes", "12") == 0
    assert {r["method"] for r in rows(out / "local-search.csv")} == {"2-opt/nn"}
    report = (out / "local-search.txt").read_text()
    assert "lkh3: not installed (test)" in report and "ortools: not installed" in report
    assert "lkh3: not installed (test)" in capsys.readouterr().err


def test_no_references_leaves_them_out(tmp_path):
    out = tmp_path / "out"
    assert bench(out, "--methods", "2-opt/nn,lkh3", "--sizes", "12", "--no-references") == 0
    assert {r["method"] for r in rows(out / "local-search.csv")} == {"2-opt/nn"}


# -- the reference solvers --------------------------------------------------------------

def _closure(size: int, seed: int, symmetric: bool = True) -> np.ndarray:
    """A metric terminal matrix (shortest paths of random integer arcs)."""
    from scipy.sparse.csgraph import shortest_path

    rng = np.random.default_rng(seed)
    arcs = rng.integers(1, 60, size=(size, size)).astype(float)
    if symmetric:
        arcs = np.minimum(arcs, arcs.T)
    return shortest_path(arcs, method="FW")


def _optimum(costs: np.ndarray) -> float:
    inner = range(1, costs.shape[0] - 1)
    return min(order_cost(costs, order) for order in itertools.permutations(inner))


@pytest.mark.parametrize("method", ["lkh3", "ortools"])
@pytest.mark.parametrize("symmetric", [True, False])
def test_reference_finds_the_brute_force_optimum_of_a_small_path(method, symmetric):
    module = local_search_references.REFERENCES[method][0]
    needs_extra(module, "bench")
    for seed in range(3):
        costs = _closure(8, seed, symmetric)
        outcome = solve_reference(method, costs, 0.5)
        assert sorted(outcome.order) == list(range(1, 7))
        assert outcome.cost == pytest.approx(order_cost(costs, outcome.order))
        assert outcome.cost == pytest.approx(_optimum(costs)), (method, seed)


def test_reference_refuses_a_matrix_off_any_decimal_grid():
    costs = _closure(6, 1) + np.pi / 1000
    np.fill_diagonal(costs, 0.0)
    outcome = solve_reference("lkh3", costs, 0.1)  # refused before the library is called
    assert outcome.order is None and "decimal grid" in outcome.note


def test_open_path_matrix_frees_only_the_dest_to_start_edge():
    scaled = np.array([[0, 3, 4, 9], [3, 0, 2, 5], [4, 2, 0, 1], [9, 5, 1, 0]])
    matrix = open_path_matrix(scaled)
    assert matrix[3, 0] == matrix[0, 3] == 0  # symmetric: both directions
    big = matrix[0, 1] - scaled[0, 1]
    assert big > scaled.max() * 3 and (matrix[1:3, 1:3] - scaled[1:3, 1:3]).max() == big
    asymmetric = scaled.copy()
    asymmetric[1, 2] = 7
    matrix = open_path_matrix(asymmetric)
    assert matrix[3, 0] == 0 and matrix[0, 3] > 0


@pytest.mark.parametrize(("tour", "path"), [
    ([0, 1, 2, 3, 0], [0, 1, 2, 3]), ([2, 3, 0, 1, 2], [0, 1, 2, 3]),
    ([0, 3, 2, 1, 0], [0, 1, 2, 3]), ([1, 0, 3, 2], [0, 1, 2, 3]),
])
def test_tour_to_path_opens_the_tour_at_the_free_edge(tour, path):
    assert tour_to_path(tour, 3) == path


def test_tour_to_path_refuses_a_tour_without_the_free_edge():
    with pytest.raises(RuntimeError):
        tour_to_path([0, 1, 3, 2, 0], 3)


# -- the report --------------------------------------------------------------------------

def _row(k, instance, method, cost, bound="", status="feasible"):
    return {"graph": "g", "k": k, "instance": instance, "method": method, "status": status,
            "cost": cost, "bound": bound, "gap": "", "seconds": 1.0, "inference_seconds": "",
            "time_limit": 2, "note": ""}


def test_summary_counts_where_the_gcn_start_beats_the_others():
    measured = [_row(5, 0, "2-opt/gcn", 10), _row(5, 0, "2-opt/random", 12),
                _row(5, 0, "2-opt/nn", 10), _row(5, 1, "2-opt/gcn", 11),
                _row(5, 1, "2-opt/random", 10), _row(5, 1, "2-opt/nn", 12),
                _row(5, 0, "lkh3", 10), _row(5, 1, "lkh3", 10)]
    summary = summarize(measured)
    assert summary[(5, "2-opt/gcn")]["better"] == {"2-opt/random": 0.5, "2-opt/nn": 0.5}
    assert summary[(5, "2-opt/random")]["better"] == {"2-opt/gcn": 0.5}
    assert summary[(5, "2-opt/gcn")]["vs_reference"] == pytest.approx(0.05)
    assert summary[(5, "2-opt/gcn")]["within"] == (1, 2)


def test_a_bound_above_a_found_cost_is_reported():
    assert bound_violations([_row(5, 0, "local", 10, 9.5), _row(5, 0, "lkh3", 9.7)]) == []
    problems = bound_violations([_row(5, 0, "local", 10, 9.8), _row(5, 0, "lkh3", 9.7)])
    assert len(problems) == 1 and "local's lower bound 9.8 exceeds lkh3's cost 9.7" \
        in problems[0]


def test_graph_file_is_read_and_named_by_its_stem(tmp_path):
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.formats.graph_formats import write_graph

    path = tmp_path / "field.json"
    write_graph(generators.random_connected_graph(30, 0.2, seed=3), path)
    out = tmp_path / "out"
    assert main(["bench", "local-search", "--graph", str(path), "--sizes", "8",
                 "--instances", "2", "--methods", "2-opt/nn,local", "--time-limit", "0.3",
                 "--out", str(out)]) == 0
    measured = rows(out / "local-search.csv")
    assert {r["graph"] for r in measured} == {"field"} and len(measured) == 4
    assert "graph field (30 nodes)" in (out / "local-search.txt").read_text()


def test_lkh3_takes_a_matrix_past_its_integer_range():
    """Entries whose closed-tour form passes LKH-3's 32-bit range are given in coarser
    units: the order is still a start-to-destination path, re-priced exactly."""
    needs_extra("elkai", "bench")
    from maneuver import Budget
    from maneuver.problems.itinerary.solvers.held_karp import held_karp
    from maneuver.problems.itinerary.testing import random_terminal_costs

    costs = random_terminal_costs(np.random.default_rng(3), 9, "metric") * 1e6
    assert local_search_references.open_path_matrix(
        np.rint(costs).astype(np.int64)).max() > local_search_references.LKH_LARGEST_ENTRY
    outcome = solve_reference("lkh3", costs, 1.0)
    assert sorted(outcome.order) == list(range(1, 10))
    assert outcome.cost == pytest.approx(order_cost(costs, outcome.order))
    optimum = held_karp(costs, Budget().start()).cost
    assert optimum <= outcome.cost <= 1.01 * optimum
