"""``maneuver bench local-search``: hundreds of mandatory nodes, thesis Table 4.2 layout
(§4.3.3).

A random graph of the thesis' setting (``--nodes 1000 --p 0.1``, weights 1-100) or
``--graph FILE``; for every ``|M|`` of ``--sizes``, ``--instances`` missions by
Algorithm 1 (§4.3.3 uses it for the benchmark, not the uniform draws of training).
Every mission is solved by each method (``--methods``):

- ``2-opt/random``, ``2-opt/nn``, ``2-opt/gcn``: solver ``local`` without a bound,
  the start order then ``local_search`` with 2-opt moves only and no kick, i.e. the
  thesis' 2-opt run to convergence (its Algorithm 8 re-prices the whole order per
  move; ours prices a move in O(1)), capped by ``--descent-time-limit``.  The GCN
  start is the graph-agnostic model of ``--model``; its inference is in the seconds;
- ``local/gcn``: ``itinerary/local`` started from the GCN's order (Figure 4.3);
- ``default``: the default stack ``itinerary`` at ``--time-limit`` (its own row: what
  a user gets without choosing); ``default-cli``: the same through ``maneuver solve
  GRAPH INSTANCE --time-limit`` in a fresh process, its seconds the command's wall
  time (start-up, reading the graph file and the mission's shortest paths included);
- ``local``, ``local-fast``: the stacks ``itinerary/local`` and
  ``itinerary/local-fast`` (when ``fast_tsp`` imports) at ``--time-limit``, with the
  certified gap of the closure MILP's cut LP;
- ``local-prove``, ``local-fast-prove``, ``default-prove``: ``itinerary/local-prove``,
  ``itinerary/local-fast-prove`` and the default stack on the first
  ``--prove-sample`` missions of each size at ``--prove-time-limit``;
- ``lkh3``, ``ortools``, ``cpsat`` (on the prove sample, at ``--prove-time-limit``):
  the reference solvers of
  :mod:`~maneuver.problems.itinerary.experiments.local_search_references` (extra ``bench``;
  ``--no-references`` leaves them out).

Every solve of ours goes through ``Stack.solve``.  Rows are appended to
``local-search.csv`` as jobs finish (``--resume`` keeps those done); the report
(:mod:`~maneuver.problems.itinerary.experiments.local_search_report`) prints the thesis'
figures beside ours.  A found cost below a certified lower bound of the same
mission is a bug: it is reported and the command exits 1.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from maneuver.batch import (
    add_batch_arguments,
    check_batch_arguments,
    check_positive,
    comma_names,
    csv_cell,
    distinct_integers,
    read_rows,
    run_into_csv,
)
from maneuver.budget import Budget
from maneuver.errors import ConfigError, ManeuverError, ModelError
from maneuver.executors import executor_from_args
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.experiments.local_search_references import (
    REFERENCES,
    reference_missing,
    solve_reference,
)
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.shortest_paths import ALL_PAIRS_MAX_NODES, shortest_paths
from maneuver.stack import stack_from_text

__all__ = ["CSV_FIELDS", "METHODS", "add_arguments", "check_arguments", "run", "run_job"]

DESCENTS = {"2-opt/random": "random_order", "2-opt/nn": "nearest_neighbour",
            "2-opt/gcn": "gcn_order"}
NAMED = {"default": "itinerary", "local": "itinerary/local",
         "local-fast": "itinerary/local-fast", "local-prove": "itinerary/local-prove",
         "local-fast-prove": "itinerary/local-fast-prove", "default-prove": "itinerary"}
#: the methods that need fast-tsp (extra ``fast``)
FAST = ("local-fast", "local-fast-prove")
#: the methods run on the first ``--prove-sample`` missions only, at ``--prove-time-limit``
PROVING = ("local-prove", "local-fast-prove", "default-prove", "cpsat")
#: ``itinerary/local`` started from the GCN's order instead of nearest neighbour.
LOCAL_GCN = "local/gcn"
#: the methods that read the GCN checkpoint
GUIDED = ("2-opt/gcn", LOCAL_GCN)
#: The default stack through ``maneuver solve GRAPH INSTANCE`` in a fresh process
#: (start-up, reading and shortest paths included: experiments/cli_runs.py).
CLI_METHOD = "default-cli"
METHODS: tuple[str, ...] = (*DESCENTS, *NAMED, CLI_METHOD, LOCAL_GCN, *REFERENCES)
DEFAULT_MODEL = "package:maneuver.problems.itinerary.learning/gcn-agnostic.pt"
DEFAULT_SIZES = "300,500,700"

CSV_FIELDS = ("graph", "k", "instance", "method", "status", "cost", "bound", "gap", "seconds",
              "inference_seconds", "time_limit", "note")


# -- options --------------------------------------------------------------------------

def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver bench local-search``."""
    parser.add_argument("--graph", type=Path, default=None, metavar="FILE",
                        help="the graph (default: a generated G(n, p) of --nodes/--p/--seed)")
    parser.add_argument("--nodes", type=int, default=1000, help="generated graph: nodes")
    parser.add_argument("--p", type=float, default=0.1,
                        help="generated graph: edge probability (thesis §4.3.3: 0.1)")
    parser.add_argument("--seed", type=int, default=2024,
                        help="seeds the graph, the missions (seed + |M|) and random orders")
    parser.add_argument("--sizes", default=DEFAULT_SIZES, metavar="LIST",
                        help="the |M| measured, comma-separated (thesis: 300,500,700)")
    parser.add_argument("--instances", type=int, default=100,
                        help="Algorithm 1 missions per |M| (thesis: 100)")
    parser.add_argument("--time-limit", type=float, default=2.0,
                        help="seconds of local, local-fast and OR-Tools per mission")
    parser.add_argument("--descent-time-limit", type=float, default=300.0,
                        help="cap on the converged 2-opt columns (they stop when no move "
                             "improves, normally far sooner)")
    parser.add_argument("--prove-sample", type=int, default=5,
                        help="local-prove on the first N missions of each |M| (0: none)")
    parser.add_argument("--prove-time-limit", type=float, default=60.0,
                        help="seconds of local-prove per mission")
    parser.add_argument("--model", default=None, metavar="CHECKPOINT",
                        help="graph-agnostic GCN of 2-opt/gcn (architecture "
                             f"gcn-itinerary-agnostic; default {DEFAULT_MODEL})")
    parser.add_argument("--methods", default=",".join(METHODS), metavar="LIST",
                        help="the methods measured, comma-separated")
    parser.add_argument("--no-references", action="store_true",
                        help="leave out LKH-3 (elkai) and OR-Tools")
    add_batch_arguments(parser, out=Path("bench-out/local-search"),
                        out_help="folder for the CSV, the text report and the PNG")


