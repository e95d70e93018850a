"""``maneuver bench dtnu``: R-TDC stacks on the thesis' benchmarks B1-B3 (thesis §6.2.6).

The protocol of Figures 6.7-6.9: each of the 500 DTNUs of a benchmark is solved
with a per-instance time-out (30 s on B1, 60 s on B2, 180 s on B3); a solve either
finds an R-TDC strategy, proves the DTNU not R-TDC, or times out.  The figures plot,
for every allocated time t up to the time-out, how many instances a solver decides
within t.  We print that curve for every stack beside the numbers the thesis text
gives (:mod:`maneuver.problems.dtnu.experiments.thesis_figures`), write ``dtnu.csv``, a text
report and one PNG per benchmark.

With no options this is the thesis' whole protocol (B1-B3, 500 DTNUs each,
30/60/180 s); ``--sample N --time-limit S`` makes a quick run.  The thesis' files
are found by :mod:`.benchmark_data` (``--data``, ``$MANEUVER_DATA``, else
``../shared/benchmarks/dtnu-thesis`` relative to the repository root); without
them, ``--generate`` runs the same protocol on DTNUs of the thesis' generator
(§6.2.5) with the B1-B3 sizes, named ``B1-generated``...
(:mod:`maneuver.problems.dtnu.experiments.generated_benchmarks`), and
``--dynamic-only`` on those of them proven not strongly controllable, named
``B1-dynamic``... (:mod:`maneuver.problems.dtnu.experiments.dynamic_benchmarks`).
Every row says which part of the solve answered and with which proof, and the
report gives each benchmark's "hard core", the instances the strong check did not
settle (:mod:`maneuver.problems.dtnu.experiments.hard_core`).

Before the benchmarks, the worked example of Cimatti et al. (thesis Figure 6.2) is
solved with the first stack and its strategy printed.

Every row is appended to the CSV as soon as it is measured, so an interrupted run
keeps what it did; ``--resume`` skips the rows already in the CSV.

``--guided`` runs the learned-guidance comparison instead (MPNN-TS-X against
``dtnu/ts`` and ``dtnu/ts-plain``, Figure 6.10's architectures, §6.3's perroquet
timings): :mod:`.guided_plan` checks its options, :mod:`.guided_bench` runs it.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from maneuver.batch import (
    add_batch_arguments,
    check_batch_arguments,
    check_positive,
    check_stacks,
    read_rows,
    run_into_csv,
)
from maneuver.budget import Budget
from maneuver.errors import ConfigError
from maneuver.executors import executor_from_args
from maneuver.plotting import finish_axes, pyplot_or_none, save_figure
from maneuver.problems.dtnu.experiments.benchmark_data import (
    DATA_SUBFOLDER,
    DATA_VARIABLE,
    DEFAULT_STACKS,
    benchmark_instances,
    curve,
    curve_grid,
    labels_of,
    outcome_counts,
    selected,
    time_limit_of,
)
from maneuver.problems.dtnu.experiments.generated_benchmarks import (
    DISJUNCTS,
    check_seed,
    is_dynamic,
    is_generated,
    thesis_name,
)
from maneuver.problems.dtnu.experiments.guided_bench import run_guided
from maneuver.problems.dtnu.experiments.guided_plan import (
    add_guided_arguments,
    check_guided_arguments,
)
from maneuver.problems.dtnu.experiments.hard_core import (
    HARD_CORE_FIELDS,
    hard_core_cells,
    hard_core_lines,
)
from maneuver.problems.dtnu.experiments.thesis_figures import (
    BENCHMARKS,
    FIGURE_6_6,
    TARGET_DECIDED_FRACTION,
    TARGET_SECONDS,
    THESIS_SOLVER_OF_STACK,
)
from maneuver.problems.dtnu.formats.io import EXAMPLES, read_dtnus
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.status import DECIDED, DtnuStatus

CIMATTI_EXAMPLE = EXAMPLES / "cimatti-figure-6-2.json"
CSV_FIELDS = ("benchmark", "file", "instance", "name", "controllables", "uncontrollables",
              "stack", "time_limit", "seed", "status", "seconds", "nodes", "message",
              *HARD_CORE_FIELDS)


@dataclass(frozen=True)
class Job:
    """One measured solve: picklable so any executor can run it."""

    benchmark: str
    file: str
    instance: int
    stack: str
    dtnu: DTNU
    time_limit: float
    seed: int


_stack_cache: dict[str, Any] = {}


def run_job(job: Job) -> dict[str, Any]:
    """Solve one DTNU with one stack; a crash is recorded as status ``error``."""
    import maneuver.stack

    started = time.perf_counter()
    status, nodes, message, seconds = "error", "", "", None
    stats: dict[str, Any] = {}
    try:
        stack = _stack_cache.get(job.stack)
        if stack is None:
            stack = _stack_cache[job.stack] = maneuver.stack.load_stack(job.stack)
        result = stack.solve(job.dtnu, Budget(time_limit=job.time_limit))
        status, stats = str(result.status), result.stats
        nodes = stats.get("nodes", "")
        seconds = stats.get("total_seconds")
        message = result.message or ""
    except Exception as error:  # one bad instance must not end a long run
        message = f"{type(error).__name__}: {error}"
    if seconds is None:
        seconds = time.perf_counter() - started
    return {
        "benchmark": job.benchmark, "file": job.file, "instance": job.instance,
        "name": job.dtnu.name, "controllables": len(job.dtnu.controllables),
        "uncontrollables": len(job.dtnu.uncontrollables), "stack": job.stack,
        "time_limit": job.time_limit, "seed": job.seed, "status": status,
        "seconds": float(seconds), "nodes": nodes, "message": message.replace("\n", " "),
        **hard_core_cells(status, stats),
    }


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver bench dtnu``; the defaults are the thesis' protocol (§6.2.6)."""
    parser.add_argument("--benchmarks", default="B1,B2,B3",
                        help="which of B1 (10-20.txt), B2 (20-25.txt), B3 (25-30.txt)")
    parser.add_argument("--sample", type=int, default=None,
                        help="instances per benchmark: the first N of each file, or N "
                             "generated with --generate (default: 500, all of them, as the "
                             "thesis; a quick run: --sample 20 --time-limit 2; "
                             "--guided: 100)")
    parser.add_argument("--time-limit", type=float, default=None,
                        help="seconds per instance for every benchmark "
                             "(default: the thesis' 30/60/180 s for B1/B2/B3; --guided: 10)")
    parser.add_argument("--stacks", default=",".join(DEFAULT_STACKS),
                        help="comma-separated stacks, e.g. dtnu/ts,dtnu/ts-plain")
    parser.add_argument("--data", type=Path, default=None, metavar="DIR",
                        help=f"data root: the thesis' files in DIR/{DATA_SUBFOLDER.as_posix()} "
                             f"or DIR itself (default: ${DATA_VARIABLE}, else beside a "
                             "development checkout)")
    parser.add_argument("--generate", action="store_true",
                        help="instead of the thesis' files, DTNUs of its generator (§6.2.5) "
                             "with the B1/B2/B3 sizes, seeded by --seed, named "
                             "B1-generated...: other instances than the thesis'")
    parser.add_argument("--dynamic-only", action="store_true",
                        help="like --generate, keeping only DTNUs the exact "
                             "strong-controllability check proves not strongly "
                             "controllable (no fixed schedule solves them), named "
                             "B1-dynamic...; the same DTNUs as 'maneuver generate dtnu "
                             "--size B2 --not-strong --seed S'")
    add_batch_arguments(parser, out=Path("bench-out/dtnu"),
                        out_help="folder for dtnu.csv (--guided: dtnu-guided.csv), the text "
                                  "report and the PNG plots")
    parser.add_argument("--seed", type=int, default=2024,
                        help="seeds the DTNUs of --generate; recorded with every row (the "
                             "R-TDC stacks are deterministic)")
    add_guided_arguments(parser)


