"""The plan of ``maneuver bench itinerary --guided`` (thesis §3.2.4 Tables 3.2-3.3,
§3.3.5 Tables 3.5-3.6, §4.2): the variants measured, the options, checked before
any work, and the benchmark instances with the check that none of them is in the
training data.

A variant is a stack file with or without a learned guide (:class:`Variant`); the
benchmark instances are Algorithm 1 instances of another seed than the teacher's
(:func:`bench_missions`), and :func:`drop_overlapping` removes from the training
data every example equal to one of them.  The runner is :mod:`.guided_bench`, the
report :mod:`.guided_report`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.batch import check_positive, comma_names, integer_range
from maneuver.errors import ConfigError, MissingDependencyError, ModelError
from maneuver.problems.itinerary import generators
from maneuver.problems.itinerary.model import Graph, Mission
from maneuver.problems.itinerary.paths.shortest_paths import shortest_paths

__all__ = ["VARIANTS", "VARIANT_OF", "Variant", "add_guided_arguments", "bench_missions",
           "check_guided_arguments", "drop_overlapping", "mission_key", "overlap_count"]

GUIDED_COUNTS: tuple[int, ...] = tuple(range(5, 13))
#: The benchmark's Algorithm 1 seed is ``--seed`` plus this; the teacher's is ``--seed``.
BENCH_SEED_OFFSET = 100_003
AGNOSTIC_NEXT = "package:maneuver.problems.itinerary.learning/gcn-agnostic.pt"
AGNOSTIC_VALUE = "package:maneuver.problems.itinerary.learning/gcn-agnostic-value.pt"


@dataclass(frozen=True)
class Variant:
    """One measured configuration: its section, the stack it builds, the model it
    needs (``None``, ``"next"``/``"value"`` per graph, ``"agnostic-next"``/
    ``"agnostic-value"``), and its reference in the thesis."""

    name: str
    section: str
    model: str | None
    text: str


_BNB = '[solver]\nname = "bnb"\n\n[bound]\nname = "zeta"\n'
_FLOW = '[solver]\nname = "flow"\nprobing = "{probing}"\n\n[backend]\nname = "highs"\n'
_GCN_ORDER = '\n[[heuristics]]\nname = "gcn_order"\n'
_NN2OPT = '\n[[heuristics]]\nname = "nearest_neighbour_two_opt"\n'
_ASTAR = '[solver]\nname = "astar"\nheuristic = "mst"\n'
_ASTAR_GUIDED = '[solver]\nname = "astar_guided"\n\n[[heuristics]]\nname = "gcn_value"\n'

VARIANTS: tuple[Variant, ...] = (
    Variant("bnb-plain", "bnb", None, _BNB),
    Variant("bnb+nn2opt", "bnb", None, _BNB + _NN2OPT),
    Variant("bnb+gcn", "bnb", "next", _BNB + _GCN_ORDER),
    Variant("bnb+gcn-agnostic", "bnb", "agnostic-next", _BNB + _GCN_ORDER),
    Variant("flow", "flow", None, _FLOW.format(probing="none")),
    Variant("flow+nn2opt", "flow", None, _FLOW.format(probing="incumbent") + _NN2OPT),
    Variant("flow+gcn", "flow", "next", _FLOW.format(probing="incumbent") + _GCN_ORDER),
    Variant("flow+gcn-probe", "flow", "next", _FLOW.format(probing="first_node") + _GCN_ORDER),
    Variant("flow+gcn-agnostic", "flow", "agnostic-next",
            _FLOW.format(probing="incumbent") + _GCN_ORDER),
    Variant("astar", "astar", None, _ASTAR),
    Variant("astar+gcn", "astar", "value", _ASTAR_GUIDED),
    Variant("astar+gcn-agnostic", "astar", "agnostic-value", _ASTAR_GUIDED),
)
VARIANT_OF = {v.name: v for v in VARIANTS}


# -- options --------------------------------------------------------------------------

def add_guided_arguments(parser: argparse.ArgumentParser) -> None:
    """The options only ``--guided`` reads (``--time-limit``, ``--seed``, ``--out``,
    ``--resume`` and the executor's are the bench's own)."""
    group = parser.add_argument_group("guided benchmark (--guided)")
    group.add_argument("--guided", action="store_true",
                       help="run the learned-guidance tables instead of A/B (trains a "
                            "per-graph GCN per graph first, cached in --out/models)")
    group.add_argument("--sample", type=int, default=10,
                       help="--guided: Algorithm 1 instances per |M| = 5..12 per graph")
    group.add_argument("--train-seconds", type=float, default=180.0,
                       help="--guided: training budget of each per-graph model")
    group.add_argument("--astar-seconds", type=float, default=10.0,
                       help="--guided: backwards A* data budget per graph")
    group.add_argument("--gamma", type=int, default=5,
                       help="--guided: teacher instances per kept (start, dest) pair")
    group.add_argument("--guided-sizes", default="22,23", metavar="LIST",
                       help="--guided: node counts of the terrain graphs (thesis G3, G4)")
    group.add_argument("--guided-counts", default="5-12", metavar="LOW-HIGH",
                       help="--guided: the |M| measured")
    group.add_argument("--variants", default=",".join(v.name for v in VARIANTS),
                       help="--guided: the variants measured")
    group.add_argument("--width", type=int, default=100,
                       help="--guided: features per GCN layer of the per-graph models")
    group.add_argument("--agnostic-model", default=None, metavar="CHECKPOINT",
                       help="--guided: the graph-agnostic next-mandatory model (default "
                            "the packaged one; skipped with a line when absent)")
    group.add_argument("--agnostic-value-model", default=None, metavar="CHECKPOINT",
                       help="--guided: the graph-agnostic value model (default packaged)")


def guided_sizes(args: argparse.Namespace) -> list[int]:
    """The node counts of ``--guided-sizes`` (each at least 4)."""
    try:
        sizes = [int(s) for s in comma_names(args.guided_sizes)]
    except ValueError:
        sizes = []
    if not sizes or min(sizes) < 4 or len(set(sizes)) != len(sizes):
        raise ConfigError("expected distinct node counts >= 4, e.g. 22,23",
                          field="--guided-sizes", value=args.guided_sizes)
    return sizes


def check_guided_arguments(args: argparse.Namespace) -> dict[str, Any]:
    """Refuse a bad ``--guided`` option before any work (one-line ``ConfigError``)."""
    check_positive(args.sample, "--sample", integer=True)
    check_positive(args.gamma, "--gamma", integer=True)
    check_positive(args.width, "--width", integer=True)
    check_positive(args.train_seconds, "--train-seconds")
    check_positive(args.astar_seconds, "--astar-seconds")
    sizes = guided_sizes(args)
    first, last = integer_range(args.guided_counts, "--guided-counts", example="5-12")
    counts = list(range(first, last + 1))
    variants = comma_names(args.variants)
    unknown = [v for v in variants if v not in VARIANT_OF]
    if not variants or unknown:
        raise ConfigError(f"unknown variant {unknown[0] if unknown else ''!r}; known: "
                          f"{', '.join(VARIANT_OF)}", field="--variants", value=args.variants)
    try:
        import torch  # noqa: F401
    except ImportError:
        raise MissingDependencyError("bench itinerary --guided", "torch", "learn") from None
    agnostic = {}
    for flag, given, default in (("--agnostic-model", args.agnostic_model, AGNOSTIC_NEXT),
                                 ("--agnostic-value-model", args.agnostic_value_model,
                                  AGNOSTIC_VALUE)):
        agnostic[flag] = _agnostic_location(flag, given, default)
    return {"sizes": sizes, "counts": counts, "variants": variants,
            "agnostic-next": agnostic["--agnostic-model"],
            "agnostic-value": agnostic["--agnostic-value-model"]}


def _agnostic_location(flag: str, given: str | None, default: str) -> str | None:
    """The checkpoint to use; ``None`` when the default one is not installed (an
    explicitly named one that does not exist is refused)."""
    from maneuver.plugins.learning.locations import resolve_checkpoint

    location = given or default
    try:
        found = resolve_checkpoint(location)
    except ModelError as error:
        if given is None:
            return None
        raise ConfigError(str(error), field=flag, value=given) from None
    return location if location.startswith("package:") else str(Path(str(found)).resolve())


# -- instances and the overlap check ----------------------------------------------------

def guided_graphs(args: argparse.Namespace, sizes: list[int]) -> dict[str, Graph]:
    """The terrain graphs (seeded ``--seed``, like table A's), named ``terrain-<n>``."""
    return {f"terrain-{n}": generators.terrain_graph(n, seed=args.seed) for n in sizes}


def instance_key(start: int, dest: int, mandatory: Any) -> tuple[int, int, frozenset[int]]:
    """An instance as the overlap check compares it: node indices, mandatory set
    without the start and destination (visited anyway)."""
    nodes = frozenset(int(m) for m in mandatory) - {int(start), int(dest)}
    return int(start), int(dest), nodes


def mission_key(mission: Mission) -> tuple[int, int, frozenset[int]]:
    return instance_key(mission.start_index, mission.dest_index, mission.required_indices)


def example_keys(examples: Any) -> list[tuple[int, int, frozenset[int]]]:
    """The instance of every training example (``(current, dest, mandatory)``)."""
    return [instance_key(c, d, np.flatnonzero(m))
            for c, d, m in zip(examples.current, examples.dest, examples.mandatory,
                               strict=True)]


def overlap_count(examples: Any, missions: list[Mission]) -> int:
    """How many of ``missions`` appear as a training example of ``examples``."""
    keys = set(example_keys(examples))
    return sum(1 for mission in missions if mission_key(mission) in keys)


def drop_overlapping(examples: Any, missions: list[Mission]) -> tuple[Any, int]:
    """``examples`` without those equal to a benchmark mission, and how many went."""
    banned = {mission_key(m) for m in missions}
    keep = np.array([key not in banned for key in example_keys(examples)], dtype=bool)
    return examples.subset(np.flatnonzero(keep)), int((~keep).sum())


def _pick(missions: list[Mission], count: int, seed: int) -> list[Mission]:
    if len(missions) <= count:
        return missions
    chosen = np.random.default_rng(seed).choice(len(missions), size=count, replace=False)
    return [missions[i] for i in sorted(chosen)]


def bench_missions(graph: Graph, counts: list[int], sample: int,
                   seed: int) -> dict[int, list[Mission]]:
    """``sample`` Algorithm 1 instances per ``|M|`` (clipped to ``n - 2``), of the
    benchmark seed (never the teacher's)."""
    out = {}
    paths = shortest_paths(graph)
    for k in counts:
        if k > graph.n - 2:
            continue
        bench_seed = seed + BENCH_SEED_OFFSET + k
        missions = generators.algorithm1_instances(graph, gamma=1, delta=k, seed=bench_seed,
                                                   sp=paths)
        out[k] = _pick(missions, sample, bench_seed)
    return out
