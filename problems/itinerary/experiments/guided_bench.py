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
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.batch import check_positive, read_rows, run_into_csv
from maneuver.budget import Budget
from maneuver.errors import ConfigError, MissingDependencyError, ModelError
from maneuver.plotting import pyplot_or_none
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.experiments.table_cells import format_count
from maneuver.problems.itinerary.experiments.thesis_figures import (
    GUIDED_GRAPHS,
    TABLE_3_2,
    TABLE_3_3,
    THESIS_BNB_TABLES,
)
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths
from maneuver.result import Status

__all__ = ["CSV_FIELDS", "VARIANTS", "add_guided_arguments", "check_guided_arguments",
           "drop_overlapping", "overlap_count", "run_guided"]

GUIDED_COUNTS: tuple[int, ...] = tuple(range(5, 13))
#: The benchmark's Algorithm 1 seed is ``--seed`` plus this; the teacher's is ``--seed``.
BENCH_SEED_OFFSET = 100_003
AGNOSTIC_NEXT = "package:maneuver.problems.itinerary.learning/gcn-agnostic.pt"
AGNOSTIC_VALUE = "package:maneuver.problems.itinerary.learning/gcn-agnostic-value.pt"
TEACHER_STACK = "itinerary/bnb"
TEACHER_TIME_LIMIT = 3.0

CSV_FIELDS = ("section", "graph", "k", "instance", "variant", "status", "objective", "bound",
              "seconds", "visits", "inference_seconds")

#: Which counter stands for the search effort (B&B nodes, A* states, MIP nodes).
VISIT_COUNTER = ("nodes", "states_expanded", "mip_nodes", "states")


@dataclass(frozen=True)
class Variant:
    """One measured configuration: its section, the stack it builds, the model it
    needs (``None``, ``"next"``/``"value"`` per graph, ``"agnostic-next"``/
    ``"agnostic-value"``), and its reference in the thesis."""

    name: str
    section: str
    model: str | None
    text: str


_BNB = '[solver]\nname = "bnb"\n\n[bound]\nname = "zeta"\n'
_FLOW = '[solver]\nname = "flow"\nprobing = "{probing}"\n\n[backend]\nname = "highs"\n'
_GCN_ORDER = '\n[[heuristics]]\nname = "gcn_order"\n'
_NN2OPT = '\n[[heuristics]]\nname = "nearest_neighbour_two_opt"\n'
_ASTAR = '[solver]\nname = "astar"\nheuristic = "mst"\n'
_ASTAR_GUIDED = '[solver]\nname = "astar_guided"\n\n[[heuristics]]\nname = "gcn_value"\n'

VARIANTS: tuple[Variant, ...] = (
    Variant("bnb-plain", "bnb", None, _BNB),
    Variant("bnb+nn2opt", "bnb", None, _BNB + _NN2OPT),
    Variant("bnb+gcn", "bnb", "next", _BNB + _GCN_ORDER),
    Variant("bnb+gcn-agnostic", "bnb", "agnostic-next", _BNB + _GCN_ORDER),
    Variant("flow", "flow", None, _FLOW.format(probing="none")),
    Variant("flow+nn2opt", "flow", None, _FLOW.format(probing="incumbent") + _NN2OPT),
    Variant("flow+gcn", "flow", "next", _FLOW.format(probing="incumbent") + _GCN_ORDER),
    Variant("flow+gcn-probe", "flow", "next", _FLOW.format(probing="first_node") + _GCN_ORDER),
    Variant("flow+gcn-agnostic", "flow", "agnostic-next",
            _FLOW.format(probing="incumbent") + _GCN_ORDER),
    Variant("astar", "astar", None, _ASTAR),
    Variant("astar+gcn", "astar", "value", _ASTAR_GUIDED),
    Variant("astar+gcn-agnostic", "astar", "agnostic-value", _ASTAR_GUIDED),
)
VARIANT_OF = {v.name: v for v in VARIANTS}
SECTION_TITLES = {
    "bnb": "B&B (thesis Tables 3.5-3.6 layout): avg nodes and seconds of proven optima",
    "flow": "flow model with and without probing (thesis Tables 3.2-3.3 layout)",
    "astar": "A* with MST h vs A* with a learned h (thesis §3.3.5, §4.2)",
}
#: Our best non-learned variant of each section: what a learned one must beat.
BEST_PLAIN = {"bnb": "bnb+nn2opt", "flow": "flow+nn2opt", "astar": "astar"}


