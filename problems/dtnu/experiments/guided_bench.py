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

Every option is checked before any work (one line, exit 2), the model included: a
missing checkpoint is one line.  The report and the PNGs are made by
:mod:`.guided_report`.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import re
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, TextIO

from maneuver.batch import check_positive, read_rows, run_into_csv
from maneuver.budget import Budget
from maneuver.config import ComponentChoice, StackConfig
from maneuver.errors import ConfigError, InputError, MissingDependencyError
from maneuver.problems.dtnu.experiments.generated_benchmarks import is_generated, thesis_name
from maneuver.problems.dtnu.experiments.thesis_figures import (
    BENCHMARKS,
    FIGURE_6_10,
    GUIDED_TARGET_SAMPLE,
    GUIDED_TARGET_SECONDS,
)
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.status import DtnuStatus

__all__ = ["CSV_FIELDS", "GuidedJob", "GuidedPlan", "add_guided_arguments",
           "check_guided_arguments", "run_guided"]

PACKAGED_MODEL = "package:maneuver.problems.dtnu.learning/mpnn-dtnu.pt"
#: The unguided stack MPNN-TS-X is built from and compared with (our target).
REFERENCE = "dtnu/ts"
DEFAULT_BASELINES = ("dtnu/ts", "dtnu/ts-plain")
DEFAULT_DEPTHS = (5, 15, 60)
DEFAULT_SAMPLE = GUIDED_TARGET_SAMPLE
DEFAULT_TIME_LIMIT = GUIDED_TARGET_SECONDS
DEFAULT_ARCHITECTURES = "3x32,5x16,5x32,5x32-nores,8x32"
DEFAULT_ARCHITECTURE_SAMPLE = 20
DEFAULT_TRAIN_SECONDS = 300.0
DEFAULT_PERROQUET_PAIRS = (3, 10, 20, 30)
#: The benchmark of the architecture comparison (thesis: 400 DTNUs "similar to B2").
ARCHITECTURE_BENCHMARK = "B2"
MAX_PAIRS = 1000
SEARCH_ONLY = " search only"

CSV_FIELDS = ("section", "benchmark", "file", "instance", "name", "controllables",
              "uncontrollables", "stack", "depth", "model", "time_limit", "seed", "status",
              "seconds", "nodes", "d_or_nodes", "guided_nodes", "forward_passes",
              "cache_hits", "encoding_seconds", "inference_seconds", "message")
#: Architecture-training options (the same for every architecture compared).
TRAINING = {"optimizer": "adam", "lr": 1e-3, "batch_size": 32, "max_epochs": 200,
            "patience": 10}


# -- options ---------------------------------------------------------------------------


def add_guided_arguments(parser: argparse.ArgumentParser) -> None:
    """The options only ``--guided`` reads (``--benchmarks``, ``--sample``,
    ``--time-limit``, ``--data``, ``--generate``, ``--seed``, ``--out``, ``--resume``
    and the executor's are the bench's own; ``--sample`` defaults to 100 and
    ``--time-limit`` to 10 s with ``--guided``)."""
    group = parser.add_argument_group("learned guidance (--guided: MPNN-TS-X, thesis "
                                      "§6.2.6, Figure 6.10, §6.3)")
    group.add_argument("--guided", action="store_true",
                       help="MPNN-TS-X against --baselines on samples of B1-B3 (default "
                            f"--sample {DEFAULT_SAMPLE}, --time-limit "
                            f"{DEFAULT_TIME_LIMIT:g}), the architecture comparison, the "
                            "perroquet timings; writes dtnu-guided.csv/.txt/-B*.png")
    group.add_argument("--model", default=None, metavar="CHECKPOINT",
                       help=f"--guided: the MPNN of MPNN-TS-X (default {PACKAGED_MODEL})")
    group.add_argument("--depths", default=None, metavar="LIST",
                       help="--guided: the X of MPNN-TS-X, comma-separated (default "
                            f"{','.join(map(str, DEFAULT_DEPTHS))})")
    group.add_argument("--baselines", default=None, metavar="STACKS",
                       help="--guided: unguided stacks measured beside MPNN-TS-X (default "
                            f"{','.join(DEFAULT_BASELINES)})")
    group.add_argument("--architectures", default=None, metavar="LIST",
                       help="--guided: Figure 6.10's networks, LxW or LxW-nores (layers x "
                            f"node features, no residuals; default {DEFAULT_ARCHITECTURES}); "
                            "'none' skips")
    group.add_argument("--dataset", type=Path, default=None, metavar="FILE",
                       help="--guided: JSON Lines of 'maneuver train dtnu --generate' to "
                            "train the --architectures on (without it that section is "
                            "skipped)")
    group.add_argument("--train-seconds", type=float, default=None,
                       help="--guided: training seconds of each architecture (default "
                            f"{DEFAULT_TRAIN_SECONDS:g}; cached in --out/models)")
    group.add_argument("--architecture-sample", type=int, default=None, metavar="N",
                       help=f"--guided: {ARCHITECTURE_BENCHMARK} DTNUs of the architecture "
                            f"comparison (default {DEFAULT_ARCHITECTURE_SAMPLE}; thesis 400)")
    group.add_argument("--architecture-depth", type=int, default=None, metavar="X",
                       help="--guided: MPNN-TS-X depth of the architecture comparison "
                            f"(default {FIGURE_6_10['max_depth']}, the thesis')")
    group.add_argument("--perroquet-pairs", default=None, metavar="LIST",
                       help="--guided: perroquet pairs (2 timepoints each), comma-separated "
                            f"(default {','.join(map(str, DEFAULT_PERROQUET_PAIRS))}); "
                            "'none' skips")


