"""``maneuver bench dtnu --guided``: MPNN-TS-X against the unguided tree searches
(thesis §6.2.6 Figures 6.7-6.10, §6.3).

Three sections, every solve one CSV row of ``dtnu-guided.csv`` (appended as
measured; ``--resume`` skips the rows already there):

1. **benchmarks** (Figures 6.7-6.9 layout): the first ``--sample`` (default 100)
   DTNUs of B1/B2/B3, each solved within ``--time-limit`` (default 10 s, our
   target) by the ``--baselines`` (``dtnu/ts``, our progress-first order, and
   ``dtnu/ts-plain``, the thesis' baseline TS) and by MPNN-TS-X for every X of
   ``--depths`` (default 5, 15, 60).  MPNN-TS-X is ``dtnu/ts`` with its child order
   replaced by ``mpnn_order`` (``max_depth = X``) and ``[model]`` the ``--model``
   checkpoint (default: the packaged one, as ``dtnu/mpnn-ts``): the two differ in the
   order of the d-OR children only, so any gain is the guidance's.  The model never
   saw these instances: it is trained on generated DTNUs only (§6.2.5; the thesis'
   too, l. 2577).  The MPNN runs inside the solve, so every curve counts its time,
   and the report gives the share of solve time spent encoding and in forward
   passes (``stats["child_order"]`` of :mod:`.learning.mpnn_order`).  Our
   headline, "MPNN-TS decides at least 20% more instances than ``dtnu/ts`` on B2
   and B3 at 10 s", is printed ``met`` or ``missed``.  Verdicts must agree: on an
   instance that ``dtnu/ts`` and an MPNN-TS both decide, both say the same (the
   child order never changes what is proved); a disagreement is a bug, printed on
   stderr and counted, and the run exits 1;
2. **architectures** (Figure 6.10): one model per ``--architectures`` entry
   (``LxW``, ``LxW-nores``: layers, node features, without residual connections),
   trained inside the bench on ``--dataset`` (JSON Lines of ``maneuver train dtnu
   --generate``) for ``--train-seconds`` each and cached in ``--out/models/`` (an
   interrupted or shorter training resumes), then MPNN-TS-``--architecture-depth``
   (thesis: 50) with each on the first ``--architecture-sample`` B2 DTNUs.  Without
   ``--dataset`` the section is skipped with one line;
3. **perroquet** (§6.3): ``maneuver perroquet`` DTNUs of ``--perroquet-pairs``
   pairs (a pair is two timepoints: 20 pairs are the thesis' 40 timepoints), solved
   by ``dtnu/ts`` and each MPNN-TS-X, and by both with ``strong_check = false``
   (the tree search alone: with the §6.3 values these DTNUs are strongly
   controllable, so the full stacks answer before any guidance runs).

With ``--generate`` or ``--dynamic-only`` the benchmarks are drawn DTNUs
(``B2-generated``, ``B2-dynamic``: :mod:`.benchmark_data`); every row says which
part of the solve answered (``answered_by``, ``proof``: :mod:`.hard_core`) and each
benchmark's report ends with its hard core.

Every option is checked before any work by :mod:`.guided_plan` (one line, exit 2),
the model included: a missing checkpoint is one line.  The report and the PNGs are
made by :mod:`.guided_report`.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from maneuver.batch import read_rows, run_into_csv
from maneuver.budget import Budget
from maneuver.config import StackConfig
from maneuver.errors import ConfigError, InputError
from maneuver.problems.dtnu.experiments import guided_report
from maneuver.problems.dtnu.experiments.benchmark_data import benchmark_instances, labels_of
from maneuver.problems.dtnu.experiments.generated_benchmarks import is_generated, thesis_name
from maneuver.problems.dtnu.experiments.guided_plan import (
    ARCHITECTURE_BENCHMARK,
    REFERENCE,
    SEARCH_ONLY,
    GuidedPlan,
    TrainedArchitecture,
    architecture_label,
    assemble,
    model_digest,
    mpnn_label,
    variant_config,
)
from maneuver.problems.dtnu.experiments.hard_core import HARD_CORE_FIELDS, hard_core_cells
from maneuver.problems.dtnu.experiments.thesis_figures import BENCHMARKS
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.status import DtnuStatus

__all__ = ["CSV_FIELDS", "GuidedJob", "run_guided", "run_job"]

CSV_FIELDS = ("section", "benchmark", "file", "instance", "name", "controllables",
              "uncontrollables", "stack", "depth", "model", "time_limit", "seed", "status",
              "seconds", "nodes", "d_or_nodes", "guided_nodes", "forward_passes",
              "cache_hits", "encoding_seconds", "inference_seconds", "message",
              *HARD_CORE_FIELDS)
#: Architecture-training options (the same for every architecture compared).
TRAINING = {"optimizer": "adam", "lr": 1e-3, "batch_size": 32, "max_epochs": 200,
            "patience": 10}


# -- solving ---------------------------------------------------------------------------


@dataclass(frozen=True)
class GuidedJob:
    """One measured solve (picklable): ``config`` is ``None`` for a shipped stack
    named ``stack``, else the variant to assemble; ``model`` the checkpoint digest of
    a guided variant ("" for the others)."""

    section: str
    benchmark: str
    file: str
    instance: int
    stack: str
    depth: int | None
    model: str
    config: StackConfig | None
    dtnu: DTNU
    time_limit: float
    seed: int


def build_stack(job: GuidedJob) -> Any:
    """The stack a job solves with (tests replace it with a fake)."""
    if job.config is None:
        from maneuver.stack import load_stack

        return load_stack(job.stack)
    return assemble(job.config)


_stack_cache: dict[tuple[str, str], Any] = {}


def run_job(job: GuidedJob) -> dict[str, Any]:
    """Solve one DTNU with one stack; the MPNN's counters from ``stats.child_order``;
    a crash is recorded as status ``error``."""
    started = time.perf_counter()
    status, message, seconds = "error", "", None
    stats: dict[str, Any] = {}
    try:
        key = (job.stack, job.model)
        stack = _stack_cache.get(key)
        if stack is None:
            stack = _stack_cache[key] = build_stack(job)
        result = stack.solve(job.dtnu, Budget(time_limit=job.time_limit))
        status = str(result.status)
        stats = result.stats
        seconds = stats.get("total_seconds")
        message = result.message or ""
        if status == DtnuStatus.NOT_CONTROLLABLE.value and not message:
            message = str(stats.get("proof", ""))
    except Exception as error:  # one bad instance must not end a long run
        message = f"{type(error).__name__}: {error}"
    if seconds is None:
        seconds = time.perf_counter() - started
    order = stats.get("child_order") or {}
    return {
        "section": job.section, "benchmark": job.benchmark, "file": job.file,
        "instance": job.instance, "name": job.dtnu.name,
        "controllables": len(job.dtnu.controllables),
        "uncontrollables": len(job.dtnu.uncontrollables), "stack": job.stack,
        "depth": "" if job.depth is None else job.depth, "model": job.model,
        "time_limit": job.time_limit, "seed": job.seed, "status": status,
        "seconds": float(seconds), "nodes": stats.get("nodes", ""),
        "d_or_nodes": order.get("mpnn_d_or_nodes", ""),
        "guided_nodes": order.get("mpnn_guided_nodes", ""),
        "forward_passes": order.get("mpnn_forward_passes", ""),
        "cache_hits": order.get("mpnn_cache_hits", ""),
        "encoding_seconds": order.get("mpnn_encoding_seconds", ""),
        "inference_seconds": order.get("mpnn_inference_seconds", ""),
        "message": message.replace("\n", " "), **hard_core_cells(status, stats),
    }


def row_key(row: dict[str, Any] | GuidedJob) -> tuple[Any, ...]:
    """What identifies a measurement: section, benchmark, instance, stack, time limit,
    the model's digest, and for a generated instance the seed that made it."""
    if isinstance(row, GuidedJob):
        values = (row.section, row.benchmark, row.instance, row.stack, row.time_limit,
                  row.model, row.seed)
    else:
        values = (row["section"], row["benchmark"], row["instance"], row["stack"],
                  row["time_limit"], row["model"], row["seed"])
    section, benchmark, instance, stack, limit, model, seed = values
    return (section, benchmark, int(instance), stack, float(limit), model,
            int(seed) if is_generated(benchmark) else None)


