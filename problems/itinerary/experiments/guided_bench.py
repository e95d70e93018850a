"""``maneuver bench itinerary --guided``: the exact solvers with and without a learned
guide (thesis §3.2.4 Tables 3.2-3.3, §3.3.5 Tables 3.5-3.6, §4.2).

Two phases, on the 22- and 23-node terrain graphs standing for the thesis' G3 and G4:

1. offline, per graph (:func:`prepare_graph_models`): training data made as the
   trainer's default method (backwards A* from every termination state, plus
   Algorithm 1 instances of seed ``--seed`` solved by ``itinerary/bnb`` as teacher,
   split by Lemma 1), then a per-graph GCN with the next-mandatory head (the B&B
   upper bound, flow incumbent/probe) and one with the value head (A*'s ``h``), each
   within ``--train-seconds``.  Everything lives in ``--out/models/<graph>/``: data
   and finished models are reused by any later run, an interrupted training resumes
   from its resume file;
2. online: Algorithm 1 instances of ANOTHER seed (``--seed + BENCH_SEED_OFFSET``),
   ``--sample`` per ``|M|`` = 5..12, solved by every variant within ``--time-limit``
   on the executor, one CSV row per solve (``guided.csv``, appended as measured;
   ``--resume`` skips done rows).

The benchmark never tests the per-graph model on its training data: training
examples equal to a benchmark instance (same start, destination and mandatory set)
are removed before training, and when cached data is reused the benchmark instances
found in it are dropped from the benchmark (both counts are printed).  Only the
benchmark instance itself is checked: its Lemma 1 sub-instances may be in the
training data, as they are in the thesis.

GCN inference runs inside the solve, so its seconds are in every row's ``seconds``.
The variants, options and instances are :mod:`.guided_plan`'s; the tables, verdicts
and PNG :mod:`.guided_report`'s.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.batch import read_rows, run_into_csv
from maneuver.budget import Budget
from maneuver.problems.itinerary.experiments.guided_plan import (
    AGNOSTIC_NEXT,
    AGNOSTIC_VALUE,
    VARIANT_OF,
    Variant,
    bench_missions,
    drop_overlapping,
    example_keys,
    guided_graphs,
    mission_key,
    overlap_count,
)
from maneuver.problems.itinerary.experiments.guided_report import (
    GraphModels,
    disagreements,
    plot,
    print_report,
    summarize,
)
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

#: The run of ``--guided`` for :mod:`.bench` (its options are :mod:`.guided_plan`'s).
__all__ = ["CSV_FIELDS", "run_guided", "run_guided_job"]

TEACHER_STACK = "itinerary/bnb"
TEACHER_TIME_LIMIT = 3.0

CSV_FIELDS = ("section", "graph", "k", "instance", "variant", "status", "objective", "bound",
              "seconds", "visits", "inference_seconds")

#: Which counter stands for the search effort (B&B nodes, A* states, MIP nodes).
VISIT_COUNTER = ("nodes", "states_expanded", "mip_nodes", "states")


# -- the offline phase ------------------------------------------------------------------

def _make_data(graph: Graph, folder: Path, args: argparse.Namespace, executor: Any,
               missions: list[Mission], counts: list[int]) -> tuple[Any, dict[str, Any]]:
    """The training data of the graph (cached in ``folder/data.npz``; made, filtered
    against ``missions`` and saved when absent)."""
    from maneuver.problems.itinerary.learning.backwards_astar import backwards_astar_examples
    from maneuver.problems.itinerary.learning.examples import ExampleSet
    from maneuver.problems.itinerary.learning.teacher import teacher_examples

    path = folder / "data.npz"
    info_path = folder / "data.json"
    if path.is_file() and info_path.is_file():
        return (ExampleSet.load(path, expected_fingerprint=graph.fingerprint()),
                json.loads(info_path.read_text()))
    started = time.perf_counter()
    print(f"guided: data for {folder.name}: backwards A* {args.astar_seconds:g} s + teacher "
          f"({TEACHER_STACK}, gamma {args.gamma})", file=sys.stderr, flush=True)
    search = backwards_astar_examples(graph, seconds=args.astar_seconds,
                                      max_mandatory=max(counts), min_separation=4,
                                      executor=executor)
    deltas = [k for k in counts if k <= graph.n - 2]
    taught = teacher_examples(graph, gamma=args.gamma, deltas=deltas, seed=args.seed,
                              stack=TEACHER_STACK, time_limit=TEACHER_TIME_LIMIT,
                              executor=executor, progress=False, out_dir=folder / "teacher")
    data = ExampleSet.concat([search, taught.examples])
    data, dropped = drop_overlapping(data, missions)
    info = {"examples": len(data), "backwards_astar": len(search),
            "teacher": len(taught.examples), "dropped_overlapping": dropped,
            "seconds": round(time.perf_counter() - started, 3),
            "teacher_seed": args.seed}
    data.save(path)
    info_path.write_text(json.dumps(info, indent=1))
    return data, info


def _train(data: Any, graph: Graph, head: str, path: Path, args: argparse.Namespace) -> dict:
    """Train (or resume, or reuse) one per-graph model; its ``done`` record."""
    from maneuver.problems.itinerary.learning.training import resume_path, train_model

    done_path = path.with_suffix(".json")
    if path.is_file() and done_path.is_file():
        return json.loads(done_path.read_text())
    resume = resume_path(path).is_file()
    print(f"guided: training the per-graph {head} model of {path.parent.name} "
          f"({args.train_seconds:g} s{', resumed' if resume else ''})", file=sys.stderr,
          flush=True)
    report = train_model(data, graph=graph, head=head,
                         hyperparameters={"width": args.width}, lr=1e-4, batch_size=256,
                         max_epochs=100, patience=5, seed=args.seed, checkpoint_path=path,
                         resume=resume, progress=False, max_seconds=args.train_seconds)
    def finite(value: float) -> float | None:  # JSON has no NaN
        return None if value is None or not math.isfinite(value) else float(value)

    record = {"accuracy": finite(report.best_validation_accuracy),
              "loss": finite(report.best_validation_loss),
              "epochs": report.epochs, "seconds": report.seconds, "stopped": report.stopped}
    done_path.write_text(json.dumps(record, indent=1))
    return record


def prepare_graph_models(name: str, graph: Graph, missions: dict[int, list[Mission]],
                         args: argparse.Namespace, executor: Any,
                         needed: set[str]) -> GraphModels:
    """Data and per-graph models of one graph (reused from ``--out/models/<name>``)."""
    folder = args.out / "models" / name
    folder.mkdir(parents=True, exist_ok=True)
    flat = [m for ms in missions.values() for m in ms]
    data, info = _make_data(graph, folder, args, executor, flat, sorted(missions))
    overlap = overlap_count(data, flat)
    notes = []
    records: dict[str, dict] = {}
    for head in ("next", "value"):
        if head in needed:
            records[head] = _train(data, graph, head, folder / f"{head}.pt", args)
    return GraphModels(folder / "next.pt", folder / "value.pt", info["examples"],
                       info["seconds"], info["dropped_overlapping"], overlap, notes,
                       records.get("next", {}).get("accuracy") or math.nan,
                       records.get("value", {}).get("loss") or math.nan,
                       {h: r["seconds"] for h, r in records.items()},
                       data.split(0.8, args.seed)[1])


def next_accuracy(location: str, agnostic: bool, graph: Graph, examples: Any) -> float:
    """Next-mandatory accuracy (masked argmax) of a checkpoint on ``examples`` with at
    least two remaining mandatory nodes (the others need no network)."""
    import torch

    from maneuver.plugins.learning.models import ModelOptions
    from maneuver.problems.itinerary.learning.networks import (
        _Inference,
        load_agnostic_model,
        load_per_graph_model,
    )

    loader = load_agnostic_model if agnostic else load_per_graph_model
    model = loader(ModelOptions(checkpoint=location))
    rows = np.flatnonzero(examples.mandatory.sum(axis=1) >= 2)
    if not rows.size:
        return math.nan
    inference = _Inference(model)
    correct = 0
    for begin in range(0, rows.size, 1024):
        chunk = rows[begin:begin + 1024]
        mask = np.asarray(examples.mandatory[chunk])
        logits, _ = inference.forward(graph, np.asarray(examples.current[chunk], np.int64),
                                      np.asarray(examples.dest[chunk], np.int64), mask)
        allowed = torch.from_numpy(mask).to(logits.device)
        chosen = logits.masked_fill(~allowed, float("-inf")).argmax(dim=1).cpu().numpy()
        correct += int((chosen == examples.next_mandatory[chunk]).sum())
    return correct / rows.size


def _cached_data(args: argparse.Namespace, name: str, graph: Graph) -> Any:
    from maneuver.problems.itinerary.learning.examples import ExampleSet

    return ExampleSet.load(args.out / "models" / name / "data.npz",
                           expected_fingerprint=graph.fingerprint())


# -- the online phase -------------------------------------------------------------------

@dataclass(frozen=True)
class GuidedJob:
    """One measured solve (picklable): the stack is a file written in ``--out``."""

    section: str
    graph_name: str
    k: int
    instance: int
    variant: str
    stack_path: str
    mission: Mission
    time_limit: float


_stacks: dict[str, Any] = {}


def run_guided_job(job: GuidedJob) -> dict[str, Any]:
    """Solve one mission with one variant (torch on one thread: see ``learned.py``)."""
    from maneuver.stack import load_stack

    stack = _stacks.get(job.stack_path)
    if stack is None:
        stack = _stacks[job.stack_path] = load_stack(job.stack_path)
    shortest_paths(job.mission.graph)  # per-graph work stays out of the timing
    result = stack.solve(job.mission, Budget(time_limit=job.time_limit))
    stats = result.stats
    visits = next((stats[c] for c in VISIT_COUNTER if c in stats), "")
    inference = stats.get("inference_seconds")
    if inference is None:
        inference = (stats.get("heuristics") or {}).get("inference_seconds") \
            if isinstance(stats.get("heuristics"), dict) else None
    return {"section": job.section, "graph": job.graph_name, "k": job.k,
            "instance": job.instance, "variant": job.variant, "status": str(result.status),
            "objective": "" if result.objective is None else result.objective,
            "bound": "" if result.bound is None else result.bound,
            "seconds": stats["total_seconds"], "visits": visits,
            "inference_seconds": "" if inference is None else inference}


def _key(row: dict[str, Any]) -> tuple[str, int, int, str]:
    return (row["graph"], int(row["k"]), int(row["instance"]), row["variant"])


def write_stack(folder: Path, graph_name: str, variant: Variant,
                checkpoint: str | None) -> Path:
    """The stack file of ``variant`` on one graph (its model's checkpoint named)."""
    text = f'problem = "itinerary"\ndescription = "bench --guided: {variant.name}"\n\n'
    text += variant.text
    if checkpoint is not None:
        model = "gcn_itinerary_agnostic" if variant.model.startswith("agnostic") \
            else "gcn_itinerary"
        text += f"\n[model]\nname = \"{model}\"\ncheckpoint = {json.dumps(checkpoint)}\n"
    path = folder / graph_name / f"{variant.name}.toml"
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.is_file() or path.read_text() != text:
        path.write_text(text)
    return path


# -- the command ------------------------------------------------------------------------

def _without_absent_models(variants: list[str],
                           parsed: dict[str, Any]) -> tuple[list[str], list[str]]:
    """The variants left when a default graph-agnostic checkpoint is not installed,
    and the lines that say which were skipped (a run without them still measures
    the others)."""
    skipped = []
    for kind, flag in (("agnostic-next", "--agnostic-model"),
                       ("agnostic-value", "--agnostic-value-model")):
        users = [v for v in variants if VARIANT_OF[v].model == kind]
        if users and parsed[kind] is None:
            default = AGNOSTIC_NEXT if kind == "agnostic-next" else AGNOSTIC_VALUE
            skipped.append(f"skipped {', '.join(users)}: no graph-agnostic checkpoint "
                           f"installed ({default}); name one with {flag}")
            variants = [v for v in variants if v not in users]
    return variants, skipped


def run_guided(args: argparse.Namespace, parsed: dict[str, Any], executor: Any) -> int:
    """Offline phase, online phase, report (options already checked)."""
    import torch

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path = args.out / "guided.csv"
    previous = read_rows(csv_path, CSV_FIELDS, key=_key) if args.resume else []
    done = {_key(row) for row in previous}
    graphs = guided_graphs(args, parsed["sizes"])
    variants, skipped = _without_absent_models(list(parsed["variants"]), parsed)
    for line in skipped:
        print(line, file=sys.stderr)
    needed = {VARIANT_OF[v].model for v in variants} & {"next", "value"}
    needed.add("next")  # the per-graph accuracy is reported beside the agnostic one
    jobs: list[GuidedJob] = []
    models: dict[str, GraphModels] = {}
    accuracy: dict[str, dict[str, float]] = {}
    stack_folder = args.out / "stacks"
    for name, graph in graphs.items():
        missions = bench_missions(graph, parsed["counts"], args.sample, args.seed)
        m = prepare_graph_models(name, graph, missions, args, executor, needed)
        models[name] = m
        if m.overlap:
            print(f"guided: {name}: dropping {m.overlap} benchmark instances found in the "
                  "cached training data", file=sys.stderr)
            banned = set(example_keys(_cached_data(args, name, graph)))
        else:
            banned = set()
        accuracy[name] = {"per-graph": next_accuracy(str(m.next_path), False, graph,
                                                     m.validation)}
        if parsed["agnostic-next"] is not None:
            accuracy[name]["agnostic (unseen graph)"] = next_accuracy(
                parsed["agnostic-next"], True, graph, m.validation)
        checkpoints = {"next": str(m.next_path.resolve()), "value": str(m.value_path.resolve()),
                       "agnostic-next": parsed["agnostic-next"],
                       "agnostic-value": parsed["agnostic-value"], None: None}
        for variant in variants:
            spec = VARIANT_OF[variant]
            path = write_stack(stack_folder, name, spec, checkpoints[spec.model])
            for k, ms in missions.items():
                for number, mission in enumerate(ms):  # numbered before any drop
                    if mission_key(mission) in banned:
                        continue
                    if (name, k, number, variant) not in done:
                        jobs.append(GuidedJob(spec.section, name, k, number, variant,
                                              str(path), mission, args.time_limit))
    rows = run_into_csv(executor, run_guided_job, jobs, csv_path, CSV_FIELDS,
                        previous=previous, label="bench itinerary --guided",
                        describe=lambda row: f"{row['variant']} |M|={row['k']}")
    summary = summarize(rows)
    counts = sorted({k for (_, _, k) in summary})
    report_path = args.out / "guided.txt"
    names = list(graphs)
    with report_path.open("w") as report:
        for out in (sys.stdout, report):
            print_report(summary, names, counts, variants, models, accuracy, skipped, out)
    png = plot(summary, names, variants, args.out / "guided.png")
    written = [csv_path, report_path] + ([png] if png else [])
    print(f"\nwrote {', '.join(str(p) for p in written)}"
          + ("" if png else " (no PNG: matplotlib missing)"))
    problems = disagreements(rows)
    for problem in problems:
        print(f"maneuver: error: exact variants disagree: {problem}", file=sys.stderr)
    return 1 if problems else 0