def check_arguments(args: argparse.Namespace, host: Any) -> None:
    """Refuse a bad option before any work starts (a :class:`ConfigError` naming it)."""
    names, stacks = selected(args)
    for name in names:
        if name not in BENCHMARKS:
            raise ConfigError(f"unknown DTNU benchmark; known: {', '.join(BENCHMARKS)}",
                              field="--benchmarks", value=name)
    check_positive(args.sample, "--sample", integer=True)
    check_positive(args.time_limit, "--time-limit")
    check_sources(args)
    if getattr(args, "generate", False) or getattr(args, "dynamic_only", False):
        check_seed(args.seed)
    check_stacks(stacks, "dtnu", host)
    check_batch_arguments(args)
    # MPNN-TS-X: its plan (guided_plan.py); a guided-only option without --guided: refused
    args.guided_plan = check_guided_arguments(args, host)


def check_sources(args: argparse.Namespace) -> None:
    """``--dynamic-only`` draws its own DTNUs: with ``--data`` (the thesis' files) or
    ``--generate`` (all the generator's DTNUs) the options contradict each other."""
    if not getattr(args, "dynamic_only", False):
        return
    if getattr(args, "data", None) is not None:
        raise ConfigError("--dynamic-only draws DTNUs of the thesis' generator and reads "
                          "no file: give --data or --dynamic-only, not both",
                          field="--data", value=str(args.data))
    if getattr(args, "generate", False):
        raise ConfigError("--generate keeps every DTNU drawn, --dynamic-only only those "
                          "proven not strongly controllable: give one of them",
                          field="--generate", value=True)


