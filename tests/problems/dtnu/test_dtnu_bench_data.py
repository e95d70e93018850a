"""Where ``maneuver bench dtnu`` finds the thesis' files (``--data``, ``$MANEUVER_DATA``,
the repository default), what it says when they are absent, and ``--generate``: the
same protocol on DTNUs of the §6.2.5 generator with the B1/B2/B3 sizes."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from maneuver.cli.main import main
from maneuver.problems.dtnu.experiments import benchmark_data, generated_benchmarks
from maneuver.problems.dtnu.experiments.generated_benchmarks import (
    DISJUNCTS,
    LINK_INTERVALS,
    generate_benchmark,
    generate_benchmarks,
    generated_name,
)
from maneuver.problems.dtnu.experiments.thesis_figures import BENCHMARKS
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.result import Result

#: The variables as the tests were started with (the fixture below clears them).
STARTED_WITH = {name: os.environ.get(name)
                for name in (benchmark_data.DATA_VARIABLE, benchmark_data.ENVIRONMENT_VARIABLE)}


@pytest.fixture(autouse=True)
def no_configured_data(monkeypatch):
    """Neither variable set, whatever the shell running the tests has."""
    monkeypatch.delenv(benchmark_data.DATA_VARIABLE, raising=False)
    monkeypatch.delenv(benchmark_data.ENVIRONMENT_VARIABLE, raising=False)


@pytest.fixture
def data_root(benchmark_folder):
    """``data_root(path)``: a data root, the files in ``path/benchmarks/dtnu-thesis``."""
    def make(path: Path) -> Path:
        benchmark_folder(path / "benchmarks" / "dtnu-thesis")
        return path

    return make


# -- where the files are found -------------------------------------------------------

def test_data_root_holds_them_under_benchmarks_dtnu_thesis_or_directly(tmp_path, data_root,
                                                                       benchmark_folder):
    root = data_root(tmp_path / "root")
    assert benchmark_data.benchmark_directory(root) == root / "benchmarks" / "dtnu-thesis"
    flat = benchmark_folder(tmp_path / "flat")
    assert benchmark_data.benchmark_directory(flat) == flat
    assert benchmark_data.benchmark_directory(str(flat)) == flat


def test_precedence_data_then_maneuver_data_then_legacy_then_default(tmp_path, monkeypatch,
                                                                     data_root,
                                                                     benchmark_folder):
    option = data_root(tmp_path / "option")
    variable = data_root(tmp_path / "variable")
    legacy = benchmark_folder(tmp_path / "legacy")
    default = benchmark_folder(tmp_path / "default")
    monkeypatch.setattr(benchmark_data, "DEFAULT_DIRECTORIES", (default,))
    assert benchmark_data.benchmark_directory() == default
    monkeypatch.setenv(benchmark_data.ENVIRONMENT_VARIABLE, str(legacy))
    assert benchmark_data.benchmark_directory() == legacy
    monkeypatch.setenv(benchmark_data.DATA_VARIABLE, str(variable))
    assert benchmark_data.benchmark_directory() == variable / "benchmarks" / "dtnu-thesis"
    assert benchmark_data.benchmark_directory(option) == option / "benchmarks" / "dtnu-thesis"


def test_a_wrong_setting_is_an_error_not_a_fall_back(tmp_path, monkeypatch,
                                                     benchmark_folder):
    monkeypatch.setattr(benchmark_data, "DEFAULT_DIRECTORIES", (benchmark_folder(tmp_path / "d"),))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(benchmark_data.BenchmarkDataNotFound) as raised:
        benchmark_data.benchmark_directory(empty)
    assert raised.value.configured_by == "--data"
    assert str(empty / "benchmarks" / "dtnu-thesis") in str(raised.value)
    monkeypatch.setenv(benchmark_data.DATA_VARIABLE, str(tmp_path / "nowhere"))
    with pytest.raises(benchmark_data.BenchmarkDataNotFound, match=r"\$MANEUVER_DATA") as raised:
        benchmark_data.benchmark_directory()
    assert raised.value.configured_by == "$MANEUVER_DATA"
    with pytest.raises(benchmark_data.BenchmarkDataNotFound):
        benchmark_data.find_benchmark_directory()  # configured: raised, never skipped


def test_only_an_absent_default_is_none_for_tests(tmp_path, monkeypatch):
    monkeypatch.setattr(benchmark_data, "DEFAULT_DIRECTORIES", (tmp_path / "absent",))
    assert benchmark_data.find_benchmark_directory() is None
    with pytest.raises(benchmark_data.BenchmarkDataNotFound) as raised:
        benchmark_data.benchmark_directory()
    assert raised.value.configured_by is None
    assert str(tmp_path / "absent") in str(raised.value)


def test_the_default_is_relative_to_the_checkout_and_none_once_installed(tmp_path, monkeypatch):
    root = Path(__file__).resolve().parents[3]
    assert benchmark_data.repository_root() == root
    shared = root.parent / "shared" / "benchmarks" / "dtnu-thesis"
    assert list(benchmark_data.DEFAULT_DIRECTORIES) == [shared]
    installed = (tmp_path / "site-packages" / "maneuver" / "problems" / "dtnu" / "experiments"
                 / "benchmark_data.py")
    monkeypatch.setattr(benchmark_data, "__file__", str(installed))
    assert benchmark_data.repository_root() is None
    assert benchmark_data._default_directories() == ()
    monkeypatch.setattr(benchmark_data, "DEFAULT_DIRECTORIES", ())
    with pytest.raises(benchmark_data.BenchmarkDataNotFound, match="no repository default"):
        benchmark_data.benchmark_directory()


def test_the_thesis_files_are_the_b_sizes(monkeypatch):
    for name, value in STARTED_WITH.items():  # found as the command would find them
        if value:
            monkeypatch.setenv(name, value)
    folder = benchmark_data.find_benchmark_directory()
    if folder is None:
        pytest.skip("thesis benchmarks not found (set MANEUVER_DATA to their data root)")
    from maneuver.problems.dtnu.formats.io import read_dtnus

    for name, thesis in BENCHMARKS.items():
        dtnus = read_dtnus(benchmark_data.benchmark_file(name, folder))
        assert len(dtnus) == thesis.instances
        assert {len(d.controllables) for d in dtnus} == set(range(thesis.controllables[0],
                                                               thesis.controllables[1] + 1))
        assert {len(c.conjuncts) for d in dtnus for c in d.constraints} <= set(
            range(DISJUNCTS[0], DISJUNCTS[1] + 1))


# -- absent or incomplete data on the command line ---------------------------------

def test_absent_data_is_one_line_exit_2_with_the_way_to_get_them(tmp_path, one_line_error):
    out = tmp_path / "out"
    assert main(["bench", "dtnu", "--data", str(tmp_path / "nowhere"), "--out", str(out),
                 "--sample", "1"]) == 2
    line = one_line_error("--data", str(tmp_path / "nowhere"), "10-20.txt",
                          "published with the thesis", "Learning off-road maneuver plans",
                          "$MANEUVER_DATA", "--generate")
    assert "http" not in line  # the thesis gives no address: none is made up
    assert not out.exists()


def test_no_setting_and_no_default_says_what_was_tried(tmp_path, one_line_error, monkeypatch):
    monkeypatch.setattr(benchmark_data, "DEFAULT_DIRECTORIES", (tmp_path / "shared-absent",))
    assert main(["bench", "dtnu", "--out", str(tmp_path / "out"), "--sample", "1"]) == 2
    one_line_error("neither --data nor $MANEUVER_DATA", str(tmp_path / "shared-absent"),
                   "--generate")


def test_an_incomplete_folder_names_the_missing_file(tmp_path, one_line_error,
                                                     benchmark_folder):
    flat = benchmark_folder(tmp_path / "flat", files=("10-20.txt",))
    out = tmp_path / "out"
    assert main(["bench", "dtnu", "--data", str(flat), "--benchmarks", "B1,B2",
                 "--out", str(out), "--sample", "1"]) == 2
    one_line_error(str(flat / "20-25.txt"), "benchmark B2 file is missing",
                   "published with the thesis", "--generate")
    assert not out.exists()


def test_a_negative_seed_is_refused_with_generate(tmp_path, one_line_error):
    assert main(["bench", "dtnu", "--generate", "--seed", "-1", "--out",
                 str(tmp_path / "out")]) == 2
    one_line_error("--seed", "-1")


# -- the generated stand-ins -----------------------------------------------------------

def test_generation_is_deterministic_and_prefix_stable():
    first = generate_benchmark("B2", 6, seed=11)
    assert generate_benchmark("B2", 6, seed=11) == first
    assert generate_benchmark("B2", 3, seed=11) == first[:3]  # --sample 3: the first three
    assert generate_benchmark("B2", 6, seed=12) != first
    assert [d.name for d in first] == [f"B2-generated#{i}" for i in range(6)]
    made = generate_benchmarks(["B1", "B2"], 6, 11)
    assert list(made) == ["B1-generated", "B2-generated"]
    assert made["B2-generated"] == first
    assert [d.constraints for d in made["B1-generated"]] != [d.constraints for d in first]


@pytest.mark.parametrize("name", list(BENCHMARKS))
def test_generated_sizes_are_the_b_sizes(name):
    thesis = BENCHMARKS[name]
    dtnus = generate_benchmark(name, 150, seed=3)
    controllables = {len(d.controllables) for d in dtnus}
    uncontrollables = {len(d.uncontrollables) for d in dtnus}
    assert controllables == set(range(thesis.controllables[0], thesis.controllables[1] + 1))
    assert uncontrollables == set(range(thesis.uncontrollables[0],
                                        thesis.uncontrollables[1] + 1))
    assert {len(c.conjuncts) for d in dtnus for c in d.constraints} == set(
        range(DISJUNCTS[0], DISJUNCTS[1] + 1))
    assert {len(link.intervals) for d in dtnus for link in d.links} == set(
        range(LINK_INTERVALS[0], LINK_INTERVALS[1] + 1))
    for dtnu in dtnus:  # generator step 3: every timepoint is mentioned somewhere
        mentioned = {t for c in dtnu.constraints for t in c.timepoints()}
        mentioned |= {t for link in dtnu.links for t in (link.activator, link.uncontrollable)}
        assert mentioned == set(dtnu.controllables) | set(dtnu.uncontrollables)


def test_a_progress_line_only_for_long_generation(capsys, monkeypatch):
    monkeypatch.setattr(generated_benchmarks, "PROGRESS_AFTER_SECONDS", 1e9)
    generate_benchmarks(["B1"], 3, 1, label="generating")
    assert "generating" not in capsys.readouterr().err
    monkeypatch.setattr(generated_benchmarks, "PROGRESS_AFTER_SECONDS", -1.0)
    generate_benchmarks(["B1"], 3, 1, label="generating")
    assert "generating: 3/3" in capsys.readouterr().err


def test_default_count_is_the_thesis_500(parse):
    args = parse("--generate", "--benchmarks", "B1")
    assert args.sample is None and args.time_limit is None
    [(label, file, dtnus)] = benchmark_data.benchmark_instances(args)
    assert (label, len(dtnus)) == ("B1-generated", 500)
    assert "seed 2024" in file
    assert benchmark_data.time_limit_of(label, args) == 30.0


class CountingStack:
    """Strategy for even instances, a time-out for odd ones; records what it solved."""

    def __init__(self, solved: list[str]) -> None:
        self.solved = solved

    def solve(self, dtnu, budget) -> Result:
        self.solved.append(dtnu.name)
        if "#" not in dtnu.name:  # the Cimatti et al. example
            return Result(DtnuStatus.CONTROLLABLE, solution={"text": "S"})
        index = int(dtnu.name.rsplit("#", 1)[1])
        if index % 2:
            return Result(DtnuStatus.UNKNOWN, stats={"total_seconds": budget.time_limit})
        return Result(DtnuStatus.CONTROLLABLE, stats={"nodes": 1, "total_seconds": 0.5})


def test_generate_runs_the_protocol_under_generated_names_and_resumes_by_seed(
        tmp_path, capsys, monkeypatch, fake_stacks, csv_rows):
    solved: list[str] = []
    fake_stacks(lambda name: CountingStack(solved))
    monkeypatch.setenv(benchmark_data.DATA_VARIABLE, str(tmp_path / "nowhere"))  # never looked at
    out = tmp_path / "out"
    argv = ["bench", "dtnu", "--generate", "--sample", "3", "--out", str(out)]
    assert main(argv) == 0
    table = csv_rows(out / "dtnu.csv")
    labels = [generated_name(n) for n in BENCHMARKS]
    assert [r["benchmark"] for r in table] == [label for label in labels for _ in range(3)]
    assert {r["time_limit"] for r in table if r["benchmark"] == "B3-generated"} == {"180.0"}
    assert all(r["name"] == f"{r['benchmark']}#{r['instance']}" for r in table)
    assert {r["file"] for r in table} == {"generated (thesis 6.2.5, seed 2024)"}
    report = (out / "dtnu.txt").read_text()
    for label in labels:
        assert f"\n{label} (thesis 6.2.5 generator, seed 2024" in report
    assert report.count("for scale only") == 3
    assert "\nB1 (10-20.txt" not in report
    printed = capsys.readouterr().out
    assert "B2-generated" in printed and "dtnu-B3-generated" in printed
    solved.clear()
    assert main([*argv, "--resume"]) == 0
    assert len(solved) == 1 and "#" not in solved[0]  # only the example again
    assert main([*argv, "--resume", "--seed", "5"]) == 0  # other DTNUs: measured again
    assert len(solved) == 1 + 1 + 9
    assert {r["seed"] for r in csv_rows(out / "dtnu.csv")} == {"2024", "5"}


def test_generate_end_to_end_with_the_real_stack(tmp_path, csv_rows):
    out = tmp_path / "out"
    assert main(["bench", "dtnu", "--generate", "--benchmarks", "B1", "--sample", "2",
                 "--time-limit", "1", "--out", str(out)]) == 0
    table = csv_rows(out / "dtnu.csv")
    assert [(r["benchmark"], r["name"]) for r in table] == [
        ("B1-generated", "B1-generated#0"), ("B1-generated", "B1-generated#1")]
    assert {r["status"] for r in table} <= {"controllable", "not_controllable", "unknown"}
    assert "B1-generated" in (out / "dtnu.txt").read_text()
