"""``maneuver bench multicriteria``: PCO vs MLP + PCMCO, thesis Tables 5.1-5.2 layout
(§5.2.4).

A terrain (``--nodes``/``--seed`` through :func:`~.terrain.generate_terrain`,
``--graph FILE``, or ``--terrain MAP``: an elevation model sampled by ``--step`` or
``--nodes``, through :func:`~.map_terrain.load_terrain`, whose edges carry the
measured distance and maximum slope the planner reads, §5.2.1); ``--instances``
Algorithm 1 missions on it (thesis: 200; ``--mandatory`` nodes each, longest pairs
first), of which ``--per-class`` are drawn
at random for each weather class of :mod:`.weather` (thesis: 50, "for each weather
type, we randomly select 50 instances"), each under a weather drawn uniformly within
its class.
Every mission is solved through ``Stack.solve`` by

- ``pco``: the stack ``multicriteria/pco`` (distance only);
- ``mlp+pcmco``: the solver ``pcmco`` with the feasibility MLP (``--model``, else one
  trained first for ``--train-batches`` batches and cached in ``--out``) and
  ``distance_slack = --distance-slack`` (default 0.1).  The strictly lexicographic
  PCMCO equals PCO on real-valued distances (docs/problems/multicriteria.md); the
  thesis' Table 5.1 shows MLP + PCMCO 10-30% longer, hence a slack of that order.

Each returned walk is then driven in the simulator (:func:`~.simulator.drive`, seed
``--seed`` + its rank, the same draws for both methods) and its failed edges counted:
the interventions.  Rows go to ``multicriteria.csv`` as jobs finish (``--resume`` keeps
them); :mod:`.bench_report` prints Table 5.1 and 5.2 with the thesis' figures beside and
plots the summary and the Pareto fronts of the first ``--fronts`` missions (stack
``multicriteria/pareto`` with the same model).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from maneuver.batch import (
    add_batch_arguments,
    check_batch_arguments,
    check_positive,
    csv_cell,
    read_rows,
    run_into_csv,
)
from maneuver.budget import Budget
from maneuver.errors import ConfigError, ManeuverError
from maneuver.executors import executor_from_args
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.paths.shortest_paths import ALL_PAIRS_MAX_NODES, shortest_paths
from maneuver.problems.multicriteria.map_terrain import add_sampling_arguments, check_sampling
from maneuver.problems.multicriteria.model import MulticriteriaMission
from maneuver.problems.multicriteria.terrain import Terrain, generate_terrain, read_terrain
from maneuver.problems.multicriteria.weather import CLASSES as CLASS_RANGES
from maneuver.problems.multicriteria.weather import sample_weather
from maneuver.stack import stack_from_text

__all__ = ["CSV_FIELDS", "METHODS", "add_arguments", "check_arguments", "run", "run_job"]

METHODS = ("pco", "mlp+pcmco")
#: the weather classes, in the order of weather.py (fine, moderate, difficult)
CLASSES = tuple(CLASS_RANGES)
CSV_FIELDS = ("terrain", "weather_class", "instance", "method", "rain", "fog", "wind",
              "status", "distance", "expected_interventions", "interventions", "edges",
              "seconds", "time_limit", "note")
#: how many missions the training data of a cached model holds per batch
TRAIN_MISSIONS_PER_BATCH = 50


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver bench multicriteria``."""
    parser.add_argument("--graph", type=Path, default=None, metavar="FILE",
                        help="a node-link JSON terrain (default: a generated one)")
    parser.add_argument("--terrain", type=Path, default=None, metavar="MAP",
                        help="a terrain map: an elevation model (.tif, with --step or "
                             "--nodes), a terrain JSON of 'maneuver import', or a map "
                             "whose edges carry max_slope")
    add_sampling_arguments(parser)
    parser.add_argument("--seed", type=int, default=0,
                        help="seeds the terrain, the missions, weathers and drives")
    parser.add_argument("--instances", type=int, default=200,
                        help="Algorithm 1 missions generated, the pool each class draws "
                             "from (thesis: 200)")
    parser.add_argument("--per-class", type=int, default=50,
                        help="missions drawn at random from the pool per weather class "
                             "(thesis: 50)")
    parser.add_argument("--mandatory", type=int, default=3,
                        help="mandatory nodes per Algorithm 1 mission")
    parser.add_argument("--model", type=Path, default=None, metavar="CHECKPOINT",
                        help="the feasibility MLP (default: train one into --out)")
    parser.add_argument("--train-batches", type=int, default=200,
                        help="batches of training missions when no --model is given")
    parser.add_argument("--distance-slack", type=float, default=0.1,
                        help="PCMCO's distance_slack: the second stage may spend "
                             "(1 + slack) times the shortest distance")
    parser.add_argument("--fronts", type=int, default=3,
                        help="Pareto fronts plotted (first missions; 0: none)")
    parser.add_argument("--time-limit", type=float, default=60.0,
                        help="seconds per solve")
    add_batch_arguments(parser, out=Path("bench-out/multicriteria"),
                        out_help="folder for the CSV, the report, the PNGs, a trained model")