GUIDED_ONLY = ("model", "depths", "baselines", "architectures", "dataset", "train_seconds",
               "architecture_sample", "architecture_depth", "perroquet_pairs")


@dataclass(frozen=True)
class Architecture:
    """One network of Figure 6.10: ``layers`` x ``width``, with or without residuals."""

    layers: int
    width: int
    residual: bool = True

    @property
    def spec(self) -> str:
        return f"{self.layers}x{self.width}{'' if self.residual else '-nores'}"

    @property
    def thesis_label(self) -> str:
        """The thesis' notation: ``5L-32N-R`` (``-R``: residual connections)."""
        return f"{self.layers}L-{self.width}N{'-R' if self.residual else ''}"

    def hyperparameters(self) -> dict[str, Any]:
        return {"layers": self.layers, "width": self.width, "residual": self.residual}


@dataclass(frozen=True)
class GuidedPlan:
    """The checked options of a ``--guided`` run."""

    model: str
    model_digest: str
    depths: tuple[int, ...]
    baselines: tuple[str, ...]
    sample: int
    time_limit: float
    architectures: tuple[Architecture, ...]
    dataset: Path | None
    train_seconds: float
    architecture_sample: int
    architecture_depth: int
    perroquet_pairs: tuple[int, ...]
    configs: dict[str, StackConfig]


def _names(text: str) -> list[str]:
    return [part.strip() for part in str(text).split(",") if part.strip()]


def _integers(text: str, flag: str, low: int, high: int, example: str) -> tuple[int, ...]:
    try:
        values = [int(part) for part in _names(text)]
    except ValueError:
        values = []
    if not values or min(values) < low or max(values) > high or len(set(values)) != len(values):
        raise ConfigError(f"expected distinct integers in {low}..{high}, comma-separated, "
                          f"e.g. {example}", field=flag, value=text)
    return tuple(values)


def parse_architectures(text: str) -> tuple[Architecture, ...]:
    """``"5x32,3x32,5x32-nores"`` -> architectures (``"none"``: none)."""
    if str(text).strip().lower() == "none":
        return ()
    found = []
    for part in _names(text):
        match = re.fullmatch(r"(\d+)x(\d+)(-nores)?", part)
        if match is None or not 1 <= int(match[1]) <= 64 or not 1 <= int(match[2]) <= 1024:
            raise ConfigError("expected LxW or LxW-nores (layers 1..64 x node features "
                              "1..1024), comma-separated, e.g. 5x32,3x32,5x32-nores",
                              field="--architectures", value=part)
        found.append(Architecture(int(match[1]), int(match[2]), match[3] is None))
    if not found or len({a.spec for a in found}) != len(found):
        raise ConfigError("expected distinct architectures, e.g. 5x32,3x32,5x32-nores",
                          field="--architectures", value=text)
    return tuple(found)


