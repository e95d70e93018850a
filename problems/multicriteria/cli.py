"""``maneuver generate multicriteria``: multi-criteria mission files (thesis §5.2.4), and
``maneuver demo multicriteria``: the shipped example solved by the default stack.

The benchmark's missions, as files a user can edit and solve: Algorithm 1 (or
uniform) missions on a generated terrain (``--nodes``/``--side``/``--seed``, written as
``{"generate": ...}`` so each file rebuilds its terrain alone), on a terrain file
(``--terrain``, referred to by a path relative to the output folder) or on an
elevation model (``--terrain DEM.tif`` with ``--step`` or ``--nodes``: the sampled
terrain is written once as ``terrain.json`` beside the missions), each under a
weather of the class ``--weather`` (``fine``, ``moderate``, ``difficult``; ``random``:
the three in turn), with the itinerary's route constraints when asked (§7.2:
``--exclude-nodes``, ``--exclude-edges``, ``--max-crossings``).  Seeded: the same
options give the same files.

The demo's mission (``examples/moderate-30.json``) is one such file: ``--nodes 30
--seed 3 --weather moderate --count 1 --mandatory 3``, small enough that PCO (the
default stack, §5.2.3) proves it in a fraction of a second.
"""

from __future__ import annotations

import argparse
import importlib.resources
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maneuver.batch import check_output_folder
from maneuver.errors import InputError

if TYPE_CHECKING:
    from maneuver.problems.multicriteria.model import MulticriteriaMission
    from maneuver.result import Result

# The terrain, weather, model and generator modules load numpy, scipy and networkx:
# they are imported inside the functions that use them, because ``maneuver solve``
# asks every problem's :func:`recognizes` about the files, and a solve of another
# problem's files should not pay their start-up.

#: The shipped example mission, under ``examples/`` of this package.
EXAMPLE_MISSION = "moderate-30.json"


def weather_classes() -> tuple[str, ...]:
    """The weather classes (``fine``, ``moderate``, ``difficult``), from weather.py."""
    from maneuver.problems.multicriteria.weather import CLASSES as CLASS_RANGES

    return tuple(CLASS_RANGES)


