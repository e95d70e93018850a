"""``maneuver bench itinerary``: the exact solvers, measured (thesis §3.3.5).

Table A reproduces the layout of thesis Table 3.5: for |M| in {5, 7, 9, 11, 12} on a
22-node terrain graph, instances from Algorithm 1, the average node visits and
seconds of every exact stack, with a per-instance time limit (T/O as in the
thesis), printed beside the thesis' figures.  Table B scales the closure MILP (and
Held-Karp while it fits) to |M| = 20, 50, 100, 200 on a 1000-node random graph
(p = 0.1, weights 1-100) and on a 200-node terrain graph.

Every row is appended to the CSV as soon as it is measured, so an interrupted run
keeps what it did; ``--resume`` skips the rows already in the CSV.  All exact
stacks must agree on every instance: a disagreement is reported and makes the
command exit 1.

``--guided`` runs the learned-guidance tables of :mod:`.guided_bench` instead.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from maneuver.batch import (
    add_batch_arguments,
    check_batch_arguments,
    check_positive,
    check_stacks,
    comma_names,
    read_rows,
    run_into_csv,
)
from maneuver.budget import Budget
from maneuver.errors import ConfigError
from maneuver.executors import executor_from_args
from maneuver.plotting import finish_axes, pyplot_or_none, save_figure
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.experiments.table_cells import format_count
from maneuver.problems.itinerary.experiments.thesis_figures import (
    MANDATORY_COUNTS,
    SCALING_TARGETS,
    TABLE_3_5,
    THESIS_ROW_OF_STACK,
)
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.shortest_paths import ALL_PAIRS_MAX_NODES, shortest_paths
from maneuver.result import Status

TABLE_A_STACKS = ("itinerary/dp", "itinerary/bnb", "itinerary/bnb-plain", "itinerary/astar",
                  "itinerary/flow", "itinerary/closure_milp", "itinerary")
#: Stacks too slow for large |M| are skipped above these sizes in Table B.
TABLE_B_STACKS = {"itinerary": 10_000, "itinerary/closure_milp": 10_000, "itinerary/dp": 20}
#: The reference solvers measured beside ours (``--references``), and the largest
#: |M| each gets in table B (CP-SAT's circuit model grows as |M|²).
REFERENCE_LARGEST = {"cpsat": 100, "lkh3": 10_000, "ortools": 10_000}
#: The references that prove (their rows count proven optima; the others only cost).
PROVING_REFERENCES = ("cpsat",)
DEFAULT_REFERENCES = "cpsat,lkh3"
SCALING_COUNTS = (20, 50, 100, 200)

#: Which counter stands for "node visits" in each stack's stats.
VISIT_COUNTER = ("nodes", "states", "states_expanded", "mip_nodes", "lp_solves")

CSV_FIELDS = ("table", "graph", "k", "k_asked", "instance", "stack", "status", "objective", "bound",
              "seconds", "visits")


@dataclass(frozen=True)
class Job:
    """One measured solve: picklable so any executor can run it."""

    table: str
    graph_name: str
    k: int
    instance: int
    stack: str
    mission: Mission
    time_limit: float
    k_asked: int


def _reference_row(job: Job) -> dict[str, Any]:
    """One reference solver (``lkh3``, ``ortools``, ``cpsat``) on the mission's terminal
    matrix: the yardsticks a user compares the stacks with, in the same run."""
    from maneuver.problems.itinerary.experiments.local_search_references import (
        solve_reference,
    )
    from maneuver.problems.itinerary.paths.prepared import prepare

    outcome = solve_reference(job.stack, prepare(job.mission).costs, job.time_limit)
    status = "unknown" if outcome.order is None else \
        ("optimal" if outcome.proven else "feasible")
    return {"table": job.table, "graph": job.graph_name, "k": job.k, "k_asked": job.k_asked,
            "instance": job.instance, "stack": job.stack, "status": status,
            "objective": "" if outcome.cost is None else outcome.cost,
            "bound": "" if outcome.bound is None else outcome.bound,
            "seconds": outcome.seconds, "visits": ""}


def run_job(job: Job) -> dict[str, Any]:
    """Solve one mission with one stack or reference solver (in whatever process the
    executor picked)."""
    from maneuver.stack import load_stack

    if job.stack in REFERENCE_LARGEST:
        if job.mission.graph.n <= ALL_PAIRS_MAX_NODES:
            shortest_paths(job.mission.graph)
        return _reference_row(job)
    stack = _stack_cache.get(job.stack)
    if stack is None:
        stack = _stack_cache[job.stack] = load_stack(job.stack)
    if job.mission.graph.n <= ALL_PAIRS_MAX_NODES:  # per-graph work stays out of the timing
        shortest_paths(job.mission.graph)
    result = stack.solve(job.mission, Budget(time_limit=job.time_limit))
    visits = next((result.stats[c] for c in VISIT_COUNTER if c in result.stats), "")
    return {
        "table": job.table, "graph": job.graph_name, "k": job.k, "k_asked": job.k_asked,
        "instance": job.instance,
        "stack": job.stack, "status": str(result.status),
        "objective": "" if result.objective is None else result.objective,
        "bound": "" if result.bound is None else result.bound,
        "seconds": result.stats["total_seconds"], "visits": visits,
    }


_stack_cache: dict[str, Any] = {}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver bench itinerary``."""
    parser.add_argument("--tables", default="AB", help="which tables: A, B or AB")
    parser.add_argument("--per-size", type=int, default=30,
                        help="instances per |M| in table A (thesis: hundreds)")
    parser.add_argument("--scaling-per-size", type=int, default=5,
                        help="instances per |M| in table B")
    parser.add_argument("--time-limit", type=float, default=30.0,
                        help="seconds per solve; a solve that hits it counts as T/O")
    parser.add_argument("--scaling-counts", default=",".join(map(str, SCALING_COUNTS)),
                        help="table B: the mandatory-node counts |M| measured, comma-separated")
    parser.add_argument("--stacks", default=",".join(TABLE_A_STACKS),
                        help="stacks measured in table A")
    parser.add_argument("--references", default=DEFAULT_REFERENCES, metavar="LIST",
                        help="reference solvers measured beside ours on the same missions "
                             "(cpsat, lkh3, ortools; 'none': no reference; extra 'bench')")
    parser.add_argument("--seed", type=int, default=2024,
                        help="seeds the graphs and missions (recorded with every row)")
    add_batch_arguments(parser, out=Path("bench-out/itinerary"),
                        out_help="folder for the CSV, the text report and the PNG plots")
    from maneuver.problems.itinerary.experiments.guided_plan import add_guided_arguments

    add_guided_arguments(parser)