def make_jobs(args: argparse.Namespace) -> list[Job]:
    """Every (benchmark, instance, stack) solve asked for, stacks interleaved."""
    _, stacks = selected(args)
    jobs = []
    for label, file, dtnus in benchmark_instances(args):
        for number, dtnu in enumerate(dtnus):
            for stack in stacks:
                jobs.append(Job(label, file, number, stack, dtnu, time_limit_of(label, args),
                                args.seed))
    return jobs


def _key(row: dict[str, Any] | Job) -> tuple[str, int, str, float, int | None]:
    """What identifies a measurement: benchmark, instance, stack, time limit, and for a
    generated instance the seed that made it (another seed, another DTNU)."""
    if isinstance(row, Job):
        benchmark, instance, stack, limit, seed = (row.benchmark, row.instance, row.stack,
                                                   row.time_limit, row.seed)
    else:
        benchmark, instance, stack, limit, seed = (row["benchmark"], row["instance"],
                                                   row["stack"], row["time_limit"], row["seed"])
    return (benchmark, int(instance), stack, float(limit),
            int(seed) if is_generated(benchmark) else None)


def _cells(values: Iterable[object], width: int = 7) -> str:
    return "".join(f"{'-' if v is None else v!s:>{width}}" for v in values)


def benchmark_report(name: str, rows: list[dict[str, Any]], stacks: list[str],
                     timeout: float) -> list[str]:
    """The report of one benchmark: outcome counts, curves, thesis values, target,
    and the hard core (:func:`~.hard_core.hard_core_lines`).

    ``name`` is ``B1``... or a drawn stand-in ``B1-generated``, ``B1-dynamic``...:
    then the head says so, and the thesis' figures (of B1's files) are marked as for
    scale only, or as not comparable.
    """
    generated = is_generated(name)
    thesis = BENCHMARKS[thesis_name(name)]
    total = len({int(r["instance"]) for r in rows})
    lines = [*report_head(name, rows, timeout, total),
             f"{'stack':<40}{'strategy':>10}{'not R-TDC':>11}{'time-out':>10}{'error':>7}"
             f"{'late':>6}"]
    by_stack = {s: [r for r in rows if r["stack"] == s] for s in stacks}
    for stack, members in by_stack.items():
        c = outcome_counts(members)
        label = f"{stack} ({THESIS_SOLVER_OF_STACK.get(stack, 'ours')})"
        lines.append(f"{label:<40}{c['strategy']:>10}{c['not_rtdc']:>11}{c['timeout']:>10}"
                     f"{c['error']:>7}{c['late']:>6}")
    lines.append(f"{'thesis (all solvers)':<40}{'':>10}{thesis.not_controllable_proven:>11}")
    grid = curve_grid(timeout)
    lines.append(f"instances decided (solved) within allocated time t (thesis {thesis.figure})")
    lines.append(f"{'t (s)':<40}" + _cells(f"{t:g}" for t in grid))
    for stack, members in by_stack.items():
        points = curve(members, grid)
        lines.append(f"{stack + ' decided':<40}" + _cells(p[1] for p in points))
        lines.append(f"{'  strategy found':<40}" + _cells(p[2] for p in points))
    at_timeout = {t: None for t in grid}
    of_files = f" ({thesis.file})" if generated else ""
    for solver, count in thesis.solved_at_timeout().items():
        cells = dict(at_timeout)
        if solver == "PYDC-SMT" and count == 0:
            cells = {t: 0 for t in grid}  # solves nothing: zero at every t
        elif thesis.timeout in cells:
            cells[thesis.timeout] = count
        lines.append(f"{'thesis ' + solver + of_files:<40}" + _cells(cells.values()))
    lines.extend(f"  thesis{of_files}: {remark}" for remark in thesis.remarks)
    baseline = by_stack.get("dtnu/ts-plain")
    if baseline is not None:
        base = curve(baseline, [timeout])[0][2]
        for stack, members in by_stack.items():
            if stack != "dtnu/ts-plain":
                ours = curve(members, [timeout])[0][2]
                gain = f"{(ours - base) / base * 100:+.0f}%" if base else "n/a (baseline 0)"
                lines.append(f"  gain of {stack} over dtnu/ts-plain at the time-out: {gain} "
                             f"(thesis{of_files} MPNN-TS-{thesis.best_mpnn_depth} over TS: "
                             f"{thesis.mpnn_gain_percent:+.0f}%)")
    if generated and thesis.name in TARGET_DECIDED_FRACTION:
        lines.append(f"  target: set on the thesis' {thesis.name} files, not computed on "
                     "generated DTNUs")
    lines.extend(target_lines(name, by_stack, timeout, total))
    lines.extend(hard_core_lines(name, by_stack))
    return lines