@dataclass
class Plan:
    """What the checked options say: the terrain and its name."""

    terrain: Terrain
    name: str


def check_arguments(args: argparse.Namespace) -> Plan:
    """Refuse a bad option before any work (one-line :class:`ConfigError`)."""
    check_positive(args.per_class, "--per-class", integer=True)
    check_positive(args.instances, "--instances", integer=True)
    if args.per_class > args.instances:
        raise ConfigError(f"a class draws its missions from the {args.instances} "
                          "generated ones (--instances)", field="--per-class",
                          value=args.per_class)
    check_positive(args.mandatory, "--mandatory", integer=True)
    check_positive(args.train_batches, "--train-batches", integer=True)
    check_positive(args.time_limit, "--time-limit")
    if isinstance(args.seed, bool) or args.seed < 0:
        raise ConfigError("expected a seed >= 0", field="--seed", value=args.seed)
    if args.fronts < 0:
        raise ConfigError("expected a count >= 0", field="--fronts", value=args.fronts)
    if not (math.isfinite(args.distance_slack) and 0.0 <= args.distance_slack <= 10.0):
        raise ConfigError("expected a slack within 0..10", field="--distance-slack",
                          value=args.distance_slack)
    if args.model is not None and not args.model.is_file():
        raise ConfigError("no such checkpoint file", field="--model", value=str(args.model))
    check_batch_arguments(args)
    terrain, name, flag, value = _terrain_of(args)
    if terrain.graph.n > ALL_PAIRS_MAX_NODES:
        raise ConfigError(f"Algorithm 1 needs all-pairs shortest paths: at most "
                          f"{ALL_PAIRS_MAX_NODES} nodes, this terrain has {terrain.graph.n}",
                          field=flag, value=value)
    if args.mandatory > terrain.graph.n - 2:
        raise ConfigError(f"a terrain of {terrain.graph.n} nodes holds at most "
                          f"{terrain.graph.n - 2} mandatory nodes", field="--mandatory",
                          value=args.mandatory)
    return Plan(terrain, name)


def _terrain_of(args: argparse.Namespace) -> tuple[Terrain, str, str, Any]:
    """The bench's terrain, its name, and the flag (and value) that chose it."""
    for flag, count in (("--nodes", args.nodes), ("--step", args.step)):
        if count is not None and (isinstance(count, bool) or count < 1):
            raise ConfigError("expected a positive integer", field=flag, value=count)
    if args.graph is not None and args.terrain is not None:
        raise ConfigError("give --graph or --terrain, not both", field="--terrain",
                          value=str(args.terrain))
    if args.graph is not None:
        return read_terrain(args.graph, args.seed), args.graph.stem, "--graph", str(args.graph)
    if args.terrain is not None and not args.terrain.is_file():
        raise ConfigError("no such terrain map", field="--terrain", value=str(args.terrain))
    check_sampling(args.terrain, args.step, args.nodes)
    if args.terrain is not None:
        return _map_terrain(args)
    nodes = 60 if args.nodes is None else args.nodes
    if nodes < 4:
        raise ConfigError("expected at least 4 nodes", field="--nodes", value=nodes)
    return (generate_terrain(nodes, args.seed), f"terrain-{nodes}-seed{args.seed}",
            "--nodes", nodes)


def _map_terrain(args: argparse.Namespace) -> tuple[Terrain, str, str, Any]:
    """``--terrain MAP``: an elevation model sampled by ``--step``/``--nodes``
    (:func:`~.map_terrain.check_sampling`), or a terrain file."""
    from maneuver.problems.multicriteria import map_terrain

    path = args.terrain
    options = {"step": args.step, "nodes": args.nodes}
    terrain = map_terrain.load_terrain(path, args.seed, **options)
    return (terrain, map_terrain.terrain_name(path, args.seed, **options), "--terrain",
            str(path))