@dataclass
class Plan:
    """What the checked options say: the graph, the sizes, the methods to run, the
    stack text of each method of ours, and why a method is not measured."""

    graph: Graph
    graph_name: str
    sizes: list[int]
    methods: list[str]
    stacks: dict[str, str]
    missing: dict[str, str]


def _graph(args: argparse.Namespace) -> tuple[Graph, str]:
    if args.graph is not None:
        from maneuver.problems.itinerary.formats.io import read_graph

        graph = read_graph(args.graph)
        name, flag, value = args.graph.stem, "--graph", str(args.graph)
    else:
        if isinstance(args.nodes, bool) or args.nodes < 4:
            raise ConfigError("expected at least 4 nodes", field="--nodes", value=args.nodes)
        if not 0 < args.p <= 1:
            raise ConfigError("expected a probability in (0, 1]", field="--p", value=args.p)
        graph = generators.random_connected_graph(args.nodes, args.p, seed=args.seed)
        name = f"random-{args.nodes}-p{args.p:g}-s{args.seed}"
        flag, value = "--nodes", args.nodes
    if graph.n > ALL_PAIRS_MAX_NODES:
        raise ConfigError(f"Algorithm 1 needs all-pairs shortest paths: at most "
                          f"{ALL_PAIRS_MAX_NODES} nodes, this graph has {graph.n}",
                          field=flag, value=value)
    return graph, name