def report_head(name: str, rows: list[dict[str, Any]], timeout: float,
                total: int) -> list[str]:
    """The head of a benchmark's report: where its DTNUs come from (the thesis' file,
    the §6.2.5 generator, or its DTNUs proven not strongly controllable)."""
    thesis = BENCHMARKS[thesis_name(name)]
    sizes = (f"{thesis.controllables[0]}-{thesis.controllables[1]} controllables, "
             f"{thesis.uncontrollables[0]}-{thesis.uncontrollables[1]} uncontrollables")
    scale = f"thesis {thesis.figure}: {thesis.instances} instances, {thesis.timeout:g} s"
    if not is_generated(name):
        return [f"\n{name} ({thesis.file}: {sizes}), {total} instances, time-out "
                f"{timeout:g} s ({scale})"]
    seeds = sorted({str(r["seed"]) for r in rows})
    source = (f"thesis 6.2.5 generator, seed {', '.join(seeds) or '-'}: {sizes}, "
              f"{DISJUNCTS[0]}-{DISJUNCTS[1]} disjuncts per constraint")
    if not is_dynamic(name):
        return [f"\n{name} ({source}), {total} instances, time-out {timeout:g} s "
                f"(stand-in for {thesis.name}, {scale})",
                f"  note: generated DTNUs, not the thesis' {thesis.name} ({thesis.file}); the "
                f"thesis figures below are of {thesis.file}, for scale only"]
    from maneuver.problems.dtnu.experiments.dynamic_benchmarks import draw_counts

    counts = draw_counts(name, int(seeds[0])) if len(seeds) == 1 else None
    drawn = f"; {counts.line()}" if counts is not None else ""
    return [f"\n{name} ({source}; kept only when proven not strongly controllable"
            f"{drawn}), {total} instances, time-out {timeout:g} s ({thesis.name}'s sizes; "
            f"{scale})",
            f"  note: DTNUs no fixed schedule solves, not the thesis' {thesis.name} "
            f"({thesis.file}, mostly strongly controllable); the thesis figures below are "
            f"of {thesis.file}, not comparable with these"]


def target_lines(name: str, by_stack: dict[str, list[dict[str, Any]]], timeout: float,
                 total: int) -> list[str]:
    """Our target: decided >= 50% of B1 and >= 25% of B2 within 10 s."""
    fraction = TARGET_DECIDED_FRACTION.get(name)
    if fraction is None:
        return []
    head = f"  target: decided >= {fraction:.0%} of {name} within {TARGET_SECONDS:g} s"
    if timeout < TARGET_SECONDS:
        return [f"{head}: not computed (time-out {timeout:g} s < {TARGET_SECONDS:g} s)"]
    lines = []
    for stack, members in by_stack.items():
        decided = curve(members, [TARGET_SECONDS])[0][1]
        share = decided / total if total else 0.0
        verdict = "met" if share >= fraction else "missed"
        lines.append(f"{head}: {stack} {decided}/{total} = {share:.1%} -> {verdict}")
    return lines