def table_a_graph(seed: int) -> Graph:
    """A 22-node terrain graph standing for the thesis' AUGV crisis graph G3."""
    return generators.terrain_graph(22, seed=seed)


def _pick(missions: list[Mission], count: int, seed: int) -> list[Mission]:
    import numpy as np

    if len(missions) <= count:
        return missions
    chosen = np.random.default_rng(seed).choice(len(missions), size=count, replace=False)
    return [missions[i] for i in sorted(chosen)]


def table_a_jobs(args: argparse.Namespace) -> list[Job]:
    """Algorithm 1 instances on the 22-node terrain, for every stack of table A."""
    graph = table_a_graph(args.seed)
    stacks = comma_names(args.stacks) + args.reference_names
    jobs = []
    for k in MANDATORY_COUNTS:
        missions = generators.algorithm1_instances(graph, gamma=1, delta=k, seed=args.seed + k)
        for number, mission in enumerate(_pick(missions, args.per_size, args.seed + k)):
            for stack in stacks:
                jobs.append(Job("A", "terrain-22", k, number, stack, mission, args.time_limit,
                                k))
    return jobs


def table_b_jobs(args: argparse.Namespace) -> list[Job]:
    """Large |M|: 1000-node random graph (p = 0.1) and 200-node terrain."""
    counts = [int(c) for c in comma_names(args.scaling_counts)]
    graphs = {
        "random-1000": generators.random_connected_graph(1000, 0.1, seed=args.seed),
        "terrain-200": generators.terrain_graph(200, seed=args.seed),
    }
    jobs = []
    for name, graph in graphs.items():
        for k_asked in counts:
            k = min(k_asked, graph.n - 2)
            missions = generators.uniform_instances(graph, args.scaling_per_size, k,
                                                    seed=args.seed + k)
            chosen = {**TABLE_B_STACKS, **{name: REFERENCE_LARGEST[name]
                                           for name in args.reference_names}}
            for number, mission in enumerate(missions):
                for stack, largest in chosen.items():
                    if k <= largest:
                        jobs.append(Job("B", name, k, number, stack, mission, args.time_limit,
                                        k_asked))
    return jobs