def _variants(plan: GuidedPlan) -> list[tuple[str, int | None, str, StackConfig | None]]:
    """``(label, depth, model digest, config)`` of the benchmark section, in order."""
    found: list[tuple[str, int | None, str, StackConfig | None]] = [
        (name, None, "", None) for name in plan.baselines]
    for depth in plan.depths:
        label = mpnn_label(depth)
        found.append((label, depth, plan.model_digest, plan.configs[label]))
    return found


def _with(args: argparse.Namespace, **changes: Any) -> argparse.Namespace:
    return argparse.Namespace(**{**vars(args), **changes})


def benchmark_jobs(args: argparse.Namespace, plan: GuidedPlan) -> list[GuidedJob]:
    """Every (benchmark, instance, variant) solve, variants interleaved per instance."""
    jobs = []
    for label, file, dtnus in benchmark_instances(_with(args, sample=plan.sample)):
        for number, dtnu in enumerate(dtnus):
            for stack, depth, model, config in _variants(plan):
                jobs.append(GuidedJob("benchmark", label, file, number, stack, depth, model,
                                      config, dtnu, plan.time_limit, args.seed))
    return jobs


def perroquet_jobs(args: argparse.Namespace, plan: GuidedPlan) -> list[GuidedJob]:
    """The §6.3 scenarios (δ = 10, Δ1 = 25, Δ2 = 65, Dmax = Hmax = 40) per pair count:
    ``dtnu/ts`` and each MPNN-TS-X, then both without the strong check."""
    from maneuver.problems.dtnu.scenarios.perroquet import perroquet

    variants: list[tuple[str, int | None, str, StackConfig | None]] = [
        (REFERENCE, None, "", None)]
    variants += [(mpnn_label(d), d, plan.model_digest, plan.configs[mpnn_label(d)])
                 for d in plan.depths]
    variants.append((REFERENCE + SEARCH_ONLY, None, "", plan.configs[REFERENCE + SEARCH_ONLY]))
    variants += [(mpnn_label(d) + SEARCH_ONLY, d, plan.model_digest,
                  plan.configs[mpnn_label(d) + SEARCH_ONLY]) for d in plan.depths]
    jobs = []
    for pairs in plan.perroquet_pairs:
        dtnu = perroquet(pairs, 10, 25, 65, 40, 40, name=f"perroquet-{pairs}")
        for stack, depth, model, config in variants:
            jobs.append(GuidedJob("perroquet", "perroquet", "maneuver perroquet", pairs, stack,
                                  depth, model, config, dtnu, plan.time_limit, args.seed))
    return jobs