def plot(name: str, rows: list[dict[str, Any]], stacks: list[str], timeout: float,
         path: Path) -> bool:  # False: matplotlib is missing, nothing written
    """Cumulative instances decided vs allocated time (Figures 6.7-6.9 layout)."""
    plt = pyplot_or_none()
    if plt is None:
        return False
    generated = is_generated(name)
    thesis = BENCHMARKS[thesis_name(name)]
    of_files = f", {thesis.file}'s instances, not these" if generated else ""
    figure, axes = plt.subplots(figsize=(7, 4.5))
    for stack in stacks:
        seconds = sorted(float(r["seconds"]) for r in rows
                         if r["stack"] == stack and r["status"] in DECIDED
                         and float(r["seconds"]) <= timeout)
        xs = [0.0, *seconds, timeout]
        ys = [0, *range(1, len(seconds) + 1), len(seconds)]
        axes.step(xs, ys, where="post", label=f"{stack} (ours)")
    for solver, count in thesis.solved_at_timeout().items():
        axes.plot([thesis.timeout], [count], marker="x", linestyle="none", markersize=9,
                  label=f"thesis {solver} at {thesis.timeout:g} s{of_files}")
    fraction = TARGET_DECIDED_FRACTION.get(name)
    total = len({int(r["instance"]) for r in rows})
    if fraction is not None and timeout >= TARGET_SECONDS:
        axes.plot([TARGET_SECONDS], [fraction * total], marker="^", linestyle="none",
                  label=f"target: {fraction:.0%} within {TARGET_SECONDS:g} s")
    axes.set_xlim(0, max(timeout, thesis.timeout if thesis.solved_at_timeout() else 0) * 1.02)
    axes.set_ylim(bottom=0)
    axes.set_xlabel("allocated time per instance (s)")
    axes.set_ylabel("instances decided within allocated time")
    source = ("thesis 6.2.5 generator, not strongly controllable" if is_dynamic(name)
              else "thesis 6.2.5 generator" if generated else thesis.file)
    axes.set_title(f"{name} ({source}), thesis {thesis.figure} layout")
    finish_axes(axes)
    save_figure(plt, figure, path, dpi=120)
    return True


def solve_example(stack_name: str, host: Any, out: list[TextIO]) -> bool:
    """Solve the Cimatti et al. DTNU (thesis Figure 6.2) and print its strategy."""
    import maneuver.stack

    dtnu = read_dtnus(CIMATTI_EXAMPLE)[0]
    stack = maneuver.stack.load_stack(stack_name, host=host)
    result = stack.solve(dtnu, Budget(time_limit=30.0))
    text = (result.solution or {}).get("text", "")
    for stream in out:
        print(f"Cimatti et al. example (thesis Figure 6.2) with {stack_name}: "
              f"{result.status!s}", file=stream)
        if text:
            print(text, file=stream)
    return result.status == DtnuStatus.CONTROLLABLE


def run(args: argparse.Namespace, host: Any) -> int:
    """Measure, print beside the thesis, write CSV, report and PNGs (``--guided``: the
    learned-guidance run of :mod:`.guided_bench` instead)."""
    check_arguments(args, host)
    executor = executor_from_args(args, host, defaults={"progress": False})
    if getattr(args, "guided_plan", None) is not None:
        return run_guided(args, args.guided_plan, executor, host)
    _, stacks = selected(args)
    names = labels_of(args)
    jobs = make_jobs(args)
    csv_path = args.out / "dtnu.csv"
    previous = read_rows(csv_path, CSV_FIELDS, optional=HARD_CORE_FIELDS,
                         key=_key) if args.resume else []
    args.out.mkdir(parents=True, exist_ok=True)
    report_path = args.out / "dtnu.txt"
    with report_path.open("w") as report:
        example_solved = solve_example(stacks[0], host, [sys.stdout, report])
    done = {_key(row) for row in previous}
    todo = [job for job in jobs if _key(job) not in done]
    rows = run_into_csv(executor, run_job, todo, csv_path, CSV_FIELDS, previous=previous,
                        label="bench dtnu",
                        describe=lambda row: f"{row['benchmark']} #{row['instance']} "
                                             f"{row['stack']} {row['status']}")
    wanted = {_key(job) for job in jobs}
    current = [row for row in rows if _key(row) in wanted]
    pngs: list[Path] = []
    with report_path.open("a") as report:
        for name in names:
            members = [r for r in current if r["benchmark"] == name]
            timeout = time_limit_of(name, args)
            for line in benchmark_report(name, members, stacks, timeout):
                print(line)
                print(line, file=report)
            png = args.out / f"dtnu-{name}.png"
            if plot(name, members, stacks, timeout, png):
                pngs.append(png)
        lines = ["\nthesis Figure 6.6 (Cimatti et al. 2016 benchmark, not shipped here):"]
        for line in lines + [f"  {text}" for text in FIGURE_6_6["lines"]]:
            print(line)
            print(line, file=report)
    files = [str(p) for p in (csv_path, report_path, *pngs)]
    print(f"\nwrote {', '.join(files[:-1])} and {files[-1]}")
    if not example_solved:
        print("maneuver: error: the Cimatti et al. example (thesis Figure 6.2) was not solved",
              file=sys.stderr)
    errors = [row for row in current if row["status"] == "error"]
    for row in errors[:10]:
        print(f"maneuver: error: {row['benchmark']} #{row['instance']} {row['stack']}: "
              f"{row['message']}", file=sys.stderr)
    return 0 if example_solved and not errors else 1