def _key(row: dict[str, Any]) -> tuple[str, str, int, int, str]:
    return (row["table"], row["graph"], int(row["k"]), int(row["instance"]), row["stack"])


def check_arguments(args: argparse.Namespace, host: Any) -> None:
    """Refuse a bad option before any work starts (a :class:`ConfigError` naming it)."""
    tables = args.tables.strip().upper()
    if not tables or set(tables) - {"A", "B"}:
        raise ConfigError("expected A, B or AB", field="--tables", value=args.tables)
    for flag, value in (("--per-size", args.per_size),
                        ("--scaling-per-size", args.scaling_per_size)):
        check_positive(value, flag, integer=True)
    check_positive(args.time_limit, "--time-limit")
    if args.seed < 0:
        raise ConfigError("expected a seed >= 0", field="--seed", value=args.seed)
    if "B" in tables:
        try:
            counts = [int(c) for c in comma_names(args.scaling_counts)]
        except ValueError:
            raise ConfigError("expected comma-separated positive integers, e.g. 20,50",
                              field="--scaling-counts", value=args.scaling_counts) from None
        if not counts or min(counts) < 1:
            raise ConfigError("expected comma-separated positive integers, e.g. 20,50",
                              field="--scaling-counts", value=args.scaling_counts)
    if "A" in tables:
        stacks = comma_names(args.stacks)
        if not stacks:
            raise ConfigError("no stack given", field="--stacks", value=args.stacks)
        check_stacks(stacks, "itinerary", host)
    args.reference_names = _references(args.references)
    check_batch_arguments(args)
    if getattr(args, "guided", False):
        from maneuver.problems.itinerary.experiments.guided_plan import check_guided_arguments

        args.guided_parsed = check_guided_arguments(args)



def _references(text: str) -> list[str]:
    """The installed reference solvers named by ``--references`` (a missing library is
    a warning, an unknown name an error)."""
    from maneuver.problems.itinerary.experiments.local_search_references import (
        reference_missing,
    )

    names = [] if text.strip().lower() == "none" else comma_names(text)
    unknown = [name for name in names if name not in REFERENCE_LARGEST]
    if unknown:
        raise ConfigError(f"unknown reference {unknown[0]!r}; known: "
                          f"{', '.join(REFERENCE_LARGEST)}, none", field="--references",
                          value=text)
    installed = []
    for name in names:
        missing = reference_missing(name)
        if missing:
            print(f"maneuver: warning: {missing}", file=sys.stderr)
        else:
            installed.append(name)
    return installed


def _number(text: Any) -> float | None:
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _thesis_seconds(value: object) -> str:
    """A time of thesis Table 3.5 with its unit (``0.26 s``); ``-`` where blank."""
    if value is None:
        return "-"
    return f"{value:g} s" if isinstance(value, float | int) else str(value)


def _format_seconds(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value * 1000:.2f} ms" if value < 1 else f"{value:.2f} s"


def summarize(rows: list[dict[str, Any]]) -> dict[tuple[str, str, str, int], dict[str, Any]]:
    """Per (table, graph, stack, k): mean visits, mean/median seconds, time-outs, the |M|
    asked for (a graph of n nodes holds at most n - 2 mandatory nodes)."""
    groups: dict[tuple[str, str, str, int], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(row["table"], row["graph"], row["stack"], int(row["k"]))].append(row)
    summary = {}
    for key, members in groups.items():
        proven = [r for r in members if r["status"] == Status.OPTIMAL.value]
        if key[2] in REFERENCE_LARGEST and key[2] not in PROVING_REFERENCES:
            proven = [r for r in members if r["status"] == Status.FEASIBLE.value]
        seconds = [float(r["seconds"]) for r in proven]
        visits = [v for v in (_number(r["visits"]) for r in proven) if v is not None]
        summary[key] = {
            "count": len(members),
            "timeouts": len(members) - len(proven),
            "mean_seconds": statistics.fmean(seconds) if seconds else None,
            "median_seconds": statistics.median(seconds) if seconds else None,
            "mean_visits": statistics.fmean(visits) if visits else None,
            "k_asked": int(members[0].get("k_asked") or key[3]),
        }
    return summary


