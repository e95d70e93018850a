"""``maneuver train dtnu``: randomized simulations, then the MPNN of MPNN-TS (thesis
§6.2.4-§6.2.6).

Steps, each said on stderr as it runs, then a final report on stdout:

1. the data: ``--dataset FILE`` (JSON Lines of
   :mod:`maneuver.problems.dtnu.learning.dataset`).  With ``--generate N`` the file is
   first made to hold the examples of DTNUs ``0 ..
   N-1`` by randomized simulations (§6.2.5,
   :func:`maneuver.problems.dtnu.learning.simulations.generate_examples`:
   ``--nu`` explorations of each root child, ``--tau`` seconds each, DTNUs of the
   generator sized by ``--controllables`` / ``--uncontrollables``, drawn from
   ``--seed``), as jobs on ``--executor``; the examples already in the file are kept,
   so an interrupted generation resumes where it stopped.  Without ``--generate`` the
   file must exist;
2. training (:func:`.training.train_model`): 80/20 split, mini-batches of graphs,
   binary cross-entropy on the active nodes, Adagrad at ``1e-4`` (the thesis;
   ``--optimizer adam``), early stopping on the validation loss after
   ``--patience`` epochs; the best checkpoint at ``--out``, the resume file
   (``<stem>.resume.pt``) and the curves (``<stem>.curves.png``) beside it;
   ``--resume`` continues an interrupted training on the same data.

``--threads`` (default 1) is torch's thread count while training: the graphs are
small and on a shared CPU more threads mostly wait for each other.

Every option is checked before any work starts (one line, exit 2).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

from maneuver.batch import check_positive, integer_range
from maneuver.errors import ConfigError, MissingDependencyError
from maneuver.executors import add_executor_arguments, executor_from_args
from maneuver.outputs import prepare_output_file
from maneuver.plugins.learning.trainer_checks import (
    check_seed,
    check_threads,
    prepare_training_outputs,
)
from maneuver.plugins.learning.trainer_options import add_training_options

__all__ = ["add_arguments", "run"]

OPTIMIZERS = ("adagrad", "adam")


# -- options ---------------------------------------------------------------------------


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Every option of ``maneuver train dtnu`` (defaults shown in ``--help``)."""
    data = parser.add_argument_group("training data (randomized simulations, §6.2.5)")
    data.add_argument("--dataset", type=Path, required=True, metavar="FILE",
                      help="the JSON Lines dataset to train on; with --generate, made "
                           "(or completed) first")
    data.add_argument("--generate", type=int, default=None, metavar="N",
                      help="first make FILE hold the examples of N simulated DTNUs "
                           "(resumable: those already there are kept)")
    data.add_argument("--nu", type=int, default=2,
                      help="explorations of each root child (thesis: 25; 2 with a first "
                           "progress-first exploration decides as many children here)")
    data.add_argument("--tau", type=float, default=0.2, metavar="SECONDS",
                      help="seconds of each exploration (thesis: 3; 0.2 gives about 1000 "
                           "DTNUs of 10-20 controllables per hour and worker)")
    data.add_argument("--first-exploration", choices=["progress_first", "random", "guided"],
                      default="progress_first",
                      help="order of each child's first exploration (the others are "
                           "random): the search's progress-first order, random as the "
                           "thesis, or guided by --guide")
    data.add_argument("--guide", type=Path, default=None, metavar="CHECKPOINT",
                      help="incremental training (thesis §7.2): an MPNN checkpoint, trained "
                           "on smaller DTNUs, orders each child's first exploration "
                           "(implies --first-exploration guided)")
    data.add_argument("--guide-depth", type=int, default=15, metavar="X",
                      help="d-OR levels the guide orders (as MPNN-TS-X)")
    data.add_argument("--controllables", default="10-20", metavar="K or LOW-HIGH",
                      help="controllable timepoints of the generated DTNUs")
    data.add_argument("--uncontrollables", default="1-3", metavar="K or LOW-HIGH",
                      help="uncontrollable timepoints of the generated DTNUs")
    data.add_argument("--dynamic-only", action="store_true",
                      help="simulate only DTNUs that the exact strong-controllability "
                           "check proves not strongly controllable (no fixed schedule "
                           "works): the search nodes where guidance is needed")
    add_training_options(data, {"seed": 0}, helps={
        "seed": "seed of the DTNUs, of the split and of the initial weights"})
    add_executor_arguments(data)

    model = parser.add_argument_group("network (thesis §6.2.4.1)")
    model.add_argument("--width", type=int, default=32, help="node features per layer")
    model.add_argument("--layers", type=int, default=5, help="message passing layers")
    model.add_argument("--edge-hidden", type=int, default=128,
                       help="hidden units of each layer's edge network")
    model.add_argument("--no-residual", action="store_true",
                       help="no skip connections between layers")
    model.add_argument("--dropout", type=float, default=0.1,
                       help="drop rate before the output layer (thesis keep rate 0.9)")

    training = parser.add_argument_group("training")
    training.add_argument("--optimizer", choices=OPTIMIZERS, default="adagrad",
                          help="adagrad (the thesis) or adam")
    add_training_options(training, {
        "lr": 1e-4, "batch_size": 32, "max_epochs": 200, "patience": 10, "device": "cpu",
        "threads": 1, "out": Path("mpnn-dtnu.pt"), "resume": False}, helps={
        "lr": "learning rate (thesis: 1e-4 with adagrad)",
        "batch_size": "DTNU graphs per mini-batch",
        "device": "cpu, cuda or cuda:N",
        "threads": "torch threads while training (1 is fastest for these small graphs on "
                   "a shared CPU)",
        "resume": "continue the interrupted training of --out on the same data"})