def _checkpoint(given: str | None) -> tuple[str | None, str | None]:
    """The GCN checkpoint to use and, when there is none, why (torch missing, the
    default one not installed); an explicitly named one that does not exist is
    refused."""
    try:
        import torch  # noqa: F401
    except ImportError:
        return None, "2-opt/gcn: not installed (torch: pip install 'maneuver[learn]')"
    from maneuver.plugins.learning.locations import resolve_checkpoint

    location = given or DEFAULT_MODEL
    try:
        found = resolve_checkpoint(location)
    except ModelError as error:
        if given is None:
            return None, f"2-opt/gcn: no packaged checkpoint ({DEFAULT_MODEL}); name one " \
                         "with --model"
        raise ConfigError(str(error), field="--model", value=given) from None
    return (location if location.startswith("package:") else str(Path(str(found)).resolve()),
            None)


def descent_stack_text(start: str, seed: int, checkpoint: str | None = None) -> str:
    """The stack of a converged-2-opt column: ``start`` order, then 2-opt moves only,
    no kick, no bound (the thesis' baseline of Table 4.2, with O(1) move deltas)."""
    text = (f'problem = "itinerary"\ndescription = "bench local-search: 2-opt from {start}"\n'
            '\n[solver]\nname = "local"\nbound = "none"\n\n[[heuristics]]\n'
            f'name = "{start}"\n')
    if start == "random_order":
        text += f"seed = {seed}\n"
    text += '\n[[heuristics]]\nname = "local_search"\nor_opt = false\nmax_kicks = 0\n'
    if checkpoint is not None:
        text += ('\n[model]\nname = "gcn_itinerary_agnostic"\n'
                 f"checkpoint = {json.dumps(checkpoint)}\n")
    return text


def local_gcn_stack_text(local_text: str, checkpoint: str | None) -> str:
    """``itinerary/local`` with the GCN's recursive order as its start (§4.3.1, Figure
    4.3: the GCN starts the local search), the inference inside the budget."""
    text = local_text.replace('name = "nearest_neighbour"', 'name = "gcn_order"')
    if text == local_text:
        raise ValueError("itinerary/local no longer starts from 'nearest_neighbour'")
    return text + ('\n[model]\nname = "gcn_itinerary_agnostic"\n'
                   f"checkpoint = {json.dumps(checkpoint)}\n")


def check_arguments(args: argparse.Namespace, host: Any) -> Plan:
    """Refuse a bad option before any work starts (one-line :class:`ConfigError`), and
    say which methods run."""
    check_positive(args.instances, "--instances", integer=True)
    for flag, value in (("--time-limit", args.time_limit),
                        ("--descent-time-limit", args.descent_time_limit),
                        ("--prove-time-limit", args.prove_time_limit)):
        check_positive(value, flag)
    if args.prove_sample < 0:
        raise ConfigError("expected a count >= 0", field="--prove-sample",
                          value=args.prove_sample)
    if args.seed < 0:
        raise ConfigError("expected a seed >= 0", field="--seed", value=args.seed)
    sizes = distinct_integers(args.sizes, "--sizes", example="300,500,700")
    methods = comma_names(args.methods)
    unknown = [m for m in methods if m not in METHODS]
    if not methods or unknown:
        raise ConfigError(f"unknown method {unknown[0] if unknown else ''!r}; known: "
                          f"{', '.join(METHODS)}", field="--methods", value=args.methods)
    if args.no_references:
        methods = [m for m in methods if m not in REFERENCES]
        if not methods:
            raise ConfigError("only reference methods named, and --no-references leaves "
                              "them out", field="--methods", value=args.methods)
    check_batch_arguments(args)
    graph, name = _graph(args)
    if max(sizes) > graph.n - 2:
        raise ConfigError(f"a graph of {graph.n} nodes holds at most {graph.n - 2} mandatory "
                          "nodes", field="--sizes", value=args.sizes)
    missing: dict[str, str] = {}
    checkpoint = None
    if any(method in methods for method in GUIDED):
        checkpoint, why = _checkpoint(args.model)
        if why:
            for method in GUIDED:
                if method in methods:
                    missing[method] = why.replace("2-opt/gcn", method)
    if any(method in methods for method in FAST):
        try:
            import fast_tsp  # noqa: F401
        except ImportError:
            for method in FAST:
                if method in methods:
                    missing[method] = f"{method}: not installed (fast-tsp: pip install " \
                                      "'maneuver[fast]')"
    for method in REFERENCES:
        why = reference_missing(method) if method in methods else None
        if why:
            missing[method] = why
    methods = [m for m in methods if m not in missing]
    stacks = _stack_texts(methods, args.seed, checkpoint, host)
    return Plan(graph, name, sizes, methods, stacks, missing)