def disagreements(rows: list[dict[str, Any]]) -> list[str]:
    """Instances on which two proven-optimal stacks report different costs."""
    optimum: dict[tuple[str, str, int, int], tuple[str, float]] = {}
    problems = []
    for row in rows:
        if row["status"] != Status.OPTIMAL.value:
            continue
        key = (row["table"], row["graph"], int(row["k"]), int(row["instance"]))
        value = float(row["objective"])
        if key in optimum:
            other, reference = optimum[key]
            if not math.isclose(value, reference, rel_tol=1e-7, abs_tol=1e-6):
                problems.append(f"{key}: {row['stack']} says {value}, {other} says {reference}")
        else:
            optimum[key] = (row["stack"], value)
    return problems


def print_table_a(summary: dict, stacks: list[str], out: Any) -> None:
    """Table 3.5 layout, our figures beside the thesis'."""
    print("\nTable A - exact solvers on a 22-node terrain, Algorithm 1 instances "
          "(thesis Table 3.5, graph G3)", file=out)
    header = f"{'|M|':<34}" + "".join(f"{k:>22}" for k in MANDATORY_COUNTS)
    print(header, file=out)
    for stack in stacks:
        cells_v, cells_t = [], []
        for k in MANDATORY_COUNTS:
            entry = summary.get(("A", "terrain-22", stack, k))
            if entry is None:
                cells_v.append("")
                cells_t.append("")
                continue
            timeouts = f" ({entry['timeouts']} T/O)" if entry["timeouts"] else ""
            cells_v.append(format_count(entry["mean_visits"]))
            cells_t.append(_format_seconds(entry["mean_seconds"]) + timeouts)
        print(f"{stack}", file=out)
        if stack in REFERENCE_LARGEST:  # a library on the terminal matrix: no visits
            print(f"{'  avg time (reference)':<34}" + "".join(f"{c:>22}" for c in cells_t),
                  file=out)
            continue
        print(f"{'  avg visits (ours)':<34}" + "".join(f"{c:>22}" for c in cells_v), file=out)
        print(f"{'  avg time (ours)':<34}" + "".join(f"{c:>22}" for c in cells_t), file=out)
        row = THESIS_ROW_OF_STACK.get(stack)
        if row:
            visits, seconds = TABLE_3_5[row]
            print(f"{'  avg visits (thesis ' + row + ')':<34}"
                  + "".join(f"{v!s:>22}" for v in visits), file=out)
            print(f"{'  avg time (thesis ' + row + ')':<34}"
                  + "".join(f"{_thesis_seconds(s):>22}" for s in seconds), file=out)


def target_verdict(entry: dict[str, Any]) -> str:
    """``met`` when every solve was proven optimal and the median is within the
    target of its |M|, ``missed`` otherwise, ``""`` for a |M| without a target."""
    target = SCALING_TARGETS.get(entry["k_asked"])
    if target is None:
        return ""
    median = entry["median_seconds"]
    if entry["timeouts"] or median is None or median > target:
        return "missed"
    return "met"


def print_table_b(summary: dict, out: Any) -> None:
    """Scaling to many mandatory nodes, with the targets, each marked met or missed."""
    print("\nTable B - many mandatory nodes (median seconds of proven optima)", file=out)
    keys = sorted({(g, s, k) for (t, g, s, k) in summary if t == "B"})
    print(f"{'graph':<14}{'stack':<26}{'|M|':>6}{'solved':>10}{'median':>14}{'mean':>14}"
          f"{'target':>12}", file=out)
    verdicts = []
    for graph, stack, k in keys:
        entry = summary[("B", graph, stack, k)]
        ours = stack not in REFERENCE_LARGEST  # the targets are ours to meet
        target = SCALING_TARGETS.get(entry["k_asked"]) if ours else None
        verdict = target_verdict(entry) if ours else ""
        solved = f"{entry['count'] - entry['timeouts']}/{entry['count']}"
        print(f"{graph:<14}{stack:<26}{k:>6}{solved:>10}"
              f"{_format_seconds(entry['median_seconds']):>14}"
              f"{_format_seconds(entry['mean_seconds']):>14}"
              f"{'' if target is None else _format_seconds(target):>12}"
              f"{verdict and ' -> ' + verdict}", file=out)
        if verdict:
            verdicts.append((verdict, f"{graph} {stack} |M|={k}"))
    if verdicts:
        missed = [where for verdict, where in verdicts if verdict == "missed"]
        met = len(verdicts) - len(missed)
        line = f"targets: {met} met, {len(missed)} missed"
        print(line + (f": {', '.join(missed)}" if missed else ""), file=out)
    if any(stack in REFERENCE_LARGEST for _, stack, _ in keys):
        print("references on the same terminal matrices (shortest paths excluded): cpsat "
              "counts its proven optima; lkh3 and ortools prove nothing, their 'solved' "
              "counts answers", file=out)


