"""``maneuver bench itinerary --guided`` on a tiny configuration: offline phase (data,
per-graph models cached in --out/models), CSV, report, PNG, ``--resume``, the check
that no benchmark instance is in the training data, and bad options."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest

from maneuver.testing import needs_extra

TINY = ("--guided-sizes", "7", "--guided-counts", "3-4", "--sample", "2",
        "--train-seconds", "2", "--astar-seconds", "0.5", "--gamma", "1", "--width", "8",
        "--time-limit", "10")


def bench(out, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "maneuver.cli.main", "bench", "itinerary", "--guided",
         "--out", str(out), *extra], capture_output=True, text=True, timeout=600)


def rows(path):
    with path.open() as handle:
        return list(csv.DictReader(handle))


@pytest.fixture(scope="module")
def agnostic_models(tmp_path_factory):
    """Tiny graph-agnostic checkpoints (next-mandatory and value heads), trained for
    one epoch on another graph than the bench's."""
    needs_extra("torch", "learn")
    import torch

    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.learning.backwards_astar import backwards_astar_examples
    from maneuver.problems.itinerary.learning.networks import AGNOSTIC
    from maneuver.problems.itinerary.learning.training import train_model

    torch.set_num_threads(1)
    folder = tmp_path_factory.mktemp("agnostic")
    graph = generators.terrain_graph(9, seed=5)
    data = backwards_astar_examples(graph, seconds=0.5, max_mandatory=4)
    paths = {}
    for head in ("next", "value"):
        paths[head] = folder / f"{head}.pt"
        train_model(data, graph=graph, architecture=AGNOSTIC, head=head,
                    hyperparameters={"width": 8, "depth": 1}, max_epochs=1,
                    checkpoint_path=paths[head], progress=False, curves=False)
    return paths


def test_guided_writes_csv_report_plot_and_resumes(tmp_path, agnostic_models):
    needs_extra("matplotlib", "bench")
    out = tmp_path / "guided"
    models = ("--agnostic-model", str(agnostic_models["next"]),
              "--agnostic-value-model", str(agnostic_models["value"]))
    done = bench(out, *TINY, *models)
    assert done.returncode == 0, done.stderr
    measured = rows(out / "guided.csv")
    variants = {row["variant"] for row in measured}
    assert {"bnb-plain", "bnb+nn2opt", "bnb+gcn", "bnb+gcn-agnostic", "flow", "flow+gcn",
            "flow+gcn-probe", "astar", "astar+gcn", "astar+gcn-agnostic"} <= variants
    # 2 |M| x 2 instances per variant (Algorithm 1 may give fewer on 7 nodes)
    per_variant = {v: sum(1 for r in measured if r["variant"] == v) for v in variants}
    assert len(set(per_variant.values())) == 1 and 1 <= min(per_variant.values()) <= 4
    exact = [r for r in measured if not r["variant"].startswith("astar+gcn")]
    assert {r["status"] for r in exact} == {"optimal"}
    assert {r["status"] for r in measured if r["variant"] == "astar+gcn"} <= {"feasible"}
    assert all(float(r["inference_seconds"]) > 0 for r in measured
               if r["variant"] == "bnb+gcn")
    report = (out / "guided.txt").read_text()
    assert "benchmark instances found in the training data: 0" in report
    assert "Where guidance pays" in report and "bnb+gcn on terrain-7" in report
    assert "agnostic (unseen graph)" in report
    assert "thesis Table 3.2" in report
    assert (out / "guided.png").stat().st_size > 1000
    assert (out / "models" / "terrain-7" / "next.pt").is_file()
    assert (out / "models" / "terrain-7" / "value.pt").is_file()
    assert "training the per-graph" in done.stderr

    again = bench(out, *TINY, *models, "--resume")
    assert again.returncode == 0, again.stderr
    assert rows(out / "guided.csv") == measured
    assert "training the per-graph" not in again.stderr  # the cached models are reused
    assert "data for" not in again.stderr


def test_missing_default_agnostic_model_is_skipped_with_a_line(tmp_path, monkeypatch):
    needs_extra("torch", "learn")
    import argparse

    from maneuver.problems.itinerary.experiments import guided_plan
    monkeypatch.setattr(guided_plan, "AGNOSTIC_NEXT",
                        "package:maneuver.problems.itinerary.learning/absent.pt")
    args = argparse.Namespace(sample=1, gamma=1, width=8, train_seconds=1.0,
                              astar_seconds=1.0, guided_sizes="7", guided_counts="3",
                              variants="bnb-plain,bnb+gcn-agnostic", agnostic_model=None,
                              agnostic_value_model=None)
    parsed = guided_plan.check_guided_arguments(args)
    assert parsed["agnostic-next"] is None


def _examples_with(graph, missions):
    """An ExampleSet holding exactly the root instances of ``missions``."""
    from maneuver.problems.itinerary.learning.examples import ExampleSet

    count = len(missions)
    mandatory = np.zeros((count, graph.n), dtype=bool)
    for i, mission in enumerate(missions):
        mandatory[i, list(mission.required_indices)] = True
    return ExampleSet(
        current=np.array([m.start_index for m in missions], np.int32),
        dest=np.array([m.dest_index for m in missions], np.int32),
        mandatory=mandatory,
        next_mandatory=np.array([m.required_indices[0] for m in missions], np.int32),
        first_step=np.array([graph.neighbours(m.start_index)[0] for m in missions], np.int32),
        value=np.ones(count), graph_fingerprint=graph.fingerprint(), n=graph.n,
        source="teacher")


def test_overlap_check_finds_and_drops_a_benchmark_instance_in_training_data():
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.experiments.guided_plan import (
        bench_missions,
        drop_overlapping,
        overlap_count,
    )
    from maneuver.problems.itinerary.learning.examples import ExampleSet

    graph = generators.terrain_graph(12, seed=3)
    missions = [m for ms in bench_missions(graph, [3, 4], 3, seed=1).values() for m in ms]
    other = generators.uniform_instances(graph, 5, 2, seed=9)
    clean = _examples_with(graph, other)
    assert overlap_count(clean, missions) == 0
    leaked = ExampleSet.concat([clean, _examples_with(graph, missions[:2])])
    assert overlap_count(leaked, missions) == 2
    kept, dropped = drop_overlapping(leaked, missions)
    assert dropped == 2 and len(kept) == len(clean)
    assert overlap_count(kept, missions) == 0


def test_benchmark_instances_are_not_the_teacher_instances():
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.experiments.guided_plan import bench_missions, mission_key
    from maneuver.problems.itinerary.learning.teacher import _instances

    graph = generators.terrain_graph(22, seed=2024)
    ours = {mission_key(m) for m in bench_missions(graph, [5, 6], 50, seed=2024)[5]}
    teacher = {(s, d, frozenset(m)) for s, d, m in _instances(graph, 5, [5, 6], 2024)}
    assert ours and not ours & teacher


@pytest.mark.parametrize("extra, field", [
    (("--sample", "0"), "--sample"),
    (("--train-seconds", "-1"), "--train-seconds"),
    (("--variants", "bnb,nope"), "--variants"),
    (("--guided-counts", "9-5"), "--guided-counts"),
    (("--guided-sizes", "3"), "--guided-sizes"),
    (("--agnostic-model", "no/such/model.pt"), "--agnostic-model"),
])
def test_bad_guided_options_are_one_line_exit_2(tmp_path, extra, field):
    needs_extra("torch", "learn")
    done = bench(tmp_path / "out", *extra)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], done.stderr
    assert not (tmp_path / "out").exists()  # checked before any work