def _validate(args: argparse.Namespace) -> dict[str, Any]:
    """Every option, before any work (one line per problem, exit 2)."""
    for flag, value in (("--generate", args.generate), ("--nu", args.nu),
                        ("--width", args.width), ("--layers", args.layers),
                        ("--edge-hidden", args.edge_hidden),
                        ("--batch-size", args.batch_size),
                        ("--max-epochs", args.max_epochs), ("--patience", args.patience)):
        check_positive(value, flag, integer=True)
    check_threads(args.threads)
    check_positive(args.tau, "--tau")
    check_positive(args.guide_depth, "--guide-depth", integer=True)
    if args.dynamic_only and args.generate is None:
        raise ConfigError("--dynamic-only chooses the DTNUs simulated: give --generate N too",
                          field="--dynamic-only", value=True)
    if args.guide is not None:
        if args.generate is None:
            raise ConfigError("--guide orders the data generation: give --generate N too",
                              field="--guide", value=str(args.guide))
        if not args.guide.is_file():
            raise ConfigError("no such checkpoint file", field="--guide",
                              value=str(args.guide))
        args.first_exploration = "guided"
    elif args.first_exploration == "guided":
        raise ConfigError("--first-exploration guided needs --guide CHECKPOINT",
                          field="--first-exploration", value="guided")
    workers = getattr(args, "workers", None)
    if workers is not None and workers < 1:
        raise ConfigError("expected at least 1 worker", field="--workers", value=workers)
    if not (args.lr > 0 and math.isfinite(args.lr)):
        raise ConfigError("expected a learning rate > 0", field="--lr", value=args.lr)
    if not 0.0 <= args.dropout < 1.0:
        raise ConfigError("expected a drop rate in [0, 1)", field="--dropout",
                          value=args.dropout)
    check_seed(args.seed)
    controllables = integer_range(args.controllables, "--controllables", low=1,
                                  example="10-20")
    uncontrollables = integer_range(args.uncontrollables, "--uncontrollables", low=0,
                                    example="10-20")
    from maneuver.problems.dtnu.generators import GeneratorConfig

    try:
        sizes = GeneratorConfig(controllables=controllables, uncontrollables=uncontrollables)
    except ValueError as exc:
        raise ConfigError(str(exc), field="--uncontrollables",
                          value=args.uncontrollables) from None
    dataset = Path(args.dataset)
    if dataset.is_dir():
        raise ConfigError("is a folder; expected a JSON Lines dataset file",
                          field="--dataset", value=str(dataset))
    if args.generate is None and not dataset.is_file():
        raise ConfigError("no such dataset file; give --generate N to simulate one",
                          field="--dataset", value=str(dataset))
    from maneuver.plugins.learning.devices import parse_device

    try:
        parse_device(args.device)
    except ValueError:
        raise ConfigError("expected 'cpu', 'cuda' or 'cuda:N'", field="--device",
                          value=args.device) from None
    if args.generate is not None:  # the files last: every other option is fine by now
        prepare_output_file(dataset, field="--dataset")
    prepare_training_outputs(args.out, resume=args.resume)
    return {"sizes": sizes}