# -- the architecture comparison (Figure 6.10) -----------------------------------------


def train_architectures(plan: GuidedPlan, models: Path, seed: int,
                        stream: TextIO) -> list[TrainedArchitecture]:
    """Train (or reuse, or resume) one model per architecture on ``plan.dataset``.

    ``models/mpnn-<LxW>.pt`` with its resume file beside it: a later run with the
    same data continues the training until ``--train-seconds`` in all (a finished
    one returns at once).  Every architecture gets the same data, split, seed and
    optimizer (:data:`TRAINING`), so they differ in the network only.
    """
    from maneuver.problems.dtnu.learning.dataset import read_dataset
    from maneuver.problems.dtnu.learning.training import resume_path, train_model

    assert plan.dataset is not None
    dataset = read_dataset(plan.dataset)
    models.mkdir(parents=True, exist_ok=True)
    trained = []
    for architecture in plan.architectures:
        path = models / f"mpnn-{architecture.spec}.pt"
        resume = resume_path(path).exists()
        print(f"bench dtnu --guided: training {architecture.spec} "
              f"({architecture.thesis_label}) on {len(dataset.examples)} examples of "
              f"{plan.dataset}, {plan.train_seconds:g} s{' (resumed)' if resume else ''}",
              file=stream, flush=True)
        try:
            report = train_model(dataset.examples, hyperparameters=architecture.hyperparameters(),
                                 threads=1, seed=seed, checkpoint_path=path, resume=resume,
                                 max_seconds=plan.train_seconds, progress=False,
                                 curves=False, stream=stream, **TRAINING)
        except InputError as error:
            if not resume:
                raise
            raise ConfigError(f"the cached model {path} was trained on other data or "
                              f"options ({error}); delete {models} or choose another --out",
                              field="--dataset", value=str(plan.dataset)) from None
        if not path.is_file():
            raise ConfigError(f"no epoch of {architecture.spec} finished within "
                              f"{plan.train_seconds:g} s", field="--train-seconds",
                              value=plan.train_seconds)
        trained.append(TrainedArchitecture(architecture, path, model_digest(str(path)),
                                           report.epochs, report.seconds,
                                           report.node_accuracy, report.top1_accuracy,
                                           report.stopped))
    return trained