# -- options --------------------------------------------------------------------------

def add_guided_arguments(parser: argparse.ArgumentParser) -> None:
    """The options only ``--guided`` reads (``--time-limit``, ``--seed``, ``--out``,
    ``--resume`` and the executor's are the bench's own)."""
    group = parser.add_argument_group("guided benchmark (--guided)")
    group.add_argument("--guided", action="store_true",
                       help="run the learned-guidance tables instead of A/B (trains a "
                            "per-graph GCN per graph first, cached in --out/models)")
    group.add_argument("--sample", type=int, default=10,
                       help="--guided: Algorithm 1 instances per |M| = 5..12 per graph")
    group.add_argument("--train-seconds", type=float, default=180.0,
                       help="--guided: training budget of each per-graph model")
    group.add_argument("--astar-seconds", type=float, default=10.0,
                       help="--guided: backwards A* data budget per graph")
    group.add_argument("--gamma", type=int, default=5,
                       help="--guided: teacher instances per kept (start, dest) pair")
    group.add_argument("--guided-sizes", default="22,23", metavar="LIST",
                       help="--guided: node counts of the terrain graphs (thesis G3, G4)")
    group.add_argument("--guided-counts", default="5-12", metavar="LOW-HIGH",
                       help="--guided: the |M| measured")
    group.add_argument("--variants", default=",".join(v.name for v in VARIANTS),
                       help="--guided: the variants measured")
    group.add_argument("--width", type=int, default=100,
                       help="--guided: features per GCN layer of the per-graph models")
    group.add_argument("--agnostic-model", default=None, metavar="CHECKPOINT",
                       help="--guided: the graph-agnostic next-mandatory model (default "
                            "the packaged one; skipped with a line when absent)")
    group.add_argument("--agnostic-value-model", default=None, metavar="CHECKPOINT",
                       help="--guided: the graph-agnostic value model (default packaged)")


def _range(text: str, flag: str) -> list[int]:
    low, sep, high = str(text).partition("-")
    try:
        values = (int(low), int(high)) if sep else (int(low), int(low))
    except ValueError:
        raise ConfigError("expected K or LOW-HIGH, e.g. 5-12", field=flag, value=text) from None
    if values[0] < 1 or values[1] < values[0]:
        raise ConfigError("expected 1 <= LOW <= HIGH", field=flag, value=text)
    return list(range(values[0], values[1] + 1))


def _names(text: str) -> list[str]:
    return [s.strip() for s in str(text).split(",") if s.strip()]


def guided_sizes(args: argparse.Namespace) -> list[int]:
    """The node counts of ``--guided-sizes`` (each at least 4)."""
    try:
        sizes = [int(s) for s in _names(args.guided_sizes)]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 4 or len(set(sizes)) != len(sizes):
        raise ConfigError("expected distinct node counts >= 4, e.g. 22,23",
                          field="--guided-sizes", value=args.guided_sizes)
    return sizes


def check_guided_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """Refuse a bad ``--guided`` option before any work (one-line ``ConfigError``)."""
    check_positive(args.sample, "--sample", integer=True)
    check_positive(args.gamma, "--gamma", integer=True)
    check_positive(args.width, "--width", integer=True)
    check_positive(args.train_seconds, "--train-seconds")
    check_positive(args.astar_seconds, "--astar-seconds")
    sizes = guided_sizes(args)
    counts = _range(args.guided_counts, "--guided-counts")
    variants = _names(args.variants)
    unknown = [v for v in variants if v not in VARIANT_OF]
    if not variants or unknown:
        raise ConfigError(f"unknown variant {unknown[0] if unknown else ''!r}; known: "
                          f"{', '.join(VARIANT_OF)}", field="--variants", value=args.variants)
    try:
        import torch  # noqa: F401
    except ImportError:
        raise MissingDependencyError("bench itinerary --guided", "torch", "learn") from None
    agnostic = {}
    for flag, given, default in (("--agnostic-model", args.agnostic_model, AGNOSTIC_NEXT),
                                 ("--agnostic-value-model", args.agnostic_value_model,
                                  AGNOSTIC_VALUE)):
        agnostic[flag] = _agnostic_location(flag, given, default)
    return {"sizes": sizes, "counts": counts, "variants": variants,
            "agnostic-next": agnostic["--agnostic-model"],
            "agnostic-value": agnostic["--agnostic-value-model"]}