def _stack_texts(methods: list[str], seed: int, checkpoint: str | None,
                 host: Any) -> dict[str, str]:
    """The TOML text of each method of ours, every one assembled once here so that a
    bad model is refused before any work (naming ``--model``)."""
    from maneuver.stack import named_stacks

    shipped = named_stacks(host)
    texts = {}
    for method in methods:
        if method in DESCENTS:
            texts[method] = descent_stack_text(DESCENTS[method], seed,
                                               checkpoint if method == "2-opt/gcn" else None)
        elif method in NAMED:
            texts[method] = shipped[NAMED[method]][1]
        elif method == LOCAL_GCN:
            texts[method] = local_gcn_stack_text(shipped["itinerary/local"][1], checkpoint)
        else:
            continue
        try:
            stack_from_text(texts[method], method, host)
        except ManeuverError as error:
            if method not in GUIDED:
                raise
            raise ConfigError(str(error), field="--model", value=checkpoint) from None
    return texts


# -- jobs -----------------------------------------------------------------------------

@dataclass(frozen=True)
class Job:
    """One measured solve (picklable): a stack's TOML text, or a reference method."""

    graph_name: str
    k: int
    instance: int
    method: str
    mission: Mission
    time_limit: float
    stack_text: str | None
    graph_file: Path | None = None


def _cli_row(job: Job, row: dict[str, Any]) -> dict[str, Any]:
    """``default-cli``: the command's answer, its wall seconds, its preparation."""
    from maneuver.problems.itinerary.experiments.cli_runs import solve_in_fresh_process

    assert job.graph_file is not None
    answer = solve_in_fresh_process(job.graph_file, job.mission, job.time_limit)
    stats = answer.get("stats", {})
    note = answer.get("note", "")
    if "prepare_seconds" in stats:
        note = (f"prepare {stats['prepare_seconds']:.3f} s, solver "
                f"{stats.get('total_seconds', 0.0):.3f} s")
    row.update(status=answer["status"], cost=csv_cell(answer.get("objective")),
               bound=csv_cell(answer.get("bound")), gap=csv_cell(answer.get("gap")),
               seconds=answer["wall_seconds"], note=note)
    return row


def run_job(job: Job) -> dict[str, Any]:
    """Solve one mission with one method, in whatever process the executor picked
    (the graph's shortest paths are computed first: per-graph work, out of timing)."""
    shortest_paths(job.mission.graph)
    row = {"graph": job.graph_name, "k": job.k, "instance": job.instance,
           "method": job.method, "time_limit": job.time_limit, "inference_seconds": "",
           "bound": "", "gap": "", "note": ""}
    if job.method == CLI_METHOD:
        return _cli_row(job, row)
    if job.stack_text is None:
        from maneuver.problems.itinerary.paths.prepared import prepare

        outcome = solve_reference(job.method, prepare(job.mission).costs, job.time_limit)
        if job.method == "lkh3":  # elkai takes no time limit
            row["time_limit"] = ""
        status = "optimal" if outcome.proven else "feasible"
        gap = None
        if outcome.bound is not None and outcome.cost:
            gap = max(0.0, (outcome.cost - outcome.bound) / outcome.cost)
        row.update(status=status if outcome.order is not None else "unknown",
                   cost=csv_cell(outcome.cost), bound=csv_cell(outcome.bound),
                   gap=csv_cell(gap), seconds=outcome.seconds, note=outcome.note)
        return row
    result = stack_from_text(job.stack_text, job.method).solve(job.mission,
                                                      Budget(time_limit=job.time_limit))
    stats = result.stats
    row.update(status=str(result.status), cost=csv_cell(result.objective),
               bound=csv_cell(result.bound), gap=csv_cell(result.gap),
               seconds=stats["total_seconds"],
               inference_seconds=csv_cell(stats.get("inference_seconds")))
    return row