def architecture_jobs(args: argparse.Namespace, plan: GuidedPlan,
                      trained: Sequence[TrainedArchitecture], host: Any) -> list[GuidedJob]:
    """``dtnu/ts`` and MPNN-TS-``--architecture-depth`` with each trained network on
    the first ``--architecture-sample`` B2 DTNUs."""
    from maneuver.stack import resolve_stack

    if host is None:
        from maneuver.plugin_host import build_plugin_host

        host = build_plugin_host()
    base = resolve_stack(REFERENCE, host)
    variants: list[tuple[str, int | None, str, StackConfig | None]] = [
        (REFERENCE, None, "", None)]
    for model in trained:
        label = architecture_label(plan, model.architecture)
        variants.append((label, plan.architecture_depth, model.digest,
                         variant_config(base, label, depth=plan.architecture_depth,
                                        checkpoint=str(model.checkpoint.resolve()))))
    jobs = []
    chosen = _with(args, benchmarks=ARCHITECTURE_BENCHMARK, sample=plan.architecture_sample)
    for label, file, dtnus in benchmark_instances(chosen):
        for number, dtnu in enumerate(dtnus):
            for stack, depth, digest, config in variants:
                jobs.append(GuidedJob("architecture", label, file, number, stack, depth,
                                      digest, config, dtnu, plan.time_limit, args.seed))
    return jobs


# -- the run ---------------------------------------------------------------------------


def run_guided(args: argparse.Namespace, plan: GuidedPlan, executor: Any,
               host: Any = None) -> int:
    """Measure the three sections, print beside the thesis, write CSV, report, PNGs.

    Exit status 1 when a solve crashed or a verdict disagreed, else 0.
    """
    csv_path = args.out / "dtnu-guided.csv"
    current, trained = measure(args, plan, executor, host, csv_path)
    write_report(args, plan, current, trained, csv_path)
    return say_failures(current)


def measure(args: argparse.Namespace, plan: GuidedPlan, executor: Any, host: Any,
            csv_path: Path) -> tuple[list[dict[str, Any]], list[TrainedArchitecture]]:
    """Solve every job whose row is not in the CSV yet (``--resume``), the
    architectures trained first; the rows of this run's jobs, and those networks."""
    out: Path = args.out
    previous = read_rows(csv_path, CSV_FIELDS, optional=HARD_CORE_FIELDS,
                         key=row_key) if args.resume else []
    out.mkdir(parents=True, exist_ok=True)
    done = {row_key(row) for row in previous}

    def solve(jobs: list[GuidedJob], rows: list[dict[str, Any]], label: str
              ) -> list[dict[str, Any]]:
        todo = [job for job in jobs if row_key(job) not in done]
        return run_into_csv(executor, run_job, todo, csv_path, CSV_FIELDS, previous=rows,
                            label=label,
                            describe=lambda row: f"{row['benchmark']} #{row['instance']} "
                                                 f"{row['stack']} {row['status']}")

    jobs = benchmark_jobs(args, plan) + perroquet_jobs(args, plan)
    rows = solve(jobs, list(previous), "bench dtnu --guided")
    wanted = {row_key(job) for job in jobs}
    trained: list[TrainedArchitecture] = []
    if plan.architectures and plan.dataset is not None:
        trained = train_architectures(plan, out / "models", args.seed, sys.stderr)
        more = architecture_jobs(args, plan, trained, host)
        rows = solve(more, rows, "bench dtnu --guided: architectures")
        wanted |= {row_key(job) for job in more}
    return [row for row in rows if row_key(row) in wanted], trained


Emit = Callable[[Iterable[str]], None]