def _agnostic_location(flag: str, given: str | None, default: str) -> str | None:
    """The checkpoint to use; ``None`` when the default one is not installed (an
    explicitly named one that does not exist is refused)."""
    from maneuver.plugins.learning.locations import resolve_checkpoint

    location = given or default
    try:
        found = resolve_checkpoint(location)
    except ModelError as error:
        if given is None:
            return None
        raise ConfigError(str(error), field=flag, value=given) from None
    return location if location.startswith("package:") else str(Path(str(found)).resolve())


# -- instances and the overlap check ----------------------------------------------------

def guided_graphs(args: argparse.Namespace, sizes: list[int]) -> dict[str, Graph]:
    """The terrain graphs (seeded ``--seed``, like table A's), named ``terrain-<n>``."""
    return {f"terrain-{n}": generators.terrain_graph(n, seed=args.seed) for n in sizes}


def instance_key(start: int, dest: int, mandatory: Any) -> tuple[int, int, frozenset[int]]:
    """An instance as the overlap check compares it: node indices, mandatory set
    without the start and destination (visited anyway)."""
    nodes = frozenset(int(m) for m in mandatory) - {int(start), int(dest)}
    return int(start), int(dest), nodes


def mission_key(mission: Mission) -> tuple[int, int, frozenset[int]]:
    return instance_key(mission.start_index, mission.dest_index, mission.required_indices)


def example_keys(examples: Any) -> list[tuple[int, int, frozenset[int]]]:
    """The instance of every training example (``(current, dest, mandatory)``)."""
    return [instance_key(c, d, np.flatnonzero(m))
            for c, d, m in zip(examples.current, examples.dest, examples.mandatory,
                               strict=True)]


def overlap_count(examples: Any, missions: list[Mission]) -> int:
    """How many of ``missions`` appear as a training example of ``examples``."""
    keys = set(example_keys(examples))
    return sum(1 for mission in missions if mission_key(mission) in keys)


def drop_overlapping(examples: Any, missions: list[Mission]) -> tuple[Any, int]:
    """``examples`` without those equal to a benchmark mission, and how many went."""
    banned = {mission_key(m) for m in missions}
    keep = np.array([key not in banned for key in example_keys(examples)], dtype=bool)
    return examples.subset(np.flatnonzero(keep)), int((~keep).sum())


def _pick(missions: list[Mission], count: int, seed: int) -> list[Mission]:
    if len(missions) <= count:
        return missions
    chosen = np.random.default_rng(seed).choice(len(missions), size=count, replace=False)
    return [missions[i] for i in sorted(chosen)]


def bench_missions(graph: Graph, counts: list[int], sample: int,
                   seed: int) -> dict[int, list[Mission]]:
    """``sample`` Algorithm 1 instances per ``|M|`` (clipped to ``n - 2``), of the
    benchmark seed (never the teacher's)."""
    out = {}
    paths = shortest_paths(graph)
    for k in counts:
        if k > graph.n - 2:
            continue
        bench_seed = seed + BENCH_SEED_OFFSET + k
        missions = generators.algorithm1_instances(graph, gamma=1, delta=k, seed=bench_seed,
                                                   sp=paths)
        out[k] = _pick(missions, sample, bench_seed)
    return out


# -- the offline phase ------------------------------------------------------------------