def _key(row: dict[str, Any]) -> tuple[str, int, int, str]:
    return (row["graph"], int(row["k"]), int(row["instance"]), row["method"])


def missions_of(plan: Plan, args: argparse.Namespace) -> dict[int, list[Mission]]:
    """``--instances`` Algorithm 1 missions per ``|M|`` (seed ``--seed + |M|``; gamma 1,
    so one per kept pair, longest pairs first)."""
    paths = shortest_paths(plan.graph)
    return {k: generators.algorithm1_instances(plan.graph, gamma=1, delta=k,
                                               seed=args.seed + k, sp=paths,
                                               max_instances=args.instances)
            for k in plan.sizes}


def make_jobs(plan: Plan, args: argparse.Namespace, missions: dict[int, list[Mission]],
              graph_file: Path | None = None) -> list[Job]:
    """Every (mission, method) solve, mission after mission so that a partial run
    holds comparable rows."""
    limits = {**dict.fromkeys(PROVING, args.prove_time_limit),
              **dict.fromkeys(DESCENTS, args.descent_time_limit)}
    jobs = []
    for k, ms in missions.items():
        for number, mission in enumerate(ms):
            for method in plan.methods:
                if method in PROVING and number >= args.prove_sample:
                    continue
                jobs.append(Job(plan.graph_name, k, number, method, mission,
                                limits.get(method, args.time_limit),
                                plan.stacks.get(method), graph_file))
    return jobs


# -- the command ------------------------------------------------------------------------

def _graph_file(plan: Plan, args: argparse.Namespace) -> Path:
    """The graph file the ``default-cli`` commands read: ``--graph``, or the generated
    graph written once into ``--out``."""
    if args.graph is not None:
        return args.graph
    from maneuver.problems.itinerary.formats.io import write_graph

    path = args.out / f"{plan.graph_name}.json"
    if not path.is_file():
        write_graph(plan.graph, path)
    return path


def run(args: argparse.Namespace, host: Any) -> int:
    """Measure, write the CSV row by row, print the Table 4.2 layout, plot."""
    from maneuver.problems.itinerary.experiments import local_search_report as report

    plan = check_arguments(args, host)
    executor = executor_from_args(args, host, defaults={"progress": False})
    csv_path = args.out / "local-search.csv"
    previous = read_rows(csv_path, CSV_FIELDS, key=_key) if args.resume else []
    args.out.mkdir(parents=True, exist_ok=True)
    for line in plan.missing.values():
        print(f"maneuver: warning: {line}", file=sys.stderr)
    missions = missions_of(plan, args)
    graph_file = _graph_file(plan, args) if CLI_METHOD in plan.methods else None
    done = {_key(row) for row in previous}
    todo = [job for job in make_jobs(plan, args, missions, graph_file)
            if (job.graph_name, job.k, job.instance, job.method) not in done]
    rows = run_into_csv(executor, run_job, todo, csv_path, CSV_FIELDS, previous=previous,
                        label="bench local-search",
                        describe=lambda row: f"{row['method']} |M|={row['k']} "
                                             f"#{row['instance']}")
    ours = [row for row in rows if row["graph"] == plan.graph_name]
    setting = report.Setting(plan.graph_name, plan.graph.n, args.graph is None,
                             {k: len(ms) for k, ms in missions.items()}, args.time_limit,
                             args.prove_time_limit, list(plan.missing.values()))
    text_path = args.out / "local-search.txt"
    lines = report.report_lines(ours, setting)
    text_path.write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    png = report.plot(ours, args.out / "local-search.png")
    written = [csv_path, text_path] + ([png] if png else [])
    print(f"\nwrote {', '.join(str(p) for p in written)}"
          + ("" if png else " (no PNG: matplotlib missing)"))
    problems = report.bound_violations(ours)
    for problem in problems:
        print(f"maneuver: error: {problem}", file=sys.stderr)
    return 1 if problems else 0