def add_generate_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver generate multicriteria``."""
    from maneuver.problems.multicriteria.map_terrain import add_sampling_arguments
    from maneuver.problems.multicriteria.terrain import DEFAULT_SIDE

    parser.add_argument("--terrain", type=Path, default=None, metavar="FILE",
                        help="a node-link JSON terrain with the edge attributes of "
                             "docs/file-formats.md, or an elevation model (.tif, with "
                             "--step or --nodes) (default: a generated one)")
    add_sampling_arguments(parser)
    parser.add_argument("--side", type=float, default=DEFAULT_SIDE,
                        help="generated terrain: side of its square, metres")
    parser.add_argument("--seed", type=int, default=0,
                        help="seeds the terrain, the missions, the weathers and the "
                             "constraints")
    parser.add_argument("--weather", default="random",
                        choices=(*weather_classes(), "random"),
                        help="the weather class of every mission (random: fine, "
                             "moderate and difficult in turn)")
    parser.add_argument("--count", type=int, default=10, help="missions written")
    parser.add_argument("--mandatory", type=int, default=3,
                        help="mandatory nodes per mission")
    parser.add_argument("--method", choices=["algorithm1", "uniform"], default="algorithm1",
                        help="algorithm1: the longest pairs first (thesis Algorithm 1); "
                             "uniform: random start, destination and mandatory nodes")
    parser.add_argument("--exclude-nodes", type=int, default=0, metavar="N",
                        dest="excluded_nodes",
                        help="route constraints (§7.2): N random non-terminal nodes "
                             "excluded per mission, kept feasible")
    parser.add_argument("--exclude-edges", type=int, default=0, metavar="N",
                        dest="excluded_edges", help="N random edges excluded per mission")
    parser.add_argument("--max-crossings", type=int, default=None, metavar="L",
                        help="every edge crossed at most L >= 1 times")
    parser.add_argument("-o", "--output", type=Path, required=True, help="folder")


def _check(args: argparse.Namespace) -> None:
    """Every option before any work: one line naming the flag."""
    from maneuver.problems.multicriteria.map_terrain import check_sampling
    from maneuver.problems.multicriteria.terrain import side_problem

    for flag, value, least in (("--nodes", args.nodes, 3), ("--step", args.step, 1),
                               ("--count", args.count, 1),
                               ("--mandatory", args.mandatory, 0), ("--seed", args.seed, 0),
                               ("--exclude-nodes", args.excluded_nodes, 0),
                               ("--exclude-edges", args.excluded_edges, 0),
                               ("--max-crossings", args.max_crossings, 1)):
        if value is not None and value < least:
            raise InputError(f"must be at least {least}", field=flag, value=value)
    problem = side_problem(args.side)
    if problem is not None:
        raise InputError(problem, field="--side", value=args.side)
    if args.terrain is not None and not args.terrain.is_file():
        raise InputError("no such terrain file", field="--terrain", value=str(args.terrain))
    check_sampling(args.terrain, args.step, args.nodes)
    check_output_folder(args.output, field="--output")


def generate(args: argparse.Namespace, host: Any = None) -> int:
    """Write ``--count`` mission files into ``--output`` (module docstring)."""
    import numpy as np

    from maneuver.problems.itinerary import generators
    from maneuver.problems.itinerary.constraints import constraints_to_dict
    from maneuver.problems.itinerary.formats.io import format_json
    from maneuver.problems.itinerary.formats.json_files import write_text_file
    from maneuver.problems.multicriteria.weather import sample_weather

    _check(args)
    terrain, spec = _terrain_and_spec(args)
    graph = terrain.graph
    if args.mandatory > graph.n - 2:
        raise InputError(f"a terrain of {graph.n} nodes holds at most {graph.n - 2} "
                         "mandatory nodes", field="--mandatory", value=args.mandatory)
    try:
        if args.method == "algorithm1":
            missions = generators.algorithm1_instances(graph, 1, args.mandatory, args.seed,
                                                       max_instances=args.count)
        else:
            missions = generators.uniform_instances(graph, args.count, args.mandatory,
                                                    seed=args.seed)
        if args.excluded_nodes or args.excluded_edges or args.max_crossings is not None:
            missions = generators.with_route_constraints(
                missions, np.random.default_rng([args.seed, 1]),
                excluded_nodes=args.excluded_nodes, excluded_edges=args.excluded_edges,
                max_crossings=args.max_crossings)
    except ValueError as exc:
        raise InputError(str(exc), field="--mandatory", value=args.mandatory) from exc
    args.output.mkdir(parents=True, exist_ok=True)
    classes = weather_classes()
    for number, mission in enumerate(missions[:args.count]):
        name = classes[number % len(classes)] if args.weather == "random" else args.weather
        weather = sample_weather(name, np.random.default_rng([args.seed, 2, number]))
        data: dict[str, Any] = {
            "name": f"{name} #{number}", "terrain": spec, "seed": args.seed,
            "weather": {"rain": weather.rain, "fog": weather.fog, "wind": weather.wind},
            "start": mission.start, "dest": mission.dest,
            "mandatory": list(mission.mandatory), **constraints_to_dict(mission.constraints)}
        write_text_file(args.output / f"mission-{number:05d}.json", format_json(data))
    written = min(len(missions), args.count)
    print(f"wrote {written} multi-criteria missions to {args.output}"
          + (f" (Algorithm 1 gave {len(missions)} on this terrain)"
             if written < args.count else ""))
    return 0


#: The terrain file written beside missions generated on a map (a .tif is sampled once).
MAP_TERRAIN_FILE = "terrain.json"


def _terrain_and_spec(args: argparse.Namespace) -> tuple[Any, Any]:
    """The terrain and how the mission files name it: a terrain JSON by its path
    relative to the output folder; a map (an elevation model) through a terrain JSON
    written into the output folder, every trait included, so that the files solve
    without the map or its sampling options; a generated one by its parameters."""
    from maneuver.problems.itinerary.formats.io import format_json
    from maneuver.problems.itinerary.formats.json_files import write_text_file
    from maneuver.problems.multicriteria.map_terrain import load_terrain
    from maneuver.problems.multicriteria.terrain import generate_terrain, terrain_to_node_link

    if args.terrain is None:
        nodes = 60 if args.nodes is None else args.nodes
        spec = {"generate": {"nodes": nodes, "seed": args.seed, "side": args.side}}
        return generate_terrain(nodes, args.seed, side=float(args.side)), spec
    if args.terrain.suffix.lower() == ".json":
        terrain = load_terrain(args.terrain, args.seed, step=args.step, nodes=args.nodes)
        return terrain, os.path.relpath(args.terrain.resolve(), args.output.resolve())
    terrain = load_terrain(args.terrain, args.seed, step=args.step, nodes=args.nodes)
    args.output.mkdir(parents=True, exist_ok=True)
    write_text_file(args.output / MAP_TERRAIN_FILE,
                    format_json(terrain_to_node_link(terrain)))
    return terrain, MAP_TERRAIN_FILE


def example_mission_path() -> Path:
    """The shipped example mission (30-node generated terrain, moderate weather), found
    through the package so that the demo runs from a wheel as from a checkout."""
    resource = importlib.resources.files("maneuver.problems.multicriteria") / "examples"
    return Path(str(resource / EXAMPLE_MISSION))


def demo(args: argparse.Namespace, host: Any) -> int:
    """Solve the shipped example with the problem's default stack (PCO, thesis §5.2.3)
    through :meth:`~maneuver.stack.Stack.solve`, the one path of every solve, and print
    the mission in a line, then the walk and its two criteria."""
    from maneuver.problems.multicriteria.model import read_multicriteria_mission
    from maneuver.stack import load_stack

    path = example_mission_path()
    instance = read_multicriteria_mission(path)
    mission, weather = instance.mission, instance.weather
    stack = load_stack("multicriteria", host=host)
    result = stack.solve(instance)
    print(f"mission: {path.name}: {mission.graph.n} nodes, {mission.graph.m} edges, "
          f"start {mission.start}, destination {mission.dest}, "
          f"{len(mission.mandatory)} mandatory nodes, {weather.category} weather "
          f"(rain {weather.rain:g}, fog {weather.fog:g}, wind {weather.wind:g})")
    print(format_result(instance, result))
    return 0


def load_instance(*paths: Path) -> MulticriteriaMission:
    """``ProblemSpec.load_instance``: one multi-criteria mission file."""
    from maneuver.problems.multicriteria.model import read_multicriteria_mission

    if len(paths) != 1:
        raise InputError("expected one multi-criteria mission file", field="files",
                         value=[str(p) for p in paths])
    return read_multicriteria_mission(paths[0])


def recognizes(*paths: Path) -> bool:
    """One JSON object with a ``terrain`` and a ``weather`` (never raises; lenient: the
    loader then names what is wrong)."""
    if len(paths) != 1:
        return False
    try:
        data = json.loads(Path(paths[0]).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return False
    return isinstance(data, dict) and "terrain" in data and "weather" in data


def _number(value: Any, digits: int = 1) -> str:
    return f"{value:.{digits}f}" if isinstance(value, int | float) else "-"


def format_result(instance: Any, result: Result) -> str:
    """Status, the chosen walk and its two criteria, and the front's points."""
    lines = [f"status:  {result.status!s}"]
    if result.message:
        lines.append(f"reason:  {result.message}")
    if result.objectives:
        lines.append(f"distance: {_number(result.objectives.get('distance'))} m   "
                     "expected interventions: "
                     f"{_number(result.objectives.get('expected_interventions'), 3)}")
    if result.solution is not None:
        lines.append("path:    " + " ".join(str(v) for v in result.solution["path"]))
    if result.pareto and len(result.pareto) > 1:
        chosen = result.stats.get("chosen_index")
        lines.append(f"pareto front: {len(result.pareto)} points (distance m, expected "
                     "interventions)")
        for i, point in enumerate(result.pareto):
            mark = "  <- chosen" if i == chosen else ""
            lines.append(f"  {_number(point.objectives['distance'])}  "
                         f"{_number(point.objectives['expected_interventions'], 3)}{mark}")
    total = result.stats.get("total_seconds")
    lines.append(f"solver:  {result.solver}   time: {_number(total, 3)} s   "
                 f"(MILP solves {result.stats.get('milp_solves', 0)})")
    return "\n".join(lines)
