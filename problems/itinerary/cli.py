"""Command-line pieces of the itinerary problem: loading, printing, generating, the demo."""

from __future__ import annotations

import argparse
import importlib.resources
import json
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.io import (
    read_graph,
    read_instance,
    read_mission,
    write_graph,
    write_instance,
    write_mission,
)
from maneuver.problems.itinerary.model import Mission
from maneuver.result import Result, Status

EXAMPLE_MISSION = "crisis-22.json"


def load_instance(*paths: Path) -> Mission:
    """One mission file, or a graph file and an instance file."""
    if len(paths) == 1:
        return read_mission(paths[0])
    if len(paths) == 2:
        return read_instance(paths[1], read_graph(paths[0]))
    raise InputError("expected a mission file, or a graph file and an instance file",
                     field="files", value=[str(p) for p in paths])


def _json_object(path: Path) -> dict[str, Any] | None:
    """The JSON object in ``path``, or ``None`` when it is not one (never raises)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def recognizes(*paths: Path) -> bool:
    """A mission file (a JSON object with a ``graph``), or a graph file and an instance
    file (a JSON object with ``start``, ``dest`` or ``mandatory``): what
    :func:`load_instance` reads.  Lenient on purpose: the loader then names the field
    that is wrong."""
    if len(paths) not in (1, 2):
        return False
    last = _json_object(Path(paths[-1]))
    if last is None:
        return False
    if len(paths) == 1:
        return "graph" in last
    return any(key in last for key in ("start", "dest", "mandatory"))


def _seconds(value: Any) -> str:
    if not isinstance(value, int | float):
        return "?"
    return f"{value * 1000:.1f} ms" if value < 1 else f"{value:.2f} s"


def format_result(mission: Mission, result: Result) -> str:
    """The itinerary as a person reads it."""
    lines = [f"status:  {result.status.value}"]
    if result.message:
        lines.append(f"reason:  {result.message}")
    if result.solution is not None:
        cost = result.objective
        bound = result.bound
        gap = result.gap
        extra = ""
        if result.status == Status.FEASIBLE and bound is not None:
            extra = f"   (proven lower bound {bound:g}, gap {100 * (gap or 0):.2f}%)"
        lines.append(f"cost:    {cost:g}{extra}")
        order = result.solution["order"]
        lines.append("order:   " + " -> ".join(
            str(v) for v in [mission.start, *order, mission.dest]))
        lines.append("path:    " + " ".join(str(v) for v in result.solution["path"]))
    stats = result.stats
    counters = ", ".join(f"{key} {value}" for key, value in stats.items()
                         if isinstance(value, int) and not isinstance(value, bool))
    lines.append(f"solver:  {result.solver}   time: {_seconds(stats.get('total_seconds'))}"
                 + (f"   ({counters})" if counters else ""))
    return "\n".join(lines)


def add_generate_arguments(parser: argparse.ArgumentParser) -> None:
    """``maneuver generate itinerary graph|instances``."""
    what = parser.add_subparsers(dest="what", required=True, metavar="WHAT")
    graph = what.add_parser("graph", help="a random connected or terrain-like graph")
    graph.add_argument("--kind", choices=["random", "terrain"], default="terrain")
    graph.add_argument("--nodes", type=int, required=True)
    graph.add_argument("--p", type=float, default=0.1,
                       help="edge probability of a random graph (§4.3.3)")
    graph.add_argument("--method", choices=["delaunay", "geometric"], default="delaunay",
                       help="how a terrain graph links its points")
    graph.add_argument("--directed", action="store_true")
    graph.add_argument("--seed", type=int, default=0)
    graph.add_argument("-o", "--output", type=Path, required=True,
                       help="graph file (.json node-link, .graphml or .edgelist)")
    instances = what.add_parser("instances", help="missions on a graph")
    instances.add_argument("--graph", type=Path, required=True)
    instances.add_argument("--method", choices=["algorithm1", "uniform"], default="algorithm1")
    instances.add_argument("--gamma", type=int, default=1,
                           help="Algorithm 1: instances per start-destination pair")
    instances.add_argument("--count", type=int, default=10, help="uniform: how many")
    instances.add_argument("--mandatory", type=int, required=True,
                           help="number of mandatory nodes (Algorithm 1's delta)")
    instances.add_argument("--seed", type=int, default=0)
    instances.add_argument("--missions", action="store_true",
                           help="write self-contained mission files (graph included)")
    instances.add_argument("-o", "--output", type=Path, required=True, help="folder")


def generate(args: argparse.Namespace, host: Any = None) -> int:
    """Run ``maneuver generate itinerary ...``."""
    if args.what == "graph":
        if args.nodes < 2:
            raise InputError("need at least 2 nodes", field="--nodes", value=args.nodes)
        if args.kind == "random":
            if not 0 <= args.p <= 1:
                raise InputError("edge probability must be within [0, 1]", field="--p",
                                 value=args.p)
            graph = generators.random_connected_graph(args.nodes, args.p, seed=args.seed,
                                                      directed=args.directed)
        else:
            graph = generators.terrain_graph(args.nodes, seed=args.seed, method=args.method)
        write_graph(graph, args.output)
        print(f"wrote {args.output}: {graph.n} nodes, {graph.m} edges")
        return 0
    graph = read_graph(args.graph)
    try:
        if args.method == "algorithm1":
            missions = generators.algorithm1_instances(graph, args.gamma, args.mandatory,
                                                       seed=args.seed)
        else:
            missions = generators.uniform_instances(graph, args.count, args.mandatory,
                                                    seed=args.seed)
    except ValueError as exc:
        raise InputError(str(exc), field="--mandatory", value=args.mandatory) from exc
    args.output.mkdir(parents=True, exist_ok=True)
    for number, mission in enumerate(missions):
        path = args.output / f"{'mission' if args.missions else 'instance'}-{number:05d}.json"
        if args.missions:
            write_mission(mission, path)
        else:
            write_instance(mission, path)
    print(f"wrote {len(missions)} {'missions' if args.missions else 'instances'} "
          f"to {args.output}")
    return 0


def example_mission_path() -> Path:
    """The shipped example mission (a 22-node terrain, thesis-sized)."""
    resource = importlib.resources.files("maneuver.problems.itinerary") / "examples"
    return Path(str(resource / EXAMPLE_MISSION))


def demo(args: argparse.Namespace, host: Any) -> int:
    """Solve the shipped example mission with the default stack and print the itinerary."""
    from maneuver.stack import load_stack

    path = example_mission_path()
    mission = read_mission(path)
    stack = load_stack("itinerary", host=host)
    result = stack.solve(mission)
    print(f"mission: {path.name}: {mission.graph.n} nodes, {mission.graph.m} edges, "
          f"start {mission.start}, destination {mission.dest}, "
          f"{len(mission.mandatory)} mandatory nodes")
    print(format_result(mission, result))
    return 0
