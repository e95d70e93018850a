"""The plan of ``maneuver bench dtnu --guided`` (thesis §6.2.6 Figures 6.7-6.10,
§6.3): its options, checked before any work, and the names its runner
(:mod:`.guided_bench`) and report (:mod:`.guided_report`) share.

A bad option is one line (exit 2), and so is a missing or unusable checkpoint:
the model is digested and one MPNN-TS stack assembled here, before the first
solve.  MPNN-TS-X is ``dtnu/ts`` with its child order replaced by ``mpnn_order``
(``max_depth = X``, :func:`variant_config`), so the two differ in the order of the
d-OR children only; Figure 6.10's networks are :class:`Architecture` entries.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib.util
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from maneuver.batch import check_positive, check_stacks, comma_names, distinct_integers
from maneuver.config import ComponentChoice, StackConfig
from maneuver.errors import ConfigError, InputError, MissingDependencyError, ModelError
from maneuver.problems.dtnu.experiments.benchmark_data import DEFAULT_STACKS
from maneuver.problems.dtnu.experiments.thesis_figures import (
    FIGURE_6_10,
    GUIDED_TARGET_SAMPLE,
    GUIDED_TARGET_SECONDS,
)

__all__ = ["Architecture", "GuidedPlan", "TrainedArchitecture", "add_guided_arguments",
           "architecture_label", "check_guided_arguments", "model_digest", "mpnn_label",
           "parse_architectures", "variant_config"]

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


# -- options ---------------------------------------------------------------------------


def add_guided_arguments(parser: argparse.ArgumentParser) -> None:
    """The options only ``--guided`` reads (``--benchmarks``, ``--sample``,
    ``--time-limit``, ``--data``, ``--generate``, ``--dynamic-only``, ``--seed``,
    ``--out``, ``--resume`` and the executor's are the bench's own; ``--sample``
    defaults to 100 and ``--time-limit`` to 10 s with ``--guided``)."""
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


def parse_architectures(text: str) -> tuple[Architecture, ...]:
    """``"5x32,3x32,5x32-nores"`` -> architectures (``"none"``: none)."""
    if str(text).strip().lower() == "none":
        return ()
    found = []
    for part in comma_names(text):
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


def architecture_label(plan: GuidedPlan, architecture: Architecture) -> str:
    return f"{mpnn_label(plan.architecture_depth)} {architecture.spec}"


def variant_config(base: StackConfig, label: str, *, depth: int | None = None,
                   checkpoint: str | None = None, strong_check: bool = True) -> StackConfig:
    """``base`` (``dtnu/ts``) with the child order ``mpnn_order`` (``max_depth =
    depth``) and ``[model]`` ``checkpoint`` when ``depth`` is given, and without the
    strong-controllability check when ``strong_check`` is false: the stack variant
    ``--guided`` measures, equal to ``dtnu/mpnn-ts`` with another ``max_depth``."""
    choices = dict(base.choices)
    if depth is not None:
        choices["child_order"] = (ComponentChoice("mpnn_order", {"max_depth": depth,
                                                                 "threads": 1},
                                                  "child_order"),)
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


def _refuse_guided_only(args: argparse.Namespace) -> None:
    """A ``--guided`` option given without ``--guided`` would be silently unread."""
    for name in GUIDED_ONLY:
        if getattr(args, name, None) is not None:
            raise ConfigError("only read with --guided", field="--" + name.replace("_", "-"),
                              value=getattr(args, name))


def _variant_configs(depths: tuple[int, ...], checkpoint: str,
                     host: Any) -> dict[str, StackConfig]:
    """Every stack variant of the run but the shipped stacks: MPNN-TS-X for each
    depth, and each MPNN-TS-X and ``dtnu/ts`` without the strong check (§6.3)."""
    from maneuver.stack import resolve_stack

    base = resolve_stack(REFERENCE, host)
    configs: dict[str, StackConfig] = {}
    for depth in depths:
        label = mpnn_label(depth)
        configs[label] = variant_config(base, label, depth=depth, checkpoint=checkpoint)
        configs[label + SEARCH_ONLY] = variant_config(base, label + SEARCH_ONLY, depth=depth,
                                                      checkpoint=checkpoint,
                                                      strong_check=False)
    configs[REFERENCE + SEARCH_ONLY] = variant_config(base, REFERENCE + SEARCH_ONLY,
                                                      strong_check=False)
    return configs


def check_guided_arguments(args: argparse.Namespace, host: Any = None) -> GuidedPlan | None:
    """Refuse a bad ``--guided`` option, or a guided-only option without ``--guided``,
    before any work (one-line :class:`~maneuver.errors.ManeuverError`); the plan
    (``None`` without ``--guided``).

    The model is looked up and one MPNN-TS stack assembled here, so that a missing or
    unusable checkpoint is one line before the first solve.
    """
    if not getattr(args, "guided", False):
        _refuse_guided_only(args)
        return None
    if args.stacks != ",".join(DEFAULT_STACKS):
        raise ConfigError("--guided measures --baselines and MPNN-TS-X (--depths), not "
                          "--stacks", field="--stacks", value=args.stacks)
    if not _torch_available():
        raise MissingDependencyError("bench dtnu --guided (the MPNN)", "torch", "learn")
    depths = tuple(distinct_integers(args.depths or ",".join(map(str, DEFAULT_DEPTHS)),
                                     "--depths", low=1, high=1_000_000, example="5,15,60"))
    baselines = tuple(dict.fromkeys(
        comma_names(args.baselines or ",".join(DEFAULT_BASELINES))))
    if not baselines:
        raise ConfigError("no stack given", field="--baselines", value=args.baselines)
    check_stacks(list(baselines), "dtnu", host)
    architectures = parse_architectures(args.architectures or DEFAULT_ARCHITECTURES)
    check_positive(args.train_seconds, "--train-seconds")
    check_positive(args.architecture_sample, "--architecture-sample", integer=True)
    check_positive(args.architecture_depth, "--architecture-depth", integer=True)
    if args.dataset is not None and not Path(args.dataset).is_file():
        raise InputError("no such dataset file (JSON Lines of 'maneuver train dtnu "
                         "--generate')", source=str(args.dataset), field="--dataset")
    pairs_text = args.perroquet_pairs or ",".join(map(str, DEFAULT_PERROQUET_PAIRS))
    pairs = () if pairs_text.strip().lower() == "none" else tuple(distinct_integers(
        pairs_text, "--perroquet-pairs", low=1, high=MAX_PAIRS, example="3,10,20"))
    location = args.model or PACKAGED_MODEL
    digest = model_digest(location)  # a missing checkpoint: one line
    if host is None:
        from maneuver.plugin_host import build_plugin_host

        host = build_plugin_host()
    configs = _variant_configs(depths, _checkpoint_for_stack(location), host)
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
