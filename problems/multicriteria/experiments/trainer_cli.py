"""``maneuver train feasibility``: simulate missions, then train the feasibility MLP and
its logistic-regression baseline (thesis §5.2.1-5.2.2).

Steps, each said on stderr as it runs, then a report on stdout:

1. the terrain: ``--graph FILE`` (node-link JSON whose edges carry ``max_slope``;
   docs/file-formats.md, "Terrain edge attributes") or a generated one of ``--nodes``
   nodes on a ``--side`` metre square (seed ``--seed``);
2. the data in ``--data-dir``
   (:mod:`maneuver.problems.multicriteria.learning.dataset`): ``--batches`` batches of
   ``--missions-per-batch`` random missions under random weathers, run on the executor
   (``--executor``, ``--workers``); a rerun makes only the missing batches, so an
   interrupted generation continues where it stopped (with or without ``--resume``);
3. training (:mod:`maneuver.problems.multicriteria.learning.training`): the
   baseline, then the MLP; the MLP's best checkpoint at ``--out``, the baseline's
   at ``<stem>.logreg.pt``, the resume file at ``<stem>.resume.pt``; ``--resume``
   continues an interrupted MLP training on the same
   data.

Every option is checked before any work starts (one line, exit 2).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from maneuver.batch import check_positive
from maneuver.errors import ConfigError, MissingDependencyError
from maneuver.executors import add_executor_arguments, executor_from_args
from maneuver.outputs import prepare_output_folder
from maneuver.plugins.learning.trainer_checks import (
    check_seed,
    check_threads,
    prepare_training_outputs,
)
from maneuver.plugins.learning.trainer_options import add_training_options

__all__ = ["add_arguments", "run"]

WALKS = ("shortest", "random", "mixed")  # dataset.WALKS, kept here: --help imports no numpy


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Every option of ``maneuver train feasibility`` (defaults shown in ``--help``)."""
    terrain = parser.add_argument_group("terrain")
    terrain.add_argument("--graph", type=Path, default=None, metavar="FILE",
                         help="a node-link JSON terrain whose edges carry max_slope "
                              "(default: a generated terrain)")
    terrain.add_argument("--nodes", type=int, default=300,
                         help="nodes of the generated terrain")
    terrain.add_argument("--side", type=float, default=6000.0, metavar="METRES",
                         help="side of the generated terrain's square")

    data = parser.add_argument_group("training data")
    data.add_argument("--data-dir", type=Path, default=Path("feasibility-data"),
                      metavar="DIR", help="the growing data set (reused and completed by "
                                          "a rerun with the same options)")
    data.add_argument("--batches", type=int, default=200, help="batches of missions")
    data.add_argument("--missions-per-batch", type=int, default=50,
                      help="missions per batch (one job of the executor)")
    data.add_argument("--walk", choices=WALKS, default="mixed",
                      help="mission paths: shortest paths between random nodes, random "
                           "walks, or either with even odds")
    data.add_argument("--max-walk-steps", type=int, default=20,
                      help="longest random walk, in edges")

    model = parser.add_argument_group("models and training")
    model.add_argument("--hidden", default="64,64,32", metavar="LIST",
                       help="widths of the MLP's three hidden layers (4 layers in all)")
    model.add_argument("--dropout", type=float, default=0.1, help="drop rate (thesis: 0.1)")
    add_training_options(model, {"lr": 1e-3, "batch_size": 256, "max_epochs": 30,
                                 "patience": 4},
                         helps={"lr": "Adam learning rate (thesis: 1e-4 with batches of 64)"})
    model.add_argument("--validation-share", type=float, default=0.2,
                       help="share of the missions kept for validation")
    add_training_options(model, {"train_seconds": None, "out": Path("feasibility.pt"),
                                 "resume": False, "device": "cpu", "threads": 1, "seed": 0,
                                 "no_progress": False}, helps={
        "train_seconds": "start no MLP epoch once training has taken this long",
        "out": "the MLP checkpoint (baseline, resume file beside it)",
        "resume": "continue the MLP training of --out from its resume file",
        "seed": "seed of the terrain, missions, weathers, split and weights"})
    add_executor_arguments(parser, default_workers=1)


def _hidden(text: str) -> tuple[int, ...]:
    try:
        widths = tuple(int(part) for part in str(text).split(","))
    except ValueError:
        raise ConfigError("expected three widths separated by commas, e.g. 64,64,32",
                          field="--hidden", value=text) from None
    if len(widths) != 3 or min(widths) < 1:
        raise ConfigError("expected three positive widths (the MLP has 4 layers)",
                          field="--hidden", value=text)
    return widths