# -- the model --------------------------------------------------------------------------

def ensure_model(args: argparse.Namespace, plan: Plan) -> Path:
    """``--model``, else ``<out>/feasibility.pt``, trained first when missing (data in
    ``<out>/feasibility-data``: the training functions of :mod:`.learning`)."""
    if args.model is not None:
        return args.model.resolve()
    checkpoint = (args.out / "feasibility.pt").resolve()
    if checkpoint.is_file():
        return checkpoint
    from maneuver.problems.multicriteria.learning.dataset import generate_dataset, load_dataset
    from maneuver.problems.multicriteria.learning.training import (
        TrainingOptions,
        train_feasibility,
    )

    data = args.out / "feasibility-data"
    print(f"bench multicriteria: training the feasibility MLP ({args.train_batches} "
          f"batches) into {checkpoint.name}", file=sys.stderr, flush=True)
    generate_dataset(plan.terrain, data, batches=args.train_batches,
                     missions_per_batch=TRAIN_MISSIONS_PER_BATCH, seed=args.seed,
                     progress=False, terrain_name=plan.name)
    train_feasibility(load_dataset(data), TrainingOptions(seed=args.seed),
                      checkpoint_path=checkpoint, progress=False)
    return checkpoint


def stack_texts(checkpoint: Path, slack: float, host: Any) -> dict[str, str]:
    """The TOML of each method and of the front, each assembled once here so that a bad
    checkpoint is refused before any work (naming ``--model``)."""

    model = (f'\n[model]\nname = "feasibility_mlp"\n'
             f"checkpoint = {json.dumps(str(checkpoint))}\n")
    head = 'problem = "multicriteria"\ndescription = "bench multicriteria: {}"\n'
    texts = {
        "pco": head.format("PCO") + '\n[solver]\nname = "pco"\n\n[backend]\nname = "highs"\n',
        "mlp+pcmco": head.format("MLP + PCMCO") + '\n[solver]\nname = "pcmco"\n'
                     f'probabilities = "model"\ndistance_slack = {float(slack)!r}\n'
                     '\n[backend]\nname = "highs"\n' + model,
        "pareto": head.format("front") + '\n[solver]\nname = "pareto"\n'
                  'probabilities = "model"\n\n[backend]\nname = "highs"\n' + model,
    }
    for method, text in texts.items():
        try:
            stack_from_text(text, method, host)
        except ManeuverError as error:
            raise ConfigError(str(error), field="--model", value=str(checkpoint)) from None
    return texts


# -- jobs -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Job:
    """One measured solve and its drive (picklable)."""

    terrain_name: str
    weather_class: str
    instance: int
    method: str
    mission: MulticriteriaMission
    drive_seed: int
    time_limit: float
    stack_text: str


def run_job(job: Job) -> dict[str, Any]:
    """Solve one mission with one method, then drive the walk (same seed for both
    methods of a mission) and count the failed edges."""
    from maneuver.problems.multicriteria.simulator import drive

    weather = job.mission.weather
    row: dict[str, Any] = {"terrain": job.terrain_name, "weather_class": job.weather_class,
                           "instance": job.instance, "method": job.method,
                           "rain": weather.rain, "fog": weather.fog, "wind": weather.wind,
                           "time_limit": job.time_limit, "note": "",
                           "distance": "", "expected_interventions": "",
                           "interventions": "", "edges": ""}
    result = stack_from_text(job.stack_text, job.method).solve(job.mission,
                                                        Budget(time_limit=job.time_limit))
    row.update(status=str(result.status), seconds=result.stats.get("total_seconds", ""))
    path = (result.solution or {}).get("path") if isinstance(result.solution, dict) else None
    if not path:
        row["note"] = "no walk"
        return row
    report = drive(job.mission.terrain, path, weather, job.drive_seed)
    row.update(distance=report.distance, interventions=report.interventions,
               edges=len(report.traversals),
               expected_interventions=csv_cell(
                   (result.objectives or {}).get("expected_interventions")))
    return row


def _key(row: dict[str, Any]) -> tuple[str, str, int, str]:
    return (row["terrain"], row["weather_class"], int(row["instance"]), row["method"])