def model_digest(location: str) -> str:
    """A short digest of the checkpoint's bytes (``ModelError`` when it is missing):
    recorded in every guided row, so ``--resume`` never mixes two models' rows."""
    from maneuver.errors import ModelError
    from maneuver.plugins.learning.locations import resolve_checkpoint

    try:
        data = resolve_checkpoint(location).read_bytes()
    except ModelError as error:
        hint = ("the packaged MPNN is not installed: train one with 'maneuver train dtnu' "
                "and give it with --model FILE" if location == PACKAGED_MODEL else
                "give an MPNN checkpoint of 'maneuver train dtnu' with --model FILE")
        raise ModelError(f"{error}; {hint}") from None
    return "sha256:" + hashlib.sha256(data).hexdigest()[:12]


def mpnn_label(depth: int) -> str:
    return f"MPNN-TS-{depth}"


def variant_config(base: StackConfig, label: str, *, depth: int | None = None,
                   checkpoint: str | None = None, strong_check: bool = True) -> StackConfig:
    """``base`` (``dtnu/ts``) with the child order ``mpnn_order`` (``max_depth =
    depth``) and ``[model]`` ``checkpoint`` when ``depth`` is given, and without the
    strong-controllability check when ``strong_check`` is false: the stack variant
    ``--guided`` measures, equal to ``dtnu/mpnn-ts`` with another ``max_depth``."""
    choices = dict(base.choices)
    if depth is not None:
        choices["heuristics"] = (ComponentChoice("mpnn_order", {"max_depth": depth,
                                                                "threads": 1},
                                                 "heuristics[0]"),)
        choices["model"] = (ComponentChoice("mpnn_dtnu", {"checkpoint": checkpoint}, "model"),)
    if not strong_check:
        solver = base.solver
        choices["solver"] = (ComponentChoice(solver.name,
                                             {**solver.options, "strong_check": False},
                                             solver.table),)
    return replace(base, choices=choices, source=f"bench dtnu --guided: {label}",
                   description=f"{label} ({REFERENCE} variant of bench dtnu --guided)")


def _checkpoint_for_stack(location: str) -> str:
    """A file path made absolute (workers may run elsewhere); ``package:`` kept."""
    if location.startswith("package:"):
        return location
    return str(Path(location).expanduser().resolve())


def _torch_available() -> bool:
    return importlib.util.find_spec("torch") is not None


