"""The options of ``maneuver train itinerary`` and their checks (thesis §3.2.3,
§3.3.3-3.3.5, §4.2.1, §4.3.2): every option is checked here before any work
starts, so that a bad value costs one line and exit code 2, not a half-made data
set (:mod:`.trainer_cli` runs the command)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

from maneuver.batch import check_positive, integer_range
from maneuver.errors import ConfigError
from maneuver.executors import add_executor_arguments
from maneuver.outputs import prepare_output_folder
from maneuver.plugins.learning.trainer_checks import (
    check_seed,
    check_threads,
    prepare_training_outputs,
)
from maneuver.plugins.learning.trainer_options import add_training_options

__all__ = ["ARCHITECTURE_NAMES", "DEFAULT_METHOD", "HEAD_NAMES", "MAX_POLICY_NODES",
           "METHODS", "add_arguments", "validate_arguments"]

METHODS = ("backwards-astar", "teacher", "backwards-astar+teacher", "value-iteration",
           "policy-gradient")
DEFAULT_METHOD = "backwards-astar+teacher"
ARCHITECTURE_NAMES = {"per-graph": "gcn-itinerary", "agnostic": "gcn-itinerary-agnostic"}
HEAD_NAMES = ("next", "first", "value")
#: Largest graph of ``--method policy-gradient`` (its all-pairs distance matrix is read:
#: ``encoding.ALL_PAIRS_MAX_NODES``, kept here so that ``--help`` imports no numpy work).
MAX_POLICY_NODES = 2000


# -- options ---------------------------------------------------------------------------

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Every option of ``maneuver train itinerary`` (defaults shown in ``--help``)."""
    _add_graph_and_data_options(parser)
    _add_method_options(parser)
    _add_model_options(parser)
    add_executor_arguments(parser, default_workers=1)


def _add_graph_and_data_options(parser: argparse.ArgumentParser) -> None:
    """The graphs trained on and how their examples are made."""
    graphs = parser.add_argument_group("graphs")
    graphs.add_argument("--graph", type=Path, action="append", default=[], metavar="FILE",
                        help="a graph file to train on (repeatable; node-link JSON, "
                             "GraphML, edge list)")
    graphs.add_argument("--generated-graphs", type=int, default=None, metavar="N",
                        help="instead of --graph: generate N graphs (for the agnostic "
                             "model)")
    graphs.add_argument("--sizes", default="15,22,30", metavar="LIST",
                        help="node counts of the generated graphs, used in turn")
    graphs.add_argument("--graph-kind", choices=["terrain", "random"], default="terrain",
                        help="kind of generated graph (random: G(n, p) with --graph-p)")
    graphs.add_argument("--graph-p", type=float, default=0.2,
                        help="edge probability of generated random graphs")

    data = parser.add_argument_group("training data")
    data.add_argument("--method", choices=METHODS, default=DEFAULT_METHOD,
                      help="how the labelled examples are made")
    data.add_argument("--data-dir", type=Path, default=None, metavar="DIR",
                      help="keep the data there (teacher shards: resumable generation; "
                           "a backwards A* set is reused by a rerun)")
    data.add_argument("--gamma", type=int, default=5,
                      help="teacher: Algorithm 1 instances per kept (start, dest) pair")
    data.add_argument("--mandatory", default="5-12", metavar="K or LOW-HIGH",
                      help="teacher: the |M| of the Algorithm 1 instances (clipped to "
                           "the graph's n - 2)")
    data.add_argument("--teacher-stack", default="itinerary/bnb", metavar="STACK",
                      help="teacher: the exact stack solving the instances")
    data.add_argument("--teacher-time-limit", type=float, default=3.0, metavar="SECONDS",
                      help="teacher: seconds per instance; instances not proven optimal "
                           "are discarded")
    data.add_argument("--astar-seconds", type=float, default=60.0, metavar="SECONDS",
                      help="backwards A*: total search budget, split over the "
                           "termination states")
    data.add_argument("--max-mandatory", type=int, default=12, metavar="K",
                      help="backwards A*: largest |M| of a generated state")
    data.add_argument("--min-separation", type=int, default=4, metavar="K",
                      help="backwards A*: keep states K planning steps apart (thesis: 4)")