def _validate(args: argparse.Namespace) -> tuple[int, ...]:
    """Check every option before any work; returns the hidden widths."""
    for flag in ("nodes", "batches", "missions_per_batch", "max_walk_steps", "batch_size",
                 "max_epochs", "patience"):
        check_positive(getattr(args, flag), "--" + flag.replace("_", "-"), integer=True)
    check_positive(args.train_seconds, "--train-seconds")
    from maneuver.problems.multicriteria.terrain import side_problem

    problem = side_problem(args.side)
    if problem is not None:
        raise ConfigError(problem, field="--side", value=args.side)
    if not 0.0 <= args.dropout < 1.0:
        raise ConfigError("expected a drop rate in [0, 1)", field="--dropout",
                          value=args.dropout)
    if not (args.lr > 0 and math.isfinite(args.lr)):
        raise ConfigError("expected a learning rate > 0", field="--lr", value=args.lr)
    if not 0.0 < args.validation_share < 1.0:
        raise ConfigError("expected a share in (0, 1)", field="--validation-share",
                          value=args.validation_share)
    if args.graph is not None and not args.graph.is_file():
        raise ConfigError("no such terrain file", field="--graph", value=str(args.graph))
    check_seed(args.seed)
    check_threads(args.threads)
    hidden = _hidden(args.hidden)
    from maneuver.plugins.learning.devices import resolve_device

    resolve_device(args.device, source="--device")  # a CUDA device out of reach: one line
    out = Path(args.out)  # the files last: every other option is fine by now
    prepare_training_outputs(out, resume=args.resume,
                             beside=[out.with_name(f"{out.stem}.logreg.pt")])  # logreg_path
    prepare_output_folder(args.data_dir, field="--data-dir")
    return hidden


def run(args: argparse.Namespace, host: Any = None) -> int:
    """Run ``maneuver train feasibility`` (module docstring); exit code 0."""
    try:
        import torch
    except ImportError:
        raise MissingDependencyError("trainer 'feasibility'", "torch", "learn") from None
    hidden = _validate(args)
    from maneuver.problems.multicriteria.learning.dataset import generate_dataset, load_dataset
    from maneuver.problems.multicriteria.learning.training import (
        TrainingOptions,
        train_feasibility,
    )
    from maneuver.problems.multicriteria.terrain import generate_terrain, read_terrain

    torch.set_num_threads(args.threads)
    progress = not args.no_progress
    executor = executor_from_args(args, host, defaults={"progress": False})
    if args.graph is not None:
        terrain, name = read_terrain(args.graph, args.seed), args.graph.name
    else:
        terrain = generate_terrain(args.nodes, args.seed, side=args.side)
        name = f"terrain-{args.nodes}-seed{args.seed}"
    if progress:
        print(f"terrain {name}: {terrain.graph.n} nodes, {terrain.graph.m} edges",
              file=sys.stderr, flush=True)
    generated = generate_dataset(terrain, args.data_dir, batches=args.batches,
                                 missions_per_batch=args.missions_per_batch, seed=args.seed,
                                 walk=args.walk, max_walk_steps=args.max_walk_steps,
                                 executor=executor, progress=progress, terrain_name=name)
    dataset = load_dataset(args.data_dir)
    options = TrainingOptions(hidden=hidden, dropout=args.dropout, lr=args.lr,
                              batch_size=args.batch_size, max_epochs=args.max_epochs,
                              patience=args.patience, seed=args.seed,
                              validation_share=args.validation_share,
                              max_seconds=args.train_seconds, device=args.device)
    summary = {"terrain": name, "terrain_fingerprint": terrain.fingerprint(),
               "data_rows": len(dataset), "data_batches": generated.batches}
    report = train_feasibility(dataset, options, checkpoint_path=args.out,
                               resume=args.resume, progress=progress, data_summary=summary)
    _print_report(generated, report)
    return 0


def _print_report(generated: Any, report: Any) -> None:
    rate = (f", {generated.new_rows} new in {generated.seconds:.1f} s "
            f"({generated.rows_per_second:.0f} rows/s)" if generated.new_batches
            else " (all reused)")
    print(f"data: {generated.rows} rows in {generated.batches} batches at "
          f"{generated.folder}{rate}")
    print(f"split: {report.train_rows} training / {report.validation_rows} validation rows "
          f"(by mission); {report.success_share:.1%} of the rows crossed autonomously "
          f"(majority class: {report.majority_accuracy:.1%} of validation)")
    for part in (report.logreg, report.mlp):
        extra = (f", {part.epochs} epochs ({part.stopped}"
                 + (f", resumed after epoch {part.resumed_from_epoch}"
                    if part.resumed_from_epoch else "") + ")"
                 if part.architecture.startswith("mlp") else "")
        print(f"{part.architecture}: validation accuracy {part.validation_accuracy:.1%} "
              f"(loss {part.validation_loss:.4f}); training loss {part.initial_train_loss:.4f}"
              f" -> {part.train_loss:.4f}; {part.seconds:.1f} s{extra}")
    verdict = "met" if report.gap >= 0.05 else "NOT met"
    print(f"MLP - logistic regression: {100 * report.gap:+.1f} points (target >= +5: "
          f"{verdict}; thesis: 79% vs 71%)")
    written = [p for p in (report.mlp.checkpoint, report.logreg.checkpoint,
                           report.resume_file) if p is not None and Path(p).exists()]
    print("wrote: " + ", ".join(str(p) for p in written))