def check_guided_arguments(args: argparse.Namespace, host: Any = None) -> GuidedPlan | None:
    """Refuse a bad ``--guided`` option, or a guided-only option without ``--guided``,
    before any work (one-line :class:`~maneuver.errors.ManeuverError`); the plan
    (``None`` without ``--guided``).

    The model is looked up and one MPNN-TS stack assembled here, so that a missing or
    unusable checkpoint is one line before the first solve.
    """
    if not getattr(args, "guided", False):
        for name in GUIDED_ONLY:
            if getattr(args, name, None) is not None:
                flag = "--" + name.replace("_", "-")
                raise ConfigError("only read with --guided", field=flag,
                                  value=getattr(args, name))
        return None
    from maneuver.problems.dtnu.experiments.bench import DEFAULT_STACKS

    if args.stacks != ",".join(DEFAULT_STACKS):
        raise ConfigError("--guided measures --baselines and MPNN-TS-X (--depths), not "
                          "--stacks", field="--stacks", value=args.stacks)
    if not _torch_available():
        raise MissingDependencyError("bench dtnu --guided (the MPNN)", "torch", "learn")
    depths = _integers(args.depths or ",".join(map(str, DEFAULT_DEPTHS)), "--depths", 1,
                       1_000_000, "5,15,60")
    baselines = tuple(dict.fromkeys(_names(args.baselines or ",".join(DEFAULT_BASELINES))))
    if not baselines:
        raise ConfigError("no stack given", field="--baselines", value=args.baselines)
    from maneuver.batch import check_stacks

    check_stacks(list(baselines), "dtnu", host)
    architectures = parse_architectures(args.architectures or DEFAULT_ARCHITECTURES)
    check_positive(args.train_seconds, "--train-seconds")
    check_positive(args.architecture_sample, "--architecture-sample", integer=True)
    check_positive(args.architecture_depth, "--architecture-depth", integer=True)
    if args.dataset is not None and not Path(args.dataset).is_file():
        raise InputError("no such dataset file (JSON Lines of 'maneuver train dtnu "
                         "--generate')", source=str(args.dataset), field="--dataset")
    pairs_text = args.perroquet_pairs or ",".join(map(str, DEFAULT_PERROQUET_PAIRS))
    pairs = () if pairs_text.strip().lower() == "none" else _integers(
        pairs_text, "--perroquet-pairs", 1, MAX_PAIRS, "3,10,20")
    location = args.model or PACKAGED_MODEL
    digest = model_digest(location)  # a missing checkpoint: one line
    from maneuver.stack import resolve_stack

    if host is None:
        from maneuver.plugin_host import build_plugin_host

        host = build_plugin_host()
    base = resolve_stack(REFERENCE, host)
    checkpoint = _checkpoint_for_stack(location)
    configs: dict[str, StackConfig] = {}
    for depth in depths:
        label = mpnn_label(depth)
        configs[label] = variant_config(base, label, depth=depth, checkpoint=checkpoint)
        configs[label + SEARCH_ONLY] = variant_config(base, label + SEARCH_ONLY, depth=depth,
                                                      checkpoint=checkpoint,
                                                      strong_check=False)
    configs[REFERENCE + SEARCH_ONLY] = variant_config(base, REFERENCE + SEARCH_ONLY,
                                                      strong_check=False)
    assemble(configs[mpnn_label(depths[0])], host)  # the model loads, or one line
    return GuidedPlan(
        model=location, model_digest=digest, depths=depths, baselines=baselines,
        sample=args.sample if args.sample is not None else DEFAULT_SAMPLE,
        time_limit=float(args.time_limit if args.time_limit is not None
                         else DEFAULT_TIME_LIMIT),
        architectures=architectures, dataset=args.dataset,
        train_seconds=float(args.train_seconds if args.train_seconds is not None
                            else DEFAULT_TRAIN_SECONDS),
        architecture_sample=args.architecture_sample or DEFAULT_ARCHITECTURE_SAMPLE,
        architecture_depth=args.architecture_depth or int(FIGURE_6_10["max_depth"]),
        perroquet_pairs=pairs, configs=configs)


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


def assemble(config: StackConfig, host: Any = None) -> Any:
    """The stack of a variant (its model loaded once per process).

    Torch runs with one thread from here on, as the search's inference does
    (``mpnn_order`` ``threads = 1``): the model is first loaded in the parent for the
    option check, and a parent whose OpenMP pool has started hangs the worker
    processes forked after it (``--workers 2``: every worker stuck in
    ``load_state_dict``).
    """
    import torch

    from maneuver.stack import Stack

    torch.set_num_threads(1)

    if host is None:
        from maneuver.plugin_host import build_plugin_host

        host = build_plugin_host()
    return Stack(config, host)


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
        "message": message.replace("\n", " "),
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
    from maneuver.problems.dtnu.experiments.bench import benchmark_instances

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


@dataclass(frozen=True)
class TrainedArchitecture:
    """A network of Figure 6.10 trained by the bench: its checkpoint and how it went."""

    architecture: Architecture
    checkpoint: Path
    digest: str
    epochs: int
    seconds: float
    node_accuracy: float
    top1_accuracy: float
    stopped: str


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


def architecture_label(plan: GuidedPlan, architecture: Architecture) -> str:
    return f"{mpnn_label(plan.architecture_depth)} {architecture.spec}"