def write_report(args: argparse.Namespace, plan: GuidedPlan, current: list[dict[str, Any]],
                 trained: Sequence[TrainedArchitecture], csv_path: Path) -> None:
    """The report, printed and written to ``dtnu-guided.txt``, with one PNG per
    benchmark and one of the architectures (thesis Figures 6.7-6.10 layout)."""
    out: Path = args.out
    report_path = out / "dtnu-guided.txt"
    with report_path.open("w") as text:
        def emit(lines: Iterable[str]) -> None:
            for line in lines:
                print(line)
                print(line, file=text)

        emit([f"bench dtnu --guided: model {plan.model} ({plan.model_digest}); MPNN-TS-X = "
              f"{REFERENCE} with mpnn_order (max_depth X) and that model; X in "
              f"{', '.join(map(str, plan.depths))}; baselines {', '.join(plan.baselines)}; "
              f"{plan.sample} instances per benchmark, {plan.time_limit:g} s each"])
        pngs = benchmark_sections(args, plan, current, emit)
        pngs += architecture_section(plan, current, trained, out, emit)
        if plan.perroquet_pairs:
            emit(guided_report.perroquet_report(
                [r for r in current if r["section"] == "perroquet"], plan))
        files = [str(p) for p in (csv_path, report_path, *pngs)]
        emit([f"\nwrote {', '.join(files[:-1])} and {files[-1]}"])


def benchmark_sections(args: argparse.Namespace, plan: GuidedPlan,
                       current: list[dict[str, Any]], emit: Emit) -> list[Path]:
    """One report and PNG per benchmark (Figures 6.7-6.9 layout), then the headline."""
    order = [stack for stack, *_ in _variants(plan)]
    names = labels_of(_with(args, sample=plan.sample))
    by_benchmark: dict[str, dict[str, list[dict[str, Any]]]] = {}
    pngs: list[Path] = []
    for name in names:
        stacks = guided_report.by_stack((r for r in current if r["section"] == "benchmark"
                                         and r["benchmark"] == name), order)
        by_benchmark[name] = stacks
        emit(guided_report.benchmark_report(name, stacks, plan))
        thesis = BENCHMARKS[thesis_name(name)]
        title = (f"{name}: MPNN-TS-X vs unguided tree search (thesis {thesis.figure} "
                 f"layout)\nthesis: MPNN-TS-{thesis.best_mpnn_depth} "
                 f"{thesis.mpnn_gain_percent:+.0f}% over its TS at {thesis.timeout:g} s")
        png = args.out / f"dtnu-guided-{name}.png"
        if guided_report.plot(stacks, plan.time_limit, png, title):
            pngs.append(png)
    emit([""])
    emit(guided_report.headline(by_benchmark, plan, names))
    return pngs


def architecture_section(plan: GuidedPlan, current: list[dict[str, Any]],
                         trained: Sequence[TrainedArchitecture], out: Path,
                         emit: Emit) -> list[Path]:
    """Figure 6.10's comparison and its PNG, or the line saying why it was skipped."""
    if not trained:
        if plan.architectures:
            emit(["\narchitecture comparison (thesis Figure 6.10): skipped: it trains one "
                  "model per --architectures entry; give --dataset FILE (JSON Lines of "
                  "'maneuver train dtnu --generate') and --train-seconds"])
        return []
    labels = [REFERENCE] + [architecture_label(plan, m.architecture) for m in trained]
    stacks = guided_report.by_stack((r for r in current if r["section"] == "architecture"),
                                    labels)
    emit(guided_report.architecture_report(stacks, plan, trained))
    png = out / "dtnu-guided-architectures.png"
    if guided_report.plot(stacks, plan.time_limit, png,
                          f"architectures, MPNN-TS-{plan.architecture_depth} on "
                          f"{ARCHITECTURE_BENCHMARK} (thesis Figure 6.10 layout)"):
        return [png]
    return []


def say_failures(current: list[dict[str, Any]]) -> int:
    """Every verdict disagreement and the first crashes on stderr; 1 if any, else 0."""
    _, disagreements = guided_report.verdict_disagreements(current)
    for disagreement in disagreements:
        print(f"maneuver: error: {disagreement.line()}", file=sys.stderr)
    if disagreements:
        print(f"maneuver: error: {len(disagreements)} verdict disagreement(s) between "
              f"{REFERENCE} and MPNN-TS: a bug (the child order must never change a verdict)",
              file=sys.stderr)
    errors = [row for row in current if row["status"] == "error"]
    for row in errors[:10]:
        print(f"maneuver: error: {row['benchmark']} #{row['instance']} {row['stack']}: "
              f"{row['message']}", file=sys.stderr)
    return 1 if errors or disagreements else 0
