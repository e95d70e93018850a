"""Where ``maneuver bench dtnu`` finds the thesis' benchmarks B1-B3 and what it reads
of them (thesis §6.2.6), shared by the R-TDC run and its ``--guided`` run.

The files 10-20.txt, 20-25.txt and 25-30.txt are found by :func:`benchmark_directory`
(``--data``, ``$MANEUVER_DATA``, else ``../shared/benchmarks/dtnu-thesis`` relative
to the repository root); ``--generate`` stands the §6.2.5 generator's DTNUs in for
them (:mod:`maneuver.problems.dtnu.experiments.generated_benchmarks`), and
``--dynamic-only`` those of its DTNUs proven not strongly controllable
(:mod:`maneuver.problems.dtnu.experiments.dynamic_benchmarks`).  The curves
of Figures 6.6-6.9 (instances decided within an allocated time) and the outcome
counts are computed here for both reports.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from maneuver.errors import ConfigError, InputError
from maneuver.problems.dtnu.experiments.generated_benchmarks import (
    dynamic_name,
    generate_benchmarks,
    generated_name,
    source_label,
    thesis_name,
)
from maneuver.problems.dtnu.experiments.thesis_figures import BENCHMARKS
from maneuver.problems.dtnu.formats.io import read_dtnus
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.status import DECIDED, DtnuStatus

#: The data root the DTNU benchmarks are looked up under (``--data`` first).
DATA_VARIABLE = "MANEUVER_DATA"
#: Deprecated: the benchmark folder itself; read after ``--data`` and ``$MANEUVER_DATA``.
ENVIRONMENT_VARIABLE = "MANEUVER_DTNU_BENCHMARKS"
#: Where the benchmark files lie under a data root (``--data``, ``$MANEUVER_DATA``).
DATA_SUBFOLDER = Path("benchmarks") / "dtnu-thesis"
BENCHMARK_FILES = tuple(thesis.file for thesis in BENCHMARKS.values())
#: How to get the files when they are absent (the thesis text gives no address).
HOW_TO_GET = ("get the benchmarks published with the thesis (K. Osanlou, 'Learning "
              "off-road maneuver plans for autonomous vehicles', PhD thesis, Université PSL, "
              "2021, §6.2.6) and give their data root with --data DIR or $MANEUVER_DATA "
              "(the files in DIR/benchmarks/dtnu-thesis or in DIR), or run the same protocol "
              "on DTNUs of the thesis' generator with --generate")


def repository_root() -> Path | None:
    """The checkout this package runs from (an editable install), else ``None``.

    Computed from this file's location: ``problems/dtnu/experiments/benchmark_data.py``
    of a checkout has the repository's ``pyproject.toml`` three folders up; an
    installed copy (``site-packages/maneuver/problems/dtnu/experiments``) has not, and
    then only ``--data`` and ``$MANEUVER_DATA`` say where the data is.
    """
    root = Path(__file__).resolve().parents[3]
    if (root / "pyproject.toml").is_file() and (root / "problems" / "dtnu").is_dir():
        return root
    return None


def _default_directories() -> tuple[Path, ...]:
    """``../shared/benchmarks/dtnu-thesis`` relative to the checkout (none installed)."""
    root = repository_root()
    return () if root is None else (root.parent / "shared" / DATA_SUBFOLDER,)


#: The repository default, tried when neither ``--data`` nor a variable is set.
DEFAULT_DIRECTORIES: tuple[Path, ...] = _default_directories()
#: The stacks ``maneuver bench dtnu`` measures unless ``--stacks`` says otherwise.
DEFAULT_STACKS = ("dtnu/ts",)
#: Allocated times (s) at which the curves are printed; the time-out is always added.
GRID_SECONDS = (0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 20.0, 30.0, 60.0, 90.0, 120.0, 180.0)


class BenchmarkDataNotFound(InputError):
    """The thesis' DTNU benchmark files are not where they were looked for.

    ``configured_by`` names what pointed there (``--data``, ``$MANEUVER_DATA``,
    ``$MANEUVER_DTNU_BENCHMARKS``), ``None`` when only the repository default was
    tried: tests skip in that case only (the files lie beside the repository, not in
    it), and fail when a configured location is wrong.
    """

    def __init__(self, message: str, *, configured_by: str | None) -> None:
        self.configured_by = configured_by
        super().__init__(f"{message}; {HOW_TO_GET}")


def _holds_benchmarks(directory: Path) -> bool:
    return any((directory / name).is_file() for name in BENCHMARK_FILES)


def _in_data_root(root: Path, configured_by: str) -> Path:
    """``root/benchmarks/dtnu-thesis`` when it is a folder, else ``root`` itself when it
    holds a benchmark file directly (a folder of the three files is accepted as is)."""
    nested = root / DATA_SUBFOLDER
    if nested.is_dir():
        return nested
    if root.is_dir() and _holds_benchmarks(root):
        return root
    raise BenchmarkDataNotFound(
        f"the thesis' DTNU benchmarks ({', '.join(BENCHMARK_FILES)}) were not found in "
        f"{nested} nor in {root} (data root given by {configured_by})",
        configured_by=configured_by)


def benchmark_directory(data: Path | str | None = None) -> Path:
    """The folder holding 10-20.txt, 20-25.txt and 25-30.txt.

    The first of these that is set decides, and then only it: ``data`` (the
    ``--data`` option) and ``$MANEUVER_DATA``, data roots (see :func:`_in_data_root`);
    the deprecated ``$MANEUVER_DTNU_BENCHMARKS``, the benchmark folder itself; else
    :data:`DEFAULT_DIRECTORIES`, ``../shared/benchmarks/dtnu-thesis`` relative to the
    repository root (nothing for an installed copy).  Absent:
    :class:`BenchmarkDataNotFound`, which names what was tried and how to get the
    files.
    """
    if data is not None and str(data) != "":
        return _in_data_root(Path(data), "--data")
    configured = os.environ.get(DATA_VARIABLE)
    if configured:
        return _in_data_root(Path(configured), f"${DATA_VARIABLE}")
    legacy = os.environ.get(ENVIRONMENT_VARIABLE)
    if legacy:
        directory = Path(legacy)
        if not directory.is_dir():
            raise BenchmarkDataNotFound(
                f"{directory}: the DTNU benchmark folder does not exist (set by "
                f"${ENVIRONMENT_VARIABLE}, deprecated: use ${DATA_VARIABLE})",
                configured_by=f"${ENVIRONMENT_VARIABLE}")
        return directory
    for directory in DEFAULT_DIRECTORIES:
        if directory.is_dir():
            return directory
    tried = ", ".join(str(d) for d in DEFAULT_DIRECTORIES) or \
        "no repository default (an installed copy)"
    raise BenchmarkDataNotFound(
        f"the thesis' DTNU benchmarks ({', '.join(BENCHMARK_FILES)}) were not found: neither "
        f"--data nor ${DATA_VARIABLE} is set, and tried {tried}", configured_by=None)


def find_benchmark_directory(data: Path | str | None = None) -> Path | None:
    """:func:`benchmark_directory`, or ``None`` when nothing points anywhere and the
    repository default is absent (a wrong ``--data`` or variable still raises).

    For tests and scripts that skip when the files are not beside the checkout, and
    only then.
    """
    try:
        return benchmark_directory(data)
    except BenchmarkDataNotFound as absent:
        if absent.configured_by is not None:
            raise
        return None


def benchmark_file(name: str, directory: Path) -> Path:
    """The file of benchmark ``name`` (``B1``, ``B2`` or ``B3``) in ``directory``."""
    if name not in BENCHMARKS:
        raise InputError(f"unknown DTNU benchmark; known: {', '.join(BENCHMARKS)}",
                         field="--benchmarks", value=name)
    path = directory / BENCHMARKS[name].file
    if not path.is_file():
        raise InputError(f"benchmark {name} file is missing (the data is incomplete); "
                         f"{HOW_TO_GET}", source=str(path))
    return path


def selected(args: argparse.Namespace) -> tuple[list[str], list[str]]:
    """The benchmarks and stacks asked for, in order."""
    names = list(dict.fromkeys(n.strip().upper() for n in args.benchmarks.split(",")
                               if n.strip()))
    stacks = list(dict.fromkeys(s.strip() for s in args.stacks.split(",") if s.strip()))
    if not names:
        raise ConfigError("no benchmark given", field="--benchmarks", value=args.benchmarks)
    if not stacks:
        raise ConfigError("no stack given", field="--stacks", value=args.stacks)
    return names, stacks


def time_limit_of(name: str, args: argparse.Namespace) -> float:
    """``--time-limit`` if given, else the thesis' time-out of the benchmark.

    ``name`` is ``B1``... or a drawn stand-in's ``B1-generated``, ``B1-dynamic``...
    (same time-out).
    """
    if args.time_limit is not None:
        return float(args.time_limit)
    return BENCHMARKS[thesis_name(name)].timeout


def benchmark_instances(args: argparse.Namespace) -> list[tuple[str, str, list[DTNU]]]:
    """``(label, file column, DTNUs)`` of every benchmark asked for, in order.

    The thesis' files (found by :func:`benchmark_directory`), their first ``--sample``
    DTNUs; or with ``--generate`` the stand-ins ``B1-generated``... of
    :mod:`~maneuver.problems.dtnu.experiments.generated_benchmarks`, ``--sample`` of
    each (500 by default, the thesis' count); with ``--dynamic-only`` the first
    ``--sample`` DTNUs of :mod:`~maneuver.problems.dtnu.experiments.dynamic_benchmarks`
    (proven not strongly controllable), ``B1-dynamic``...
    """
    names, _ = selected(args)
    if getattr(args, "dynamic_only", False):
        from maneuver.problems.dtnu.experiments.dynamic_benchmarks import (
            draw_dynamic_benchmarks,
            dynamic_source_label,
        )

        count = args.sample if args.sample is not None else BENCHMARKS[names[0]].instances
        drawn = draw_dynamic_benchmarks(names, count, args.seed)
        return [(label, dynamic_source_label(args.seed), dtnus)
                for label, dtnus in drawn.items()]
    if getattr(args, "generate", False):
        count = args.sample if args.sample is not None else BENCHMARKS[names[0]].instances
        made = generate_benchmarks(names, count, args.seed, label="bench dtnu: generating")
        return [(label, source_label(args.seed), dtnus) for label, dtnus in made.items()]
    directory = benchmark_directory(getattr(args, "data", None))
    found = []
    for name in names:
        path = benchmark_file(name, directory)
        dtnus = read_dtnus(path)
        if args.sample is not None:
            dtnus = dtnus[:args.sample]
        found.append((name, path.name, dtnus))
    return found


def labels_of(args: argparse.Namespace) -> list[str]:
    """The ``benchmark`` column of the rows asked for: ``B1``, ``B1-generated`` or
    ``B1-dynamic``..."""
    names, _ = selected(args)
    if getattr(args, "dynamic_only", False):
        return [dynamic_name(n) for n in names]
    return [generated_name(n) for n in names] if getattr(args, "generate", False) else names


def curve_grid(timeout: float) -> list[float]:
    """Allocated times of the printed curve: the grid below the time-out, then it."""
    return [t for t in GRID_SECONDS if t < timeout] + [timeout]


def curve(rows: Iterable[dict[str, Any]], grid: Iterable[float]) -> list[tuple[float, int, int]]:
    """``(t, decided within t, strategy found within t)`` for every t of ``grid``.

    The y-values of thesis Figures 6.6-6.9: an instance counts at t when its solve
    ended (with a strategy or a proof of non-R-TDC) in at most t seconds.
    """
    finished = [(float(r["seconds"]), r["status"]) for r in rows if r["status"] in DECIDED]
    return [(t, sum(1 for s, _ in finished if s <= t),
             sum(1 for s, status in finished if s <= t and status == DtnuStatus.CONTROLLABLE.value))
            for t in grid]


def outcome_counts(rows: list[dict[str, Any]]) -> dict[str, int]:
    """Strategy found / proven not R-TDC / time-out / error, and decisions after the time-out."""
    counts = {"strategy": 0, "not_rtdc": 0, "timeout": 0, "error": 0, "late": 0}
    for row in rows:
        status = row["status"]
        if status == DtnuStatus.CONTROLLABLE.value:
            counts["strategy"] += 1
        elif status == DtnuStatus.NOT_CONTROLLABLE.value:
            counts["not_rtdc"] += 1
        elif status == "error":
            counts["error"] += 1
        else:
            counts["timeout"] += 1
        if status in DECIDED and float(row["seconds"]) > float(row["time_limit"]):
            counts["late"] += 1
    return counts