def missions_of(plan: Plan, args: argparse.Namespace) -> list[tuple[str, int, Any]]:
    """``(class, number, MulticriteriaMission)``: ``--instances`` Algorithm 1 missions
    (gamma 1, longest pairs first, seed ``--seed``), ``--per-class`` of them drawn at
    random for each class (seed ``(--seed, class)``; a mission may serve two classes,
    as in the thesis' draw), each under a weather drawn in its class from the seed
    ``(--seed, class, number)``."""
    import numpy as np

    graph = plan.terrain.graph
    wanted = args.instances
    paths = shortest_paths(graph)
    base = generators.algorithm1_instances(graph, gamma=1, delta=args.mandatory,
                                           seed=args.seed, sp=paths, max_instances=wanted)
    if len(base) < wanted:
        more = generators.algorithm1_instances(graph, gamma=-(-wanted // max(len(base), 1)),
                                               delta=args.mandatory, seed=args.seed,
                                               sp=paths, max_instances=wanted)
        base = more if len(more) > len(base) else base
    if len(base) < wanted:
        raise ConfigError(f"Algorithm 1 gives {len(base)} missions on this terrain, "
                          f"{wanted} needed", field="--instances", value=args.instances)
    pool = base[:wanted]
    out = []
    for class_index, name in enumerate(CLASSES):
        picks = np.random.default_rng([args.seed, class_index]).choice(
            len(pool), size=args.per_class, replace=False)
        for number, pick in enumerate(picks.tolist()):
            weather = sample_weather(name, np.random.default_rng(
                [args.seed, class_index, number]))
            out.append((name, number, MulticriteriaMission(pool[pick], plan.terrain,
                                                           weather, plan.name)))
    return out


def fronts_of(missions: list[tuple[str, int, Any]], text: str, count: int,
              time_limit: float) -> list[dict[str, Any]]:
    """The Pareto fronts (``multicriteria/pareto`` with the bench's model) of ``count``
    missions, the first of each class in turn, in this process."""
    by_number = sorted(missions, key=lambda item: (item[1], CLASSES.index(item[0])))
    fronts = []
    for name, number, mission in by_number[:count]:
        result = stack_from_text(text, "pareto").solve(mission, Budget(time_limit=time_limit))
        points = [(p.objectives["distance"], p.objectives["expected_interventions"])
                  for p in (result.pareto or [])]
        fronts.append({"label": f"{name} #{number}", "status": str(result.status),
                       "points": points})
    return fronts


# -- the command ------------------------------------------------------------------------

def run(args: argparse.Namespace, host: Any) -> int:
    """Measure, write the CSV row by row, print Tables 5.1-5.2, plot."""
    from maneuver.problems.multicriteria.experiments import bench_report as report

    plan = check_arguments(args)
    executor = executor_from_args(args, host, defaults={"progress": False})
    csv_path = args.out / "multicriteria.csv"
    previous = read_rows(csv_path, CSV_FIELDS, key=_key) if args.resume else []
    args.out.mkdir(parents=True, exist_ok=True)
    checkpoint = ensure_model(args, plan)
    texts = stack_texts(checkpoint, args.distance_slack, host)
    missions = missions_of(plan, args)
    done = {_key(row) for row in previous}
    todo = [Job(plan.name, name, number, method, mission, args.seed + index,
                args.time_limit, texts[method])
            for index, (name, number, mission) in enumerate(missions)
            for method in METHODS if (plan.name, name, number, method) not in done]
    rows = run_into_csv(executor, run_job, todo, csv_path, CSV_FIELDS, previous=previous,
                        label="bench multicriteria",
                        describe=lambda row: f"{row['method']} {row['weather_class']} "
                                             f"#{row['instance']}")
    ours = [row for row in rows if row["terrain"] == plan.name]
    fronts = fronts_of(missions, texts["pareto"], args.fronts, args.time_limit)
    setting = report.Setting(plan.name, plan.terrain.graph.n, args.per_class,
                             args.mandatory, args.distance_slack, checkpoint.name,
                             args.time_limit, args.instances)
    lines = report.report_lines(ours, setting, fronts)
    text_path = args.out / "multicriteria.txt"
    text_path.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    pngs = report.plot(ours, fronts, args.out)
    written = [csv_path, text_path, *pngs]
    print(f"\nwrote {', '.join(str(p) for p in written)}"
          + ("" if pngs else " (no PNG: matplotlib missing)"))
    return 0