def _add_method_options(parser: argparse.ArgumentParser) -> None:
    """The options of the two methods without a data set (§4.2.1, §4.3.2)."""
    vi = parser.add_argument_group("value iteration (--method value-iteration)")
    vi.add_argument("--vi-steps", type=int, default=20000,
                    help="generated instances (one training step each)")
    vi.add_argument("--vi-window", type=int, default=5000, help="replay window size")
    vi.add_argument("--vi-batch", type=int, default=32, help="batch drawn from the window")
    vi.add_argument("--vi-max-mandatory", type=int, default=6,
                    help="largest |M| of the growing-difficulty generator")
    vi.add_argument("--vi-level-every", type=int, default=1000,
                    help="instances per difficulty level")
    vi.add_argument("--discount", type=float, default=0.9,
                    help="the gamma of Eq. 4.2 (thesis: 0.9)")
    vi.add_argument("--vi-eval-missions", type=int, default=50,
                    help="uniform missions per |M| for the error of V against optima")

    pg = parser.add_argument_group("policy gradient (--method policy-gradient)")
    pg.add_argument("--pg-instances", type=int, default=None, metavar="N",
                    help="stop after N instances in all (resumed runs included); give "
                         "this or --train-seconds")
    pg.add_argument("--pg-window", type=int, default=50000, metavar="PAIRS",
                    help="FIFO window of (sub-instance, next node) pairs (thesis: 50k)")
    pg.add_argument("--pg-steps-per-node", type=float, default=10.0, metavar="X",
                    help="C_t(|M|) = X * |M| Adam steps after each instance (thesis: 10; "
                         "a CPU needs far fewer, e.g. 0.05)")
    pg.add_argument("--pg-mandatory", default="300-700", metavar="K or LOW-HIGH",
                    help="|M| of the uniform training instances, drawn uniformly in the "
                         "range (clipped to the graph's n - 2; LOW >= 2)")
    pg.add_argument("--pg-batch", type=int, default=64, metavar="PAIRS",
                    help="pairs per Adam step, drawn from the window (thesis: 64)")
    pg.add_argument("--pg-save-every", type=int, default=10, metavar="N",
                    help="write the checkpoint, resume file, window and curves every N "
                         "instances (and at the end, and on Ctrl-C)")


def _add_model_options(parser: argparse.ArgumentParser) -> None:
    """The network and the shared training options."""
    model = parser.add_argument_group("model and training")
    model.add_argument("--architecture", choices=list(ARCHITECTURE_NAMES), default=None,
                       help="per-graph (the thesis' model) or agnostic (any graph); "
                            "default: per-graph for one --graph, agnostic otherwise")
    model.add_argument("--head", choices=HEAD_NAMES, default=None,
                       help="next mandatory node (§3.3.2), first node (§3.2) or value "
                            "(§4.2); default next, value for value iteration")
    model.add_argument("--width", type=int, default=100, help="features per GCN layer")
    model.add_argument("--depth", type=int, default=3, help="GCN layers")
    model.add_argument("--dropout", type=float, default=0.1, help="drop rate before the "
                                                                  "output layer")
    add_training_options(model, {
        "lr": 1e-4, "batch_size": 256, "max_epochs": 100, "patience": 5,
        "train_seconds": None, "out": Path("model.pt"), "resume": False, "device": "cpu",
        "threads": 1, "seed": 0, "no_progress": False}, helps={
        "lr": "Adam learning rate",
        "batch_size": "mini-batch size (thesis: 32 on a GPU; on a CPU 256 trains about 3x "
                      "faster per epoch at the same accuracy)",
        "train_seconds": "start no epoch once training has taken this long (policy "
                         "gradient: no instance or gradient step; resumed runs included)",
        "threads": "torch CPU threads (small networks: 1 is fastest on a shared machine)",
        "seed": "seed of graphs, data, split, initial weights and shuffles"})


def _counts(text: str, flag: str) -> list[int]:
    """The mandatory-node counts of ``K`` or ``LOW-HIGH`` (both included)."""
    first, last = integer_range(text, flag, example="3-8")
    return list(range(first, last + 1))


def _sizes(text: str) -> list[int]:
    try:
        sizes = [int(part) for part in str(text).split(",")]
    except ValueError:
        raise ConfigError("expected node counts separated by commas, e.g. 15,22,30",
                          field="--sizes", value=text) from None
    if not sizes or min(sizes) < 3:
        raise ConfigError("every size must be at least 3", field="--sizes", value=text)
    return sizes


def _check_teacher_stack(name: str, host: Any) -> None:
    """The teacher stack exists and is an itinerary stack (one line otherwise)."""
    from maneuver.errors import UnknownComponentError
    from maneuver.stack import resolve_stack

    if host is None:
        from maneuver.plugin_host import build_plugin_host

        host = build_plugin_host()
    try:
        config = resolve_stack(name, host)
    except UnknownComponentError as error:
        raise ConfigError(str(error), field="--teacher-stack") from None
    if config.problem != "itinerary":
        raise ConfigError(f"not an itinerary stack (its problem is {config.problem!r})",
                          field="--teacher-stack", value=name)