# -- the command -----------------------------------------------------------------------


def run(args: argparse.Namespace, host: Any = None) -> int:
    """Run ``maneuver train dtnu`` (see the module docstring); exit code 0."""
    try:
        import torch  # noqa: F401
    except ImportError:
        raise MissingDependencyError("trainer 'dtnu'", "torch", "learn") from None
    parsed = _validate(args)
    from maneuver.plugins.learning.devices import resolve_device

    resolve_device(args.device, source="--device")  # a missing CUDA: before any work
    # built (its name and options checked) even when nothing is generated: a wrong
    # --executor is refused, never ignored
    executor = executor_from_args(args, host, defaults={"progress": False})

    from maneuver.problems.dtnu.learning.dataset import read_dataset
    from maneuver.problems.dtnu.learning.simulations import generate_examples
    from maneuver.problems.dtnu.learning.training import encode_examples, train_model

    generation_seconds = 0.0
    if args.generate is not None:
        print(f"simulating DTNUs 0..{args.generate - 1} into {args.dataset} (nu {args.nu}, "
              f"tau {args.tau:g} s)", file=sys.stderr)
        stats = generate_examples(args.generate, out_path=args.dataset, executor=executor,
                                  seed=args.seed, sizes=parsed["sizes"], nu=args.nu,
                                  tau=args.tau, first_exploration=args.first_exploration,
                                  guide=None if args.guide is None else str(args.guide),
                                  guide_depth=args.guide_depth,
                                  dynamic_only=args.dynamic_only, progress=True)
        generation_seconds = stats.seconds
        print(f"simulations: {stats.line()}", file=sys.stderr)
    dataset = read_dataset(args.dataset)
    started = time.perf_counter()
    examples = sorted(dataset.examples, key=lambda example: example.index)
    encoded = encode_examples(examples)  # in index order: the split ignores file order
    encoding_seconds = time.perf_counter() - started
    print(f"encoded {len(encoded)} DTNUs as graphs in {encoding_seconds:.1f} s",
          file=sys.stderr)
    parameters = dataset.parameters
    hyper = {"width": args.width, "layers": args.layers, "edge_hidden": args.edge_hidden,
             "residual": not args.no_residual, "dropout": args.dropout}
    summary = {"dataset_examples": len(dataset.examples), "nu": parameters.get("nu"),
               "tau": parameters.get("tau"), "generation_seed": parameters.get("seed"),
               "sizes": parameters.get("sizes"),
               "dynamic_only": bool(parameters.get("dynamic_only", False)),
               "generation_seconds": round(generation_seconds, 3)}
    report = train_model(encoded, hyperparameters=hyper, optimizer=args.optimizer,
                         lr=args.lr, batch_size=args.batch_size, max_epochs=args.max_epochs,
                         patience=args.patience, device=args.device, threads=args.threads,
                         seed=args.seed, checkpoint_path=args.out, resume=args.resume,
                         data_summary=summary)
    nodes = report.labelled_nodes
    balance = report.positive_nodes / nodes if nodes else math.nan
    written = [str(p) for p in (report.checkpoint, report.resume_file, report.curves)
               if p is not None]
    print(f"data: {len(dataset.examples)} DTNUs in {args.dataset} ({report.train_examples} "
          f"training, {report.validation_examples} validation, "
          f"{report.dropped_examples} without a labelled child)")
    print(f"labels: {nodes} labelled children, {report.positive_nodes} R-TDC "
          f"({balance:.1%}), {nodes - report.positive_nodes} not")
    print(f"seconds: generation {generation_seconds:.1f}, training {report.seconds:.1f} "
          f"({report.epochs} epochs, {report.seconds_per_epoch_per_1000:.2f} s per epoch "
          f"per 1000 DTNUs), device {report.device}, {args.threads} torch thread(s)")
    print(f"validation (best epoch {report.best_epoch}, {report.stopped}): loss "
          f"{report.best_validation_loss:.4f}, node accuracy {report.node_accuracy:.1%} "
          f"(thesis: 84%), top-1 accuracy {report.top1_accuracy:.1%}")
    print(f"files: {', '.join(written) if written else 'none'}")
    return 0
