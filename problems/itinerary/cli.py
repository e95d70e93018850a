"""Command-line pieces of the itinerary problem: loading, printing, generating, the demo.

Every ``maneuver solve`` without ``--stack`` asks each problem whether the files are
its own (:func:`recognizes`), so importing this module must stay cheap: the readers,
the generators and the model (numpy, scipy, networkx: most of a second) are imported
by the functions that use them.
"""

from __future__ import annotations

import argparse
import importlib.resources
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maneuver.batch import add_seeded_output_arguments, check_output_folder
from maneuver.errors import InputError
from maneuver.executors import add_executor_arguments, executor_from_args
from maneuver.result import Result, Status

if TYPE_CHECKING:
    from maneuver.problems.itinerary.model import Mission

EXAMPLE_MISSION = "crisis-22.json"


def load_instance(*paths: Path, weight: str | None = None) -> Mission:
    """One mission file, or a graph file (any map format: OSMnx GraphML, OSM XML, TNTP,
    maneuver's own; ``weight``: the edge attribute that is the cost) and an instance
    file whose points may be coordinates (map_missions.py)."""
    if len(paths) == 1:
        if weight not in (None, "weight"):
            raise InputError("--weight applies to a graph file given with an instance "
                             "file; a mission file's graph has its 'weight'",
                             source=str(paths[0]), field="--weight", value=weight)
        from maneuver.problems.itinerary.formats.io import read_mission

        return read_mission(paths[0])
    if len(paths) == 2:
        from maneuver.problems.itinerary.maps.missions import read_map_mission

        return read_map_mission(Path(paths[0]), Path(paths[1]), weight=weight)
    raise InputError("expected a mission file, or a graph file and an instance file",
                     field="files", value=[str(p) for p in paths])