def validate_arguments(args: argparse.Namespace, host: Any = None) -> dict[str, Any]:
    """Check every option before any work; returns the parsed values."""
    for flag in ("batch_size", "max_epochs", "patience", "width", "depth", "gamma",
                 "max_mandatory", "min_separation", "vi_steps", "vi_window",
                 "vi_batch", "vi_max_mandatory", "vi_level_every", "vi_eval_missions",
                 "pg_instances", "pg_window", "pg_batch", "pg_save_every"):
        check_positive(getattr(args, flag), "--" + flag.replace("_", "-"), integer=True)
    for flag in ("astar_seconds", "teacher_time_limit", "train_seconds"):
        check_positive(getattr(args, flag), "--" + flag.replace("_", "-"))
    if not (args.pg_steps_per_node > 0 and math.isfinite(args.pg_steps_per_node)):
        raise ConfigError("expected a positive number of steps per mandatory node",
                          field="--pg-steps-per-node", value=args.pg_steps_per_node)
    if args.generated_graphs is not None:
        check_positive(args.generated_graphs, "--generated-graphs", integer=True)
    if not (0.0 <= args.dropout < 1.0):
        raise ConfigError("expected a drop rate in [0, 1)", field="--dropout",
                          value=args.dropout)
    if not (args.lr >= 0 and math.isfinite(args.lr)):
        raise ConfigError("expected a learning rate >= 0", field="--lr", value=args.lr)
    if not (0 < args.discount <= 1):
        raise ConfigError("expected a discount in (0, 1]", field="--discount",
                          value=args.discount)
    if not (0 < args.graph_p <= 1):
        raise ConfigError("expected a probability in (0, 1]", field="--graph-p",
                          value=args.graph_p)
    deltas = _counts(args.mandatory, "--mandatory")
    pg_mandatory = _counts(args.pg_mandatory, "--pg-mandatory")
    if pg_mandatory[0] < 2:
        raise ConfigError("expected LOW >= 2 (an instance of one mandatory node teaches "
                          "no choice)", field="--pg-mandatory", value=args.pg_mandatory)
    sizes = _sizes(args.sizes)
    if args.graph and args.generated_graphs is not None:
        raise ConfigError("give --graph files or --generated-graphs, not both",
                          field="--generated-graphs")
    if not args.graph and args.generated_graphs is None:
        raise ConfigError("no graph: give --graph FILE (repeatable) or --generated-graphs N",
                          field="--graph")
    count = len(args.graph) if args.graph else args.generated_graphs
    policy = args.method == "policy-gradient"
    architecture = args.architecture or ("per-graph" if count == 1 and not policy
                                         else "agnostic")
    if architecture == "per-graph" and count != 1:
        raise ConfigError(f"a per-graph model trains on one graph, got {count}; use "
                          "--architecture agnostic", field="--architecture")
    head = args.head or ("value" if args.method == "value-iteration" else "next")
    if args.method == "value-iteration":
        if head != "value":
            raise ConfigError("value iteration trains the value head", field="--head",
                              value=head)
        if count != 1:
            raise ConfigError("value iteration trains on one graph", field="--graph")
        if args.resume:
            raise ConfigError("value iteration cannot be resumed (its replay window is "
                              "not saved); rerun without --resume", field="--resume")
    if policy:
        _validate_policy_gradient(args, count, architecture, head)
    for path in args.graph:
        if not path.is_file():
            raise ConfigError("no such graph file", field="--graph", value=str(path))
    check_seed(args.seed)
    check_threads(args.threads)
    if args.resume and args.data_dir is None and not policy:
        raise ConfigError("--resume trains on the data of the interrupted run: give "
                          "the --data-dir it used", field="--resume")
    if "teacher" in args.method:
        _check_teacher_stack(args.teacher_stack, host)
    from maneuver.plugins.learning.devices import resolve_device

    resolve_device(args.device, source="--device")
    out = Path(args.out)  # the files last: every other option is fine by now
    window = [out.with_name(f"{out.stem}.window.npz")] if policy else []  # window_path
    prepare_training_outputs(out, resume=args.resume, beside=window)
    if args.data_dir is not None:
        prepare_output_folder(args.data_dir, field="--data-dir")
    return {"deltas": deltas, "sizes": sizes, "architecture": ARCHITECTURE_NAMES[architecture],
            "head": head, "pg_mandatory": (pg_mandatory[0], pg_mandatory[-1])}


def _validate_policy_gradient(args: argparse.Namespace, count: int, architecture: str,
                              head: str) -> None:
    """The options only policy gradient has, and what it refuses."""
    if count != 1:
        raise ConfigError(f"policy gradient trains on one graph, got {count}",
                          field="--graph" if args.graph else "--generated-graphs")
    if architecture != "agnostic":
        raise ConfigError("policy gradient trains the agnostic GCN (per-node readout): a "
                          "per-graph flatten readout on 1000 nodes has 100M weights; use "
                          "--architecture agnostic", field="--architecture",
                          value=architecture)
    if head != "next":
        raise ConfigError("policy gradient trains the next-mandatory head", field="--head",
                          value=head)
    if args.pg_instances is None and args.train_seconds is None:
        raise ConfigError("policy gradient needs a budget: give --pg-instances N or "
                          "--train-seconds SECONDS", field="--pg-instances")
    if args.generated_graphs is not None:
        largest = _sizes(args.sizes)[0]  # one generated graph: the first size
        if largest > MAX_POLICY_NODES:
            raise ConfigError(f"policy gradient reads all-pairs distances: at most "
                              f"{MAX_POLICY_NODES} nodes", field="--sizes", value=args.sizes)
