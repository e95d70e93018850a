"""``maneuver bench dtnu --guided``: a tiny real run (tiny untrained MPNN, tiny DTNUs),
CSV and report written, ``--resume`` skipping done rows, verdict disagreements
counted and said, options and a missing model refused in one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from maneuver.cli.main import main
from maneuver.problems.dtnu.experiments import (
    bench,
    guided_bench,
    guided_plan,
    guided_report,
)
from maneuver.problems.dtnu.status import DECIDED, DtnuStatus
from maneuver.result import Result
from maneuver.testing import needs_extra

TINY = {"width": 8, "layers": 2, "edge_hidden": 16, "dropout": 0.0}


@pytest.fixture
def benchmarks(thesis_benchmarks, monkeypatch) -> Path:
    """Tiny B1-B3 files (``$MANEUVER_DTNU_BENCHMARKS``), four DTNUs each."""
    directory = thesis_benchmarks(4)
    monkeypatch.setattr(guided_bench, "_stack_cache", {})
    return directory


@pytest.fixture
def tiny_model(tmp_path) -> Path:
    """An untrained tiny MPNN checkpoint: the order it gives is arbitrary, which is
    what a verdict check wants (the order must never change a verdict)."""
    torch = needs_extra("torch", "learn")
    from maneuver.problems.dtnu.learning.networks import (
        build_dtnu_mpnn,
        default_hyperparameters,
        save_dtnu_checkpoint,
    )

    torch.manual_seed(0)
    hyper = default_hyperparameters(**TINY)
    path = tmp_path / "tiny.pt"
    save_dtnu_checkpoint(path, build_dtnu_mpnn(**hyper), hyper, {"instances": 0})
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield path
    torch.set_num_threads(threads)


def test_a_tiny_real_run_writes_csv_and_report_and_resumes(benchmarks, tiny_model, tmp_path,
                                                           capsys, monkeypatch, parse,
                                                           csv_rows):
    out = tmp_path / "out"
    argv = ("--guided", "--model", str(tiny_model), "--benchmarks", "B2", "--sample", "2",
            "--time-limit", "2", "--depths", "1,3", "--baselines", "dtnu/ts",
            "--perroquet-pairs", "2", "--out", str(out))
    torch = needs_extra("torch", "learn")
    torch.set_num_threads(2)  # restored by the fixture
    assert bench.run(parse(*argv), host=None) == 0
    # the model was loaded here for the option check: with one torch thread, so that
    # workers forked after it (--workers 2) do not hang in an inherited OpenMP pool
    assert torch.get_num_threads() == 1
    printed = capsys.readouterr().out
    written = csv_rows(out / "dtnu-guided.csv")
    # 2 instances x (dtnu/ts, MPNN-TS-1, MPNN-TS-3), then perroquet: dtnu/ts, 2 MPNN-TS,
    # and the three again without the strong check
    assert len(written) == 2 * 3 + 6
    assert {r["stack"] for r in written if r["section"] == "benchmark"} == {
        "dtnu/ts", "MPNN-TS-1", "MPNN-TS-3"}
    digest = guided_plan.model_digest(str(tiny_model))
    for row in written:
        assert row["status"] in DECIDED, row  # tiny DTNUs: all decided, no error
        assert row["model"] == (digest if row["depth"] else "")
    # the tree search alone runs the MPNN: its counters reach the CSV
    searched = [r for r in written if r["stack"] == "MPNN-TS-3 search only"]
    assert searched and int(searched[0]["forward_passes"]) >= 1
    assert float(searched[0]["inference_seconds"]) > 0
    report = (out / "dtnu-guided.txt").read_text()
    for text in ("never seen in training", "disagreements: 0", "headline: MPNN-TS",
                 "not computed (time-out 2 s < 10 s)", "+980%", "perroquet (thesis §6.3",
                 "architecture comparison (thesis Figure 6.10): skipped"):
        assert text in report and text in printed, text

    calls: list[str] = []
    real = guided_bench.run_job

    def counting(job):
        calls.append(job.stack)
        return real(job)

    monkeypatch.setattr(guided_bench, "run_job", counting)
    assert bench.run(parse(*argv, "--resume"), host=None) == 0
    assert calls == [] and len(csv_rows(out / "dtnu-guided.csv")) == len(written)
    # one more depth: only its rows are measured
    more = list(argv)
    more[more.index("1,3")] = "1,3,2"
    assert bench.run(parse(*more, "--resume"), host=None) == 0
    assert sorted(set(calls)) == ["MPNN-TS-2", "MPNN-TS-2 search only"]
    assert len(calls) == 2 + 1 + 1


class FakeStack:
    """Instance 1: ``dtnu/ts`` finds a strategy, every MPNN-TS "proves" the contrary."""

    def __init__(self, label: str) -> None:
        self.label = label

    def solve(self, dtnu, budget) -> Result:
        index = int(dtnu.name.rsplit("#", 1)[1]) if "#" in dtnu.name else 0
        wrong = index == 1 and self.label.startswith("MPNN-TS")
        status = DtnuStatus.NOT_CONTROLLABLE if wrong else DtnuStatus.CONTROLLABLE
        return Result(status, stats={"nodes": 1, "total_seconds": 0.01,
                                     "child_order": {"mpnn_guided_nodes": 1,
                                                     "mpnn_forward_passes": 1,
                                                     "mpnn_inference_seconds": 0.001,
                                                     "mpnn_encoding_seconds": 0.0}})


@pytest.fixture
def fake(benchmarks, tmp_path, monkeypatch) -> Path:
    """Fake stacks, no torch needed: any file serves as the model (only digested)."""
    model = tmp_path / "fake.pt"
    model.write_bytes(b"not a network")
    monkeypatch.setattr(guided_plan, "_torch_available", lambda: True)
    monkeypatch.setattr(guided_plan, "assemble", lambda config, host=None: None)
    monkeypatch.setattr(guided_bench, "build_stack", lambda job: FakeStack(job.stack))
    return model


def test_a_verdict_disagreement_is_counted_said_and_fails_the_run(fake, tmp_path, capsys, parse,
                                                                  csv_rows):
    out = tmp_path / "out"
    argv = ("--guided", "--model", str(fake), "--benchmarks", "B2,B3", "--sample", "3",
            "--depths", "5,15", "--perroquet-pairs", "none", "--out", str(out))
    assert bench.run(parse(*argv), host=None) == 1
    captured = capsys.readouterr()
    # instance 1 of B2 and of B3, each against MPNN-TS-5 and MPNN-TS-15
    assert captured.err.count("VERDICT DISAGREEMENT") == 4
    assert "4 verdict disagreement(s)" in captured.err
    report = (out / "dtnu-guided.txt").read_text()
    assert report.count("disagreements: 2") == 2
    assert "VERDICT DISAGREEMENT B2 #1: dtnu/ts controllable, MPNN-TS-5 not_controllable" \
        in report
    # the default time-out is the target's 10 s: the headline is computed (small sample)
    assert "B2: best MPNN-TS-5 3 vs dtnu/ts 3 of 3 (+0%) -> missed" in report
    assert "-> missed" in report
    both, found = guided_report.verdict_disagreements(csv_rows(out / "dtnu-guided.csv"))
    assert both == {"MPNN-TS-5": 6, "MPNN-TS-15": 6} and len(found) == 4


def test_verdicts_are_compared_only_where_both_decide():
    def row(stack, status, depth=""):
        return {"section": "benchmark", "benchmark": "B2", "instance": "0", "stack": stack,
                "status": status, "depth": depth, "message": ""}

    agreeing = [row("dtnu/ts", "controllable"), row("MPNN-TS-5", "unknown", "5"),
                row("dtnu/ts-plain", "not_controllable")]
    assert guided_report.verdict_disagreements(agreeing) == ({}, [])
    differing = [row("dtnu/ts", "controllable"), row("MPNN-TS-5", "not_controllable", "5")]
    both, found = guided_report.verdict_disagreements(differing)
    assert both == {"MPNN-TS-5": 1} and found[0].stack == "MPNN-TS-5"


def test_the_headline_is_met_at_twenty_percent_more():
    assert guided_report.target_met(12, 10) and not guided_report.target_met(11, 10)
    assert guided_report.target_met(1, 0) and not guided_report.target_met(0, 0)


def test_a_missing_model_is_one_line(benchmarks, tmp_path, one_line_error):
    absent = tmp_path / "absent.pt"
    assert main(["bench", "dtnu", "--guided", "--model", str(absent),
                 "--out", str(tmp_path / "out")]) == 2
    one_line_error("absent.pt", "checkpoint file not found", "--model")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize(("argv", "fragments"), [
    (["--depths", "5"], ["--depths", "only read with --guided"]),
    (["--guided", "--depths", "0,5"], ["--depths", "distinct integers"]),
    (["--guided", "--depths", "5,5"], ["--depths"]),
    (["--guided", "--architectures", "5y32"], ["--architectures", "LxW"]),
    (["--guided", "--stacks", "dtnu/ts-plain"], ["--stacks", "--baselines"]),
    (["--guided", "--baselines", "dtnu/nope"], ["dtnu/nope"]),
    (["--guided", "--perroquet-pairs", "3,x"], ["--perroquet-pairs"]),
    (["--guided", "--train-seconds", "0"], ["--train-seconds"]),
    (["--guided", "--dataset", "absent.jsonl"], ["absent.jsonl", "--dataset"]),
])
def test_bad_guided_options_are_refused_in_one_line(fake, tmp_path, one_line_error, argv,
                                                    fragments):
    out = tmp_path / "out"
    assert main(["bench", "dtnu", *argv, "--model", str(fake), "--out", str(out)]) == 2 \
        if argv[0] == "--guided" else main(["bench", "dtnu", *argv, "--out", str(out)]) == 2
    one_line_error(*fragments)
    assert not out.exists()


def test_the_architecture_comparison_trains_caches_and_measures(benchmarks, tiny_model,
                                                                tmp_path, capsys, monkeypatch,
                                                                parse, csv_rows):
    from maneuver.problems.dtnu.generators import GeneratorConfig
    from maneuver.problems.dtnu.learning.dataset import open_for_append
    from maneuver.problems.dtnu.learning.simulations import (
        dtnu_for_index,
        generation_parameters,
        simulate_dtnu,
    )

    sizes = GeneratorConfig(controllables=(3, 5), uncontrollables=(1, 1), disjuncts=(1, 2),
                            link_intervals=(1, 2), bounds=(0, 20))
    dataset = tmp_path / "data.jsonl"
    _, writer = open_for_append(dataset, generation_parameters(seed=21, sizes=sizes, nu=2,
                                                               tau=20.0))
    with writer:
        writer.append(simulate_dtnu(dtnu_for_index(21, i, sizes), nu=2, tau=20.0, seed=i,
                                    index=i, validate=False) for i in range(10))
    out = tmp_path / "out"
    argv = ("--guided", "--model", str(tiny_model), "--benchmarks", "B1", "--sample", "1",
            "--time-limit", "1", "--depths", "2", "--baselines", "dtnu/ts",
            "--perroquet-pairs", "none", "--dataset", str(dataset), "--architectures",
            "1x4,1x4-nores", "--train-seconds", "2", "--architecture-sample", "2",
            "--out", str(out))
    assert bench.run(parse(*argv), host=None) == 0
    models = sorted(p.name for p in (out / "models").glob("mpnn-*.pt")
                    if not p.name.endswith(".resume.pt"))
    assert models == ["mpnn-1x4-nores.pt", "mpnn-1x4.pt"]
    written = csv_rows(out / "dtnu-guided.csv")
    compared = [r for r in written if r["section"] == "architecture"]
    assert {r["benchmark"] for r in compared} == {"B2"}
    assert sorted({r["stack"] for r in compared}) == [
        "MPNN-TS-50 1x4", "MPNN-TS-50 1x4-nores", "dtnu/ts"]
    assert len(compared) == 2 * 3
    report = (out / "dtnu-guided.txt").read_text()
    assert "architecture comparison (thesis Figure 6.10)" in report
    assert "1L-4N-R" in report and "1L-4N " in report.replace("1L-4N-R", "")
    assert "400 DTNUs like B2, 30 s" in report
    capsys.readouterr()
    calls: list[str] = []
    monkeypatch.setattr(guided_bench, "run_job", lambda job: calls.append(job.stack))
    assert bench.run(parse(*argv, "--resume"), host=None) == 0  # cached models, done rows
    assert calls == [] and "(resumed)" in capsys.readouterr().err