def _json_object(path: Path) -> dict[str, Any] | None:
    """The JSON object in ``path``, or ``None`` when it is not one (never raises)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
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


#: Lists longer than this are abbreviated in the text output (``--json`` keeps all).
TEXT_LIST_LIMIT = 20
#: How many items an abbreviated list shows at each end.
TEXT_LIST_ENDS = 5


def abbreviate(items: list[Any], separator: str, noun: str) -> str:
    """``items`` joined by ``separator``; a long list shows its first and last
    :data:`TEXT_LIST_ENDS` items and its length (``3 8 12 ... 901 950 (700 nodes)``),
    so that a mission with hundreds of mandatory nodes still reads on one screen."""
    words = [str(item) for item in items]
    if len(words) <= TEXT_LIST_LIMIT:
        return separator.join(words)
    shown = [*words[:TEXT_LIST_ENDS], "...", *words[-TEXT_LIST_ENDS:]]
    return f"{separator.join(shown)}   ({len(words)} {noun}; --json has them all)"


def format_result(mission: Mission, result: Result) -> str:
    """The itinerary as a person reads it (long lists abbreviated: :func:`abbreviate`)."""
    lines = [f"status:  {result.status!s}"]
    if result.message:
        lines.append(f"reason:  {result.message}")
    skipped = result.stats.get("skipped")
    if skipped:  # a solver that did not run its search (dp above its memory cap...)
        detail = result.stats.get("skipped_detail") or f"{skipped} limit"
        lines.append(f"note:    search skipped: {detail}; "
                     "the order is a heuristic one, not proven optimal")
    if result.solution is not None:
        cost = result.objective
        bound = result.bound
        gap = result.gap
        extra = ""
        if result.status == Status.FEASIBLE and bound is not None and gap is not None:
            extra = f"   (proven lower bound {bound:g}, gap {100 * gap:.2f}%)"
        lines.append(f"cost:    {cost:g}{extra}")
        # the mandatory nodes only, as in the JSON's "order" (the path has the rest)
        order = result.solution["order"]
        lines.append("mandatory order: " + (abbreviate(order, " -> ", "mandatory nodes")
                                            or "(none)"))
        lines.append("path:    " + abbreviate(result.solution["path"], " ", "nodes"))
    for line in _origin_lines(getattr(mission, "origin", None)):
        lines.append(line)
    stats = result.stats
    counters = ", ".join(f"{key} {value}" for key, value in stats.items()
                         if isinstance(value, int) and not isinstance(value, bool))
    lines.append(f"solver:  {result.solver}   time: {_seconds(stats.get('total_seconds'))}"
                 + (f"   ({counters})" if counters else ""))
    return "\n".join(lines)


def _origin_lines(origin: dict[str, Any] | None) -> list[str]:
    """``snapped: start [lon, lat] -> node 42 (12.3 m away)`` for each point of the
    mission given by coordinates, a ``map:`` line saying what the reader did and an
    ``area:`` line counting what an excluded area excluded."""
    if not origin:
        return []
    lines = []
    snapped = origin.get("snapped") or {}
    entries = [(key, snapped[key]) for key in ("start", "dest") if key in snapped]
    entries += [(f"mandatory[{item.get('index')}]", item)
                for item in snapped.get("mandatory", [])]
    for label, item in entries:
        metres = item.get("distance_m")
        away = f"{metres:.1f} m" if metres is not None else f"{item.get('distance', 0):g}"
        point = ", ".join(f"{c:g}" for c in item["point"])
        lines.append(f"snapped: {label} [{point}] -> node {item['node']!r} ({away} away)")
    facts = origin.get("map") or {}
    said = [f"cost {facts['weight']!r}"] if "weight" in facts else []
    if facts.get("parallel_edges_dropped"):
        said.append(f"{facts['parallel_edges_dropped']} parallel edges dropped (the "
                    "cheapest kept)")
    if facts.get("no_through_excluded"):
        said.append(f"{facts['no_through_excluded']} zone centroids excluded (no through "
                    "traffic)")
    if said:
        lines.append("map:     " + ", ".join(said))
    area = origin.get("excluded_area")
    if area:
        lines.append(f"area:    excluded_area excluded {area['nodes']} node(s) in it and "
                     f"{area['edges']} edge(s) across it")
    return lines


def add_generate_arguments(parser: argparse.ArgumentParser) -> None:
    """``maneuver generate itinerary graph|instances``."""
    from maneuver.problems.itinerary.instance_batches import (
        DEFAULT_UNIFORM_COUNT,
        MAX_ALGORITHM1_INSTANCES,
    )

    what = parser.add_subparsers(dest="what", required=True, metavar="WHAT")
    graph = what.add_parser("graph", help="a random connected or terrain-like graph")
    graph.add_argument("--kind", choices=["random", "terrain"], default="terrain",
                       help="random: Erdos-Renyi kept connected (thesis §4.3.3); terrain: "
                            "points in the plane linked by --method, Euclidean weights")
    graph.add_argument("--nodes", type=int, required=True, help="number of nodes (required)")
    graph.add_argument("--p", type=float, default=0.1,
                       help="edge probability of a random graph (§4.3.3)")
    graph.add_argument("--method", choices=["delaunay", "geometric"], default="delaunay",
                       help="how a terrain graph links its points")
    graph.add_argument("--directed", action="store_true",
                       help="random graphs only: a directed G(n, p) kept strongly connected "
                            "by a random Hamiltonian cycle (default: off)")
    add_seeded_output_arguments(
        graph, made="graph", output_help="graph file (.json node-link, .graphml or .edgelist)")
    instances = what.add_parser("instances", help="missions on a graph")
    instances.add_argument("--graph", type=Path, required=True, nargs="+",
                           help="graph file(s); with several, one folder per graph under "
                                "--output, generated in parallel on the executor")
    instances.add_argument("--method", choices=["algorithm1", "uniform"], default="algorithm1",
                           help="algorithm1: the self-supervised data of thesis Algorithm 1 "
                                "(§3.2.3); uniform: random start, destination and mandatory "
                                "nodes")
    instances.add_argument("--gamma", type=int, default=1,
                           help="Algorithm 1: instances per start-destination pair")
    instances.add_argument(
        "--count", type=int, default=None,
        help=f"uniform: how many (default {DEFAULT_UNIFORM_COUNT}); algorithm1: at most "
             f"this many, longest pairs first (default: all, refused above "
             f"{MAX_ALGORITHM1_INSTANCES:,} unless --all)")
    instances.add_argument(
        "--all", action="store_true", dest="write_all",
        help=f"algorithm1: write every instance even above {MAX_ALGORITHM1_INSTANCES:,} "
             f"(default: off)")
    instances.add_argument("--mandatory", type=int, required=True,
                           help="number of mandatory nodes (Algorithm 1's delta)")
    instances.add_argument("--seed", type=int, default=0,
                           help="random seed: the same seed gives the same instances")
    instances.add_argument("--missions", action="store_true",
                           help="write self-contained mission files (graph included)")
    instances.add_argument("--exclude-nodes", type=int, default=0, metavar="N",
                           dest="excluded_nodes",
                           help="route constraints (§7.2): N random non-terminal nodes "
                                "excluded per mission, redrawn until the mission stays "
                                "feasible (default 0)")
    instances.add_argument("--exclude-edges", type=int, default=0, metavar="N",
                           dest="excluded_edges",
                           help="N random edges excluded per mission (default 0)")
    instances.add_argument("--max-crossings", type=int, default=None, metavar="L",
                           help="every edge crossed at most L >= 1 times (default: no "
                                "limit; only the flow stacks solve such missions)")
    instances.add_argument("-o", "--output", type=Path, required=True, help="folder")
    add_executor_arguments(instances)


def generate(args: argparse.Namespace, host: Any = None) -> int:
    """Run ``maneuver generate itinerary ...``."""
    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.formats.io import read_graph, write_graph
    from maneuver.problems.itinerary.instance_batches import (
        InstanceJob,
        generate_for_graph,
        output_folders,
    )

    if args.what == "graph":
        check_output_folder(args.output.parent, field="--output")
        if args.nodes < 2:
            raise InputError("need at least 2 nodes", field="--nodes", value=args.nodes)
        if args.kind == "random":
            if not 0 <= args.p <= 1:
                raise InputError("edge probability must be within [0, 1]", field="--p",
                                 value=args.p)
            graph = generators.random_connected_graph(args.nodes, args.p, seed=args.seed,
                                                      directed=args.directed)
        else:
            if args.directed:
                raise InputError("terrain graphs are undirected; --directed applies to "
                                 "--kind random", field="--directed", value=True)
            graph = generators.terrain_graph(args.nodes, seed=args.seed, method=args.method)
        args.output.parent.mkdir(parents=True, exist_ok=True)
        write_graph(graph, args.output)
        print(f"wrote {args.output}: {graph.n} nodes, {graph.m} edges")
        return 0
    count = getattr(args, "count", None)
    if count is not None and count < 1:
        raise InputError("must be at least 1", field="--count", value=count)
    for flag, value, least in (("--exclude-nodes", args.excluded_nodes, 0),
                               ("--exclude-edges", args.excluded_edges, 0),
                               ("--max-crossings", args.max_crossings, 1)):
        if value is not None and value < least:
            raise InputError(f"must be at least {least}", field=flag, value=value)
    check_output_folder(args.output, field="--output")
    graphs = [Path(path) for path in args.graph]
    folders = output_folders(graphs, args.output)
    executor = executor_from_args(args, host, defaults={"progress": len(graphs) > 1})
    jobs = [InstanceJob(read_graph(path), str(path), args.method, args.gamma, count,
                        args.mandatory, args.seed, args.missions, folder,
                        write_all=bool(getattr(args, "write_all", False)),
                        excluded_nodes=args.excluded_nodes, excluded_edges=args.excluded_edges,
                        max_crossings=args.max_crossings)
            for path, folder in zip(graphs, folders, strict=True)]
    kind = "missions" if args.missions else "instances"
    for _, (folder, written) in executor.imap_unordered(generate_for_graph, jobs,
                                                         label="generate"):
        print(f"wrote {written} {kind} to {folder}", flush=True)
    return 0


def example_mission_path() -> Path:
    """The shipped example mission (a 22-node terrain, thesis-sized)."""
    resource = importlib.resources.files("maneuver.problems.itinerary") / "examples"
    return Path(str(resource / EXAMPLE_MISSION))


def demo(args: argparse.Namespace, host: Any) -> int:
    """Solve the shipped example mission with the default stack and print the itinerary."""
    from maneuver.problems.itinerary.formats.io import read_mission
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