@dataclass
class GraphModels:
    """The per-graph models of one graph and what the report says of them."""

    next_path: Path
    value_path: Path
    data_examples: int
    data_seconds: float
    dropped_from_training: int
    overlap: int
    notes: list[str]
    next_accuracy: float
    value_loss: float
    train_seconds: dict[str, float]
    validation: Any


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
    from maneuver.problems.itinerary.learning.models import (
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


def summarize(rows: list[dict[str, Any]]) -> dict[tuple[str, str, int], dict[str, Any]]:
    """Per (graph, variant, k): solved (proven optimal), count, mean seconds/visits of
    proven solves, and for A* the mean relative excess of the cost found."""
    optimum: dict[tuple[str, int, int], float] = {}
    for row in rows:
        if row["status"] == Status.OPTIMAL.value:
            optimum[(row["graph"], int(row["k"]), int(row["instance"]))] = float(row["objective"])
    groups: dict[tuple[str, str, int], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(row["graph"], row["variant"], int(row["k"]))].append(row)
    summary = {}
    for key, members in groups.items():
        proven = [r for r in members if r["status"] == Status.OPTIMAL.value]
        found = [r for r in members if r["objective"] not in ("", None)]
        excess = []
        for r in found:
            best = optimum.get((r["graph"], int(r["k"]), int(r["instance"])))
            if best is not None and best > 0:
                excess.append(float(r["objective"]) / best - 1)
        chosen = proven if key[1] not in ("astar+gcn", "astar+gcn-agnostic") else found
        seconds = [float(r["seconds"]) for r in chosen]
        visits = [float(r["visits"]) for r in chosen if r["visits"] not in ("", None)]
        summary[key] = {
            "count": len(members), "solved": len(proven), "found": len(found),
            "mean_seconds": statistics.fmean(seconds) if seconds else None,
            "mean_visits": statistics.fmean(visits) if visits else None,
            "mean_excess": statistics.fmean(excess) if excess else None,
            "optimal_found": sum(1 for e in excess if e <= 1e-9),
            "total_seconds": sum(float(r["seconds"]) for r in members),
        }
    return summary


def disagreements(rows: list[dict[str, Any]]) -> list[str]:
    """Instances on which two proven-optimal variants report different costs."""
    seen: dict[tuple[str, int, int], tuple[str, float]] = {}
    problems = []
    for row in rows:
        if row["status"] != Status.OPTIMAL.value:
            continue
        key = (row["graph"], int(row["k"]), int(row["instance"]))
        value = float(row["objective"])
        if key in seen and not math.isclose(value, seen[key][1], rel_tol=1e-7, abs_tol=1e-6):
            problems.append(f"{key}: {row['variant']} says {value}, {seen[key][0]} says "
                            f"{seen[key][1]}")
        seen.setdefault(key, (row["variant"], value))
    return problems


# -- the report -------------------------------------------------------------------------

def _seconds(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value * 1000:.1f}ms" if value < 1 else f"{value:.2f}s"


def _thesis(value: object) -> str:
    if value is None:
        return "-"
    return f"{value:g}s" if isinstance(value, float | int) else str(value)


def print_report(summary: dict, graphs: list[str], counts: list[int], variants: list[str],
                 models: dict[str, GraphModels], accuracy: dict[str, dict[str, float]],
                 skipped: list[str], out: Any) -> None:
    """Every section, ours beside the thesis, then the verdicts."""
    width = 11
    for line in skipped:
        print(line, file=out)
    print("\nOffline phase (per-graph models; benchmark instances of another seed)", file=out)
    for name in graphs:
        m = models.get(name)
        if m is None:
            continue
        acc = accuracy.get(name, {})
        print(f"  {name}: {m.data_examples} training examples ({m.data_seconds:.0f} s to "
              f"make; {m.dropped_from_training} equal to a benchmark instance removed before "
              f"training), benchmark instances found in the training data: {m.overlap}",
              file=out)
        parts = [f"{label} {value:.1%}" for label, value in acc.items()
                 if not math.isnan(value)]
        trained = ", ".join(f"{h} {s:.0f} s" for h, s in m.train_seconds.items())
        print(f"    next-mandatory validation accuracy: {', '.join(parts) or '-'}"
              f" (thesis G3 91%, G4 89%); training {trained or 'reused'}", file=out)
    for section in ("bnb", "flow", "astar"):
        names = [v for v in variants if VARIANT_OF[v].section == section]
        if not names:
            continue
        print(f"\n{SECTION_TITLES[section]}", file=out)
        for graph in graphs:
            thesis_name = GUIDED_GRAPHS.get(graph)
            print(f"{graph}" + (f" (thesis {thesis_name})" if thesis_name else "")
                  + "   |M| ->" + "".join(f"{k:>{width}}" for k in counts), file=out)
            for variant in names:
                cells = [summary.get((graph, variant, k)) for k in counts]
                if not any(cells):
                    continue
                _print_variant(section, variant, cells, width, out)
            if section in ("bnb", "astar") and thesis_name in THESIS_BNB_TABLES:
                table = THESIS_BNB_TABLES[thesis_name]
                for row, (visits, secs) in table.items():
                    if (row == "A*, h=MST") != (section == "astar"):
                        continue
                    by_k = dict(zip((5, 7, 9, 11, 12), zip(visits, secs, strict=True),
                                    strict=True))
                    unit = "states" if section == "astar" else "nodes"
                    print(f"  {'thesis ' + row + ' ' + unit:<26}"
                          + "".join(f"{by_k[k][0] if k in by_k else '':>{width}}"
                                    for k in counts), file=out)
                    print(f"  {'thesis ' + row + ' time':<26}"
                          + "".join(f"{_thesis(by_k[k][1]) if k in by_k else '':>{width}}"
                                    for k in counts), file=out)
        if section == "flow":
            print("  thesis Table 3.2 (CP vs GCN+CP, 3 s time-out, instances solved of "
                  "|M| = 3/5/7/9):", file=out)
            for bench, rows in TABLE_3_2.items():
                print(f"    {bench}: " + "; ".join(f"{r} {'/'.join(map(str, v))}"
                                               for r, v in rows.items()), file=out)
            print("  thesis Table 3.3 (B1 / B2): " + "; ".join(
                f"{what}: " + ", ".join(f"{r} {'/'.join(map(str, v))}" for r, v in rows.items())
                for what, rows in TABLE_3_3.items()), file=out)
    for line in verdicts(summary, graphs, counts, variants):
        print(line, file=out)


def _print_variant(section: str, variant: str, cells: list, width: int, out: Any) -> None:
    def fmt(cell: dict | None, what: str) -> str:
        if cell is None:
            return ""
        if what == "solved":
            return f"{cell['solved']}/{cell['count']}"
        if what == "visits":
            return format_count(cell["mean_visits"])
        if what == "excess":
            return "-" if cell["mean_excess"] is None else f"+{cell['mean_excess']:.1%}"
        return _seconds(cell["mean_seconds"])

    learned_astar = section == "astar" and "gcn" in variant
    lines = [("proven/run", "solved")] if not learned_astar else [("cost vs opt", "excess")]
    lines += [("states" if section == "astar" else "MIP nodes" if section == "flow"
               else "nodes", "visits"), ("time", "seconds")]
    print(f"  {variant}", file=out)
    for label, what in lines:
        print(f"    {label:<24}" + "".join(f"{fmt(c, what):>{width}}" for c in cells), file=out)


def _compare(pairs: list[tuple[dict, dict]]) -> tuple[str, bool | None]:
    """``(text, pays)`` of a learned variant against another over the same |M|:
    proven counts, total seconds, node ratio; pays when it proves more, or as many
    at least 10% faster (``None``: no clear difference)."""
    ours_solved = sum(a["solved"] for a, _ in pairs)
    theirs_solved = sum(b["solved"] for _, b in pairs)
    ours = sum(a["total_seconds"] for a, _ in pairs)
    theirs = sum(b["total_seconds"] for _, b in pairs)
    both = [(a["mean_visits"], b["mean_visits"]) for a, b in pairs
            if a["mean_visits"] is not None and b["mean_visits"] is not None]
    ratio = sum(b for _, b in both) / sum(a for a, _ in both) \
        if both and sum(a for a, _ in both) > 0 else None
    if ratio is None:
        nodes = ""
    elif abs(ratio - 1) < 0.01:
        nodes = ", same nodes"
    else:
        nodes = f", {ratio:.2f}x fewer nodes" if ratio > 1 else f", {1 / ratio:.2f}x more nodes"
    text = f"proven {ours_solved} vs {theirs_solved}, {ours:.2f} s vs {theirs:.2f} s{nodes}"
    if ours_solved != theirs_solved:
        return text, ours_solved > theirs_solved
    if ours < 0.9 * theirs:
        return text, True
    if ours > 1.1 * theirs:
        return text, False
    return text, None


VERDICT_WORDS = {True: "PAYS", False: "does NOT pay", None: "no clear difference (within 10%)"}
#: The unguided variant of each section (the thesis' baseline).
PLAIN = {"bnb": "bnb-plain", "flow": "flow", "astar": "astar"}


def verdicts(summary: dict, graphs: list[str], counts: list[int],
             variants: list[str]) -> list[str]:
    """Where guidance pays and where it does not: each learned variant against the
    unguided one of its section (the thesis' comparison) and against the best
    non-learned one (the verdict), over the |M| both measured, inference counted."""
    lines = ["\nWhere guidance pays (learned variant vs the unguided one, then vs our best "
             "non-learned one; same instances, totals over |M|, GCN inference counted):"]
    for variant in variants:
        spec = VARIANT_OF[variant]
        if spec.model is None:
            continue
        for graph in graphs:
            if spec.section == "astar":
                base = PLAIN["astar"]
                pairs = [(summary.get((graph, variant, k)), summary.get((graph, base, k)))
                         for k in counts]
                pairs = [(a, b) for a, b in pairs if a and b]
                if not pairs:
                    continue
                excess = [a["mean_excess"] for a, _ in pairs if a["mean_excess"] is not None]
                if not excess:
                    lines.append(f"  {variant} on {graph}: no walk found")
                    continue
                ours = sum(a["total_seconds"] for a, _ in pairs)
                theirs = sum(b["total_seconds"] for _, b in pairs)
                found = sum(a["optimal_found"] for a, _ in pairs)
                runs = sum(a["count"] for a, _ in pairs)
                pays = ours < 0.9 * theirs and found == runs
                lines.append(
                    f"  {variant} on {graph}: optimal cost on {found}/{runs} (never proven), "
                    f"mean excess {statistics.fmean(excess):+.2%}, {ours:.2f} s vs "
                    f"{theirs:.2f} s for {base} (proven optimal): "
                    + ("PAYS" if pays else "does NOT pay"))
                continue
            parts = []
            verdict: bool | None = None
            for base in dict.fromkeys((PLAIN[spec.section], BEST_PLAIN[spec.section])):
                if base not in variants:
                    continue
                pairs = [(summary.get((graph, variant, k)), summary.get((graph, base, k)))
                         for k in counts]
                pairs = [(a, b) for a, b in pairs if a and b]
                if pairs:
                    text, verdict = _compare(pairs)
                    parts.append(f"vs {base}: {text}")
            if parts:
                lines.append(f"  {variant} on {graph}: " + "; ".join(parts) + " -> "
                             + VERDICT_WORDS[verdict]
                             + f" (against {parts[-1].split(':')[0][3:]})")
    if len(lines) == 1:
        lines.append("  (no learned variant measured)")
    return lines


def plot(summary: dict, graphs: list[str], variants: list[str], path: Path) -> Path | None:
    """Mean seconds per |M| per variant, one panel per section (``None`` without
    matplotlib or data)."""
    plt = pyplot_or_none()
    if plt is None or not summary:
        return None
    sections = [s for s in ("bnb", "flow", "astar")
                if any(VARIANT_OF[v].section == s for v in variants)]
    figure, axes = plt.subplots(1, len(sections), figsize=(5 * len(sections), 4.2),
                                squeeze=False)
    for axis, section in zip(axes[0], sections, strict=True):
        for variant in variants:
            if VARIANT_OF[variant].section != section:
                continue
            for graph in graphs:
                points = sorted((k, e["mean_seconds"]) for (g, v, k), e in summary.items()
                                if g == graph and v == variant and e["mean_seconds"])
                if points:
                    axis.plot([p[0] for p in points], [p[1] for p in points], marker="o",
                              linestyle="-" if graph == graphs[0] else "--",
                              label=f"{variant} ({graph})")
        axis.set_yscale("log")
        axis.set_xlabel("mandatory nodes |M|")
        axis.set_ylabel("mean seconds (inference included)")
        axis.set_title(section)
        axis.grid(True, which="both", alpha=0.3)
        axis.legend(fontsize=6)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


# -- the command ------------------------------------------------------------------------

def run_guided(args: argparse.Namespace, parsed: dict[str, Any], executor: Any) -> int:
    """Offline phase, online phase, report (options already checked)."""
    import torch

    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    csv_path = args.out / "guided.csv"
    previous = read_rows(csv_path, CSV_FIELDS, key=_key) if args.resume else []
    done = {_key(row) for row in previous}
    graphs = guided_graphs(args, parsed["sizes"])
    variants = list(parsed["variants"])
    skipped = []
    for kind, flag in (("agnostic-next", "--agnostic-model"),
                       ("agnostic-value", "--agnostic-value-model")):
        users = [v for v in variants if VARIANT_OF[v].model == kind]
        if users and parsed[kind] is None:
            default = AGNOSTIC_NEXT if kind == "agnostic-next" else AGNOSTIC_VALUE
            skipped.append(f"skipped {', '.join(users)}: no graph-agnostic checkpoint "
                           f"installed ({default}); name one with {flag}")
            variants = [v for v in variants if v not in users]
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


def _cached_data(args: argparse.Namespace, name: str, graph: Graph) -> Any:
    from maneuver.problems.itinerary.learning.examples import ExampleSet

    return ExampleSet.load(args.out / "models" / name / "data.npz",
                           expected_fingerprint=graph.fingerprint())