def plot(summary: dict, path_a: Path, path_b: Path) -> list[Path]:
    """Figure 3.7-like plot of table A, and a scaling plot of table B: the PNGs written
    (none without matplotlib, or for a table without proven optima)."""
    plt = pyplot_or_none()
    if plt is None:
        return []
    written = []
    for table, path, title in (("A", path_a, "22-node terrain (thesis Fig. 3.7 layout)"),
                               ("B", path_b, "many mandatory nodes")):
        series: dict[tuple[str, str], list[tuple[int, float]]] = defaultdict(list)
        for (t, graph, stack, k), entry in summary.items():
            if t == table and entry["mean_seconds"] is not None:
                series[(graph, stack)].append((k, entry["median_seconds"]))
        if not series:
            continue
        figure, axes = plt.subplots(figsize=(7, 4.5))
        for (graph, stack), points in sorted(series.items()):
            points.sort()
            label = stack if table == "A" else f"{stack} ({graph})"
            axes.plot([p[0] for p in points], [p[1] for p in points], marker="o", label=label)
        if table == "A":
            for row, (_, seconds) in TABLE_3_5.items():
                points = [(k, s) for k, s in zip(MANDATORY_COUNTS, seconds, strict=True)
                          if isinstance(s, float)]
                if points:
                    axes.plot([p[0] for p in points], [p[1] for p in points], linestyle="--",
                              marker="x", alpha=0.6, label=f"thesis {row} (mean, i5 laptop)")
        axes.set_yscale("log")
        axes.set_xlabel("mandatory nodes |M|")
        axes.set_ylabel("solve time of proven optima (s): ours median")
        axes.set_title(title)
        finish_axes(axes, log=True)
        save_figure(plt, figure, path, dpi=120)
        written.append(path)
    return written


def written_list(paths: list[Path]) -> str:
    """``a, b and c``: the files written, each named."""
    names = [str(p) for p in paths]
    return names[0] if len(names) == 1 else f"{', '.join(names[:-1])} and {names[-1]}"


def run(args: argparse.Namespace, host: Any) -> int:
    """Measure, print beside the thesis, write CSV and PNG."""
    check_arguments(args, host)
    executor = executor_from_args(args, host, defaults={"progress": False})
    if getattr(args, "guided", False):  # the learned-guidance tables (guided_bench.py)
        from maneuver.problems.itinerary.experiments.guided_bench import run_guided

        return run_guided(args, args.guided_parsed, executor)
    csv_path = args.out / "itinerary.csv"
    previous = read_rows(csv_path, CSV_FIELDS, optional=("k_asked",), key=_key) \
        if args.resume else []
    args.out.mkdir(parents=True, exist_ok=True)
    done = {_key(row) for row in previous}
    jobs: list[Job] = []
    if "A" in args.tables.upper():
        jobs += table_a_jobs(args)
    if "B" in args.tables.upper():
        jobs += table_b_jobs(args)
    todo = [job for job in jobs if (job.table, job.graph_name, job.k, job.instance, job.stack)
            not in done]
    rows = run_into_csv(executor, run_job, todo, csv_path, CSV_FIELDS, previous=previous,
                        label="bench itinerary",
                        describe=lambda row: f"{row['stack']} |M|={row['k']}")
    summary = summarize(rows)
    stacks = comma_names(args.stacks) + args.reference_names
    report_path = args.out / "itinerary.txt"
    with report_path.open("w") as report:
        for out in (sys.stdout, report):
            if "A" in args.tables.upper():
                print_table_a(summary, stacks, out)
            if "B" in args.tables.upper():
                print_table_b(summary, out)
    pngs = plot(summary, args.out / "itinerary-table-a.png", args.out / "itinerary-table-b.png")
    print(f"\nwrote {written_list([csv_path, report_path, *pngs])}")
    problems = disagreements(rows)
    for problem in problems:
        print(f"maneuver: error: exact solvers disagree: {problem}", file=sys.stderr)
    return 1 if problems else 0
