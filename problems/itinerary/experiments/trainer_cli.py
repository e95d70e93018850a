"""``maneuver train itinerary``: make training data on graphs and train a GCN (thesis
§3.2.3, §3.3.3-3.3.5, §4.2.1; the graph-agnostic model of §7.2 future work 2).

Steps, each said on stderr as it runs, then a final report on stdout:

1. the graphs: ``--graph FILE`` (repeatable) or ``--generated-graphs N --sizes
   15,22,30 --graph-kind terrain`` (sizes taken in turn, seeds ``--seed + i``);
2. the data, per graph, by ``--method``:

   - ``backwards-astar``: Algorithm 2 from every termination state within
     ``--astar-seconds``.  No solver and fast (measured on a 22-node terrain graph,
     one core: 300k-550k examples in 10 s, every label a proven-optimal next
     mandatory node); one epoch of it gives about 93% validation next-mandatory
     accuracy.  Its weakness: a time-budgeted uniform-cost search pops cheap states
     first, so it holds few long instances with many mandatory nodes, the Algorithm
     1 kind that the benchmarks use (there: 74-79% at ``|M|`` = 9-10);
   - ``teacher``: Algorithm 1 instances (``--gamma`` per kept pair, each ``|M|`` of
     ``--mandatory``, clipped to ``n - 2``) solved by ``--teacher-stack`` within
     ``--teacher-time-limit`` seconds each, split by Lemma 1.  Its cost grows with the
     ``n^2 / 10`` kept pairs and with ``|M|``;
   - ``backwards-astar+teacher`` (the default): both sets, concatenated.  Why: the
     teacher adds exactly the long many-mandatory instances the search lacks, for a
     few seconds more on thesis-sized graphs (22 nodes, ``--gamma 5``, ``|M|`` 5-12:
     1880 instances, all proven optimal, 25k examples in 23 s); measured with the
     same 6 epochs, it gives 93.5% instead of 90.9% next-mandatory accuracy on
     Algorithm 1 sub-instances of another seed, and GCN orders 1.0-3.2% above the
     optimum instead of 1.8-8.5% (mean per ``|M|`` = 5..10);
   - ``value-iteration``: no data set: §4.2.1 trains a value head directly
     (``--vi-*`` options), then the relative error of the learned value against
     exact optima is reported per ``|M|`` (the thesis found it useless past 5);
   - ``policy-gradient``: no data set either: Algorithm 3 (§4.3.2) on one graph
     (:mod:`~maneuver.problems.itinerary.learning.policy_gradient`): uniform
     instances, the GCN's order and a random one both improved by 2-opt, the
     better converged order's pairs into a FIFO window (``--pg-window``),
     ``--pg-steps-per-node`` x ``|M|`` Adam steps on batches of
     ``--pg-batch`` after each instance, until ``--pg-instances`` or
     ``--train-seconds``.  The agnostic GCN (per-node readout) only; the checkpoint,
     resume file, window and curves are written every ``--pg-save-every`` instances
     and on Ctrl-C, and ``--resume`` continues (no ``--data-dir`` needed).

   With ``--data-dir`` the data is kept there per graph (``<fingerprint>/...``):
   teacher shards are written as batches finish and a rerun solves only the
   missing ones; a backwards A* set is reused when its parameters match;
3. training (:func:`~maneuver.problems.itinerary.learning.training.train_model`):
   80/20 split by root instance, Adam,
   early stopping, the best checkpoint at ``--out``, the resume file and curves
   beside it; ``--resume`` continues an interrupted training on the same data, so it
   needs ``--data-dir`` (a time-budgeted search or solve does not make the same
   examples twice).

Every option is checked before any work starts (one line, exit 2;
:mod:`.trainer_arguments`).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path
from typing import Any

from maneuver.errors import ConfigError, MissingDependencyError
from maneuver.executors import executor_from_args
from maneuver.problems.itinerary.experiments.trainer_arguments import (
    MAX_POLICY_NODES,
    add_arguments,
    validate_arguments,
)

__all__ = ["add_arguments", "run"]

# -- the run ---------------------------------------------------------------------------

def _graphs(args: argparse.Namespace, sizes: list[int]) -> list[tuple[str, Any]]:
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.formats.io import read_graph

    if args.graph:
        return [(str(path), read_graph(path)) for path in args.graph]
    out = []
    for i in range(args.generated_graphs):
        n, seed = sizes[i % len(sizes)], args.seed + i
        if args.graph_kind == "terrain":
            graph = generators.terrain_graph(n, seed=seed)
        else:
            graph = generators.random_connected_graph(n, args.graph_p, seed=seed)
        out.append((f"{args.graph_kind}-{n}-seed{seed}", graph))
    return out


def _digest(parameters: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(parameters, sort_keys=True).encode()).hexdigest()[:12]


def _make_data(args: argparse.Namespace, name: str, graph: Any, deltas: list[int],
               executor: Any, progress: bool) -> tuple[Any, dict[str, Any]]:
    """``(ExampleSet, summary)`` of one graph by ``--method``."""
    from maneuver.problems.itinerary.learning.examples import ExampleSet

    folder = None if args.data_dir is None else Path(args.data_dir) / graph.fingerprint()[:16]
    pieces = []
    if args.method in ("backwards-astar", "backwards-astar+teacher"):
        pieces.append(_backwards_astar_data(args, name, graph, executor, progress, folder))
    if args.method in ("teacher", "backwards-astar+teacher"):
        pieces.append(_teacher_data(args, graph, deltas, executor, progress, folder))
    if len(pieces) == 1:
        examples, summary = pieces[0]
    else:
        examples = ExampleSet.concat([p[0] for p in pieces])
        summary = {"source": "+".join(p[1]["source"] for p in pieces),
                   "parts": [p[1] for p in pieces],
                   "seconds": round(sum(p[1]["seconds"] for p in pieces), 3),
                   "reused": any(p[1].get("reused") or p[1].get("shards_reused")
                                 for p in pieces)}
    summary.update({"graph": name, "nodes": graph.n, "examples": len(examples)})
    return examples, summary


def _teacher_data(args: argparse.Namespace, graph: Any, deltas: list[int], executor: Any,
                  progress: bool, folder: Path | None) -> tuple[Any, dict[str, Any]]:
    from maneuver.problems.itinerary.learning.teacher import teacher_examples

    started = time.perf_counter()
    deltas = [d for d in deltas if d <= graph.n - 2] or [max(1, graph.n - 2)]
    made = teacher_examples(graph, gamma=args.gamma, deltas=deltas, seed=args.seed,
                            stack=args.teacher_stack, time_limit=args.teacher_time_limit,
                            executor=executor, progress=progress,
                            out_dir=None if folder is None else folder / "teacher")
    return made.examples, {
        "source": "teacher", "stack": args.teacher_stack,
        "time_limit": args.teacher_time_limit, "gamma": args.gamma,
        "mandatory": [min(deltas), max(deltas)],
        "instances_generated": sum(made.generated.values()),
        "instances_solved": sum(made.solved.values()), "shards_reused": made.shards_reused,
        "examples": len(made.examples), "seconds": round(time.perf_counter() - started, 3)}


def _backwards_astar_data(args: argparse.Namespace, name: str, graph: Any, executor: Any,
                          progress: bool, folder: Path | None) -> tuple[Any, dict[str, Any]]:
    from maneuver.problems.itinerary.learning.backwards_astar import backwards_astar_examples
    from maneuver.problems.itinerary.learning.examples import ExampleSet

    started = time.perf_counter()
    fingerprint = graph.fingerprint()
    parameters = {"seconds": args.astar_seconds, "max_mandatory": args.max_mandatory,
                  "min_separation": args.min_separation, "graph": fingerprint}
    path = None if folder is None else folder / f"backwards-astar-{_digest(parameters)}.npz"
    summary: dict[str, Any] = {"source": "backwards_astar",
                               "seconds_budget": args.astar_seconds,
                               "max_mandatory": args.max_mandatory,
                               "min_separation": args.min_separation}
    if path is not None and path.is_file():
        examples = ExampleSet.load(path, expected_fingerprint=fingerprint)
        summary["reused"] = str(path)
    else:
        stats: dict[str, Any] = {}
        if progress:
            print(f"backwards A* on {name}: {args.astar_seconds:g} s over {graph.n} "
                  "termination states", file=sys.stderr, flush=True)
        examples = backwards_astar_examples(
            graph, seconds=args.astar_seconds, max_mandatory=args.max_mandatory,
            min_separation=args.min_separation, executor=executor, stats=stats,
            progress=progress)
        summary.update({"popped_states": stats.get("popped"),
                        "largest_mandatory": stats.get("max_mandatory"),
                        "complete": stats.get("complete")})
        if path is not None:
            examples.save(path)
    summary.update({"examples": len(examples),
                    "seconds": round(time.perf_counter() - started, 3)})
    return examples, summary


def run(args: argparse.Namespace, host: Any = None) -> int:
    """Run ``maneuver train itinerary`` (see the module docstring); exit code 0."""
    try:
        import torch
    except ImportError:
        raise MissingDependencyError("trainer 'itinerary'", "torch", "learn") from None
    parsed = validate_arguments(args, host)

    torch.set_num_threads(args.threads)
    progress = not args.no_progress
    executor = executor_from_args(args, host, defaults={"progress": False})
    graphs = _graphs(args, parsed["sizes"])
    if args.method == "value-iteration":
        return _run_value_iteration(args, graphs[0], parsed, progress)
    if args.method == "policy-gradient":
        return _run_policy_gradient(args, graphs[0], parsed, progress)
    data, summaries = [], []
    for name, graph in graphs:
        examples, summary = _make_data(args, name, graph, parsed["deltas"], executor,
                                       progress)
        data.append((graph, examples))
        summaries.append(summary)
    from maneuver.problems.itinerary.learning.training import train_model

    hyper = {"width": args.width, "depth": args.depth, "dropout": args.dropout}
    data_summary = {"data": summaries, "data_examples": sum(s["examples"] for s in summaries),
                    "data_seconds": round(sum(s["seconds"] for s in summaries), 3),
                    "method": args.method}
    report = train_model(data, architecture=parsed["architecture"], head=parsed["head"],
                         hyperparameters=hyper, lr=args.lr, batch_size=args.batch_size,
                         max_epochs=args.max_epochs, patience=args.patience,
                         device=args.device, seed=args.seed, checkpoint_path=args.out,
                         resume=args.resume, progress=progress, data_summary=data_summary,
                         max_seconds=args.train_seconds)
    _print_report(report, summaries)
    return 0


def _print_report(report: Any, summaries: list[dict[str, Any]]) -> None:
    for s in summaries:
        reused = " (reused from --data-dir)" if s.get("reused") or s.get("shards_reused") \
            else ""
        print(f"data: {s['examples']} {s['source']} examples on {s['graph']} "
              f"({s['nodes']} nodes) in {s['seconds']:.1f} s{reused}")
        for part in s.get("parts", []):
            print(f"  {part['source']}: {part['examples']} examples in "
                  f"{part['seconds']:.1f} s")
    label = {"next": "next-mandatory", "first": "first-node"}.get(report.head)
    print(f"training: {report.architecture}, head {report.head}, {report.epochs} epochs "
          f"({report.stopped}"
          + (f", resumed after epoch {report.resumed_from_epoch}"
             if report.resumed_from_epoch else "")
          + f"), {report.seconds:.1f} s ({report.seconds_per_epoch:.1f} s/epoch), "
          f"{report.train_examples} training / {report.validation_examples} validation "
          f"examples ({report.dropped_examples} with one choice left out), "
          f"device {report.device}")
    if label:
        print(f"validation {label} accuracy {report.best_validation_accuracy:.1%} "
              f"(loss {report.best_validation_loss:.4f}, epoch {report.best_epoch}; "
              "target >= 90%)")
        if report.validation_accuracy_by_size:
            parts = [f"{k}: {acc:.1%} ({count})" for k, (count, acc)
                     in report.validation_accuracy_by_size.items()]
            print("  by remaining |M| (examples): " + ", ".join(parts))
    else:
        print(f"validation value loss (MSE of cost / {report.value_scale or 'scale'}) "
              f"{report.best_validation_loss:.5f} (epoch {report.best_epoch})")
    written = [p for p in (report.checkpoint, report.resume_file) if p is not None]
    written += [report.curves] if report.curves is not None else []
    print("wrote: " + ", ".join(str(p) for p in written)
          + ("" if report.curves is not None else " (no curves PNG: matplotlib missing)"))


def _run_value_iteration(args: argparse.Namespace, named: tuple[str, Any],
                         parsed: dict[str, Any], progress: bool) -> int:
    """§4.2.1 on one graph, then the error of V against exact optima per |M|."""
    from maneuver.plugins.learning.checkpoints import training_summary
    from maneuver.problems.itinerary.generators import uniform_instances
    from maneuver.problems.itinerary.learning.value_iteration import (
        DifficultySchedule,
        run_value_iteration,
        value_errors_by_size,
    )
    from maneuver.problems.itinerary.learning.value_model import GcnValueModel

    name, graph = named
    model = GcnValueModel(graph, architecture=parsed["architecture"],
                          hyperparameters={"width": args.width, "depth": args.depth,
                                           "dropout": args.dropout},
                          lr=args.lr, device=args.device, seed=args.seed)
    schedule = DifficultySchedule(max_mandatory=args.vi_max_mandatory,
                                  level_every=args.vi_level_every)
    history = run_value_iteration(graph, model, steps=args.vi_steps, window=args.vi_window,
                                  batch=args.vi_batch, gamma=args.discount, seed=args.seed,
                                  progress=progress, schedule=schedule,
                                  deadline=None if args.train_seconds is None
                                  else time.monotonic() + args.train_seconds)
    largest = min(args.vi_max_mandatory + 2, graph.n - 2)
    missions = []
    for k in range(1, largest + 1):
        missions += uniform_instances(graph, args.vi_eval_missions, k, seed=args.seed + 7919 * k)
    errors = value_errors_by_size(graph, model, missions, progress=progress)
    summary = training_summary(
        instances=len(history), seconds=round(history.seconds, 3), seed=args.seed,
        steps=model.steps, method="value_iteration", target="value", graph=name,
        discount=args.discount, window=args.vi_window, batch=args.vi_batch,
        max_mandatory=args.vi_max_mandatory, device=str(model.device),
        relative_error_by_size={str(k): e.mean for k, e in errors.items()})
    path = model.save(args.out, summary)
    print(f"value iteration on {name} ({graph.n} nodes): {len(history)} instances, "
          f"{model.steps} training steps, {history.seconds:.1f} s ({history.stopped}), "
          f"device {model.device}, discount {args.discount:g}")
    print("relative error of V against exact optima (uniform missions):")
    print("  |M|  missions  mean     median   worst")
    for k, e in errors.items():
        print(f"  {k:>3}  {e.count:>8}  {e.mean:>7.1%}  {e.median:>7.1%}  {e.worst:>7.1%}")
    print(f"wrote: {path}")
    return 0


def _run_policy_gradient(args: argparse.Namespace, named: tuple[str, Any],
                         parsed: dict[str, Any], progress: bool) -> int:
    """Algorithm 3 (§4.3.2) on one graph; a report on stdout."""
    from maneuver.problems.itinerary.learning.policy_gradient import (
        PolicyGradientConfig,
        train_policy_gradient,
    )

    name, graph = named
    if graph.n > MAX_POLICY_NODES:
        raise ConfigError(f"policy gradient reads all-pairs distances: at most "
                          f"{MAX_POLICY_NODES} nodes, the graph has {graph.n}",
                          field="--graph", value=name)
    if graph.n < 4:
        raise ConfigError(f"policy gradient needs a graph of at least 4 nodes (start, "
                          f"dest, 2 mandatory), the graph has {graph.n}", field="--graph",
                          value=name)
    low, high = parsed["pg_mandatory"]
    config = PolicyGradientConfig(
        mandatory=(low, high), window=args.pg_window, steps_per_node=args.pg_steps_per_node,
        batch=args.pg_batch, lr=args.lr, seed=args.seed,
        hyperparameters={"width": args.width, "depth": args.depth, "dropout": args.dropout},
        save_every=args.pg_save_every, max_instances=args.pg_instances,
        max_seconds=args.train_seconds, device=args.device)
    if progress:
        clipped = min(high, graph.n - 2)
        print(f"policy gradient on {name} ({graph.n} nodes): |M| {min(low, clipped)}-"
              f"{clipped}, window {args.pg_window}, {args.pg_steps_per_node:g} x |M| steps "
              f"of batch {args.pg_batch} per instance", file=sys.stderr, flush=True)
    report = train_policy_gradient(graph, config, checkpoint_path=args.out,
                                   resume=args.resume, graph_name=name, progress=progress)
    history = report.history
    share = report.gcn_better_share
    print(f"policy gradient on {name} ({graph.n} nodes): {report.instances} instances"
          + (f" ({report.instances - report.resumed_from} this run, resumed after "
             f"{report.resumed_from})" if report.resumed_from else "")
          + f", {report.steps} Adam steps, {report.seconds:.1f} s ({report.stopped}), "
          f"window {report.window} pairs, device {report.device}")
    if report.pending_steps:
        print(f"the last instance has {report.pending_steps} of its steps left (time "
              "limit): --resume does them first")
    if report.instances:
        last = history[-20:]
        print(f"2-opt from the GCN order beat 2-opt from a random order on "
              f"{report.gcn_better} of {report.instances} instances ({share:.0%}; ties "
              f"{report.ties})" + (f"; last {len(last)}: "
                                   f"{sum(r['gcn_better'] for r in last) / len(last):.0%}"
                                   if last else ""))
    if history:
        per_minute = 60 * len(history) / max(sum(r["seconds"] for r in history), 1e-9)
        print(f"{per_minute:.2f} instances per minute; mean loss of the last instance "
              f"{history[-1]['loss']:.3f}")
    written = [p for p in (report.checkpoint, report.resume_file, report.window_file,
                           report.curves) if p is not None]
    print("wrote: " + ", ".join(str(p) for p in written)
          + ("" if report.curves is not None else " (no curves PNG)"))
    return 0