def architecture_jobs(args: argparse.Namespace, plan: GuidedPlan,
                      trained: Sequence[TrainedArchitecture], host: Any) -> list[GuidedJob]:
    """``dtnu/ts`` and MPNN-TS-``--architecture-depth`` with each trained network on
    the first ``--architecture-sample`` B2 DTNUs."""
    from maneuver.problems.dtnu.experiments.bench import benchmark_instances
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
    from maneuver.problems.dtnu.experiments import guided_report as report
    from maneuver.problems.dtnu.experiments.bench import labels_of

    out: Path = args.out
    csv_path = out / "dtnu-guided.csv"
    previous = read_rows(csv_path, CSV_FIELDS, key=row_key) if args.resume else []
    out.mkdir(parents=True, exist_ok=True)
    done = {row_key(row) for row in previous}

    def measure(jobs: list[GuidedJob], rows: list[dict[str, Any]], label: str
                ) -> list[dict[str, Any]]:
        todo = [job for job in jobs if row_key(job) not in done]
        return run_into_csv(executor, run_job, todo, csv_path, CSV_FIELDS, previous=rows,
                            label=label,
                            describe=lambda row: f"{row['benchmark']} #{row['instance']} "
                                                 f"{row['stack']} {row['status']}")

    jobs = benchmark_jobs(args, plan) + perroquet_jobs(args, plan)
    rows = measure(jobs, list(previous), "bench dtnu --guided")
    wanted = {row_key(job) for job in jobs}
    trained: list[TrainedArchitecture] = []
    if plan.architectures and plan.dataset is not None:
        trained = train_architectures(plan, out / "models", args.seed, sys.stderr)
        more = architecture_jobs(args, plan, trained, host)
        rows = measure(more, rows, "bench dtnu --guided: architectures")
        wanted |= {row_key(job) for job in more}
    current = [row for row in rows if row_key(row) in wanted]
    report_path = out / "dtnu-guided.txt"
    pngs: list[Path] = []
    with report_path.open("w") as text:
        def emit(lines: Iterable[str]) -> None:
            for line in lines:
                print(line)
                print(line, file=text)

        emit([f"bench dtnu --guided: model {plan.model} ({plan.model_digest}); MPNN-TS-X = "
              f"{REFERENCE} with mpnn_order (max_depth X) and that model; X in "
              f"{', '.join(map(str, plan.depths))}; baselines {', '.join(plan.baselines)}; "
              f"{plan.sample} instances per benchmark, {plan.time_limit:g} s each"])
        order = [stack for stack, *_ in _variants(plan)]
        names = labels_of(_with(args, sample=plan.sample))
        by_benchmark: dict[str, dict[str, list[dict[str, Any]]]] = {}
        for name in names:
            stacks = report.by_stack((r for r in current if r["section"] == "benchmark"
                                      and r["benchmark"] == name), order)
            by_benchmark[name] = stacks
            emit(report.benchmark_report(name, stacks, plan))
            thesis = BENCHMARKS[thesis_name(name)]
            title = (f"{name}: MPNN-TS-X vs unguided tree search (thesis {thesis.figure} "
                     f"layout)\nthesis: MPNN-TS-{thesis.best_mpnn_depth} "
                     f"{thesis.mpnn_gain_percent:+.0f}% over its TS at {thesis.timeout:g} s")
            png = out / f"dtnu-guided-{name}.png"
            if report.plot(stacks, plan.time_limit, png, title):
                pngs.append(png)
        emit([""])
        emit(report.headline(by_benchmark, plan, names))
        if trained:
            labels = [REFERENCE] + [architecture_label(plan, m.architecture) for m in trained]
            stacks = report.by_stack((r for r in current if r["section"] == "architecture"),
                                     labels)
            emit(report.architecture_report(stacks, plan, trained))
            png = out / "dtnu-guided-architectures.png"
            if report.plot(stacks, plan.time_limit, png,
                           f"architectures, MPNN-TS-{plan.architecture_depth} on "
                           f"{ARCHITECTURE_BENCHMARK} (thesis Figure 6.10 layout)"):
                pngs.append(png)
        elif plan.architectures:
            emit(["\narchitecture comparison (thesis Figure 6.10): skipped: it trains one "
                  "model per --architectures entry; give --dataset FILE (JSON Lines of "
                  "'maneuver train dtnu --generate') and --train-seconds"])
        if plan.perroquet_pairs:
            emit(report.perroquet_report([r for r in current if r["section"] == "perroquet"],
                                         plan))
        files = [str(p) for p in (csv_path, report_path, *pngs)]
        emit([f"\nwrote {', '.join(files[:-1])} and {files[-1]}"])
    _, disagreements = report.verdict_disagreements(current)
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
