"""Checks every trainer makes before any work: the files it will write, the torch
thread count, the seed.

Why one module: a training run may spend an hour making data and training before it
writes its first checkpoint, so finding then that ``--out`` cannot be written, that
``--resume`` has nothing to continue, or that ``--threads`` is absurd loses the hour.
The three trainers (itinerary GCN, feasibility MLP, DTNU MPNN) call these functions
in their option checks, so they refuse the same things with the same one-line
messages (:class:`~maneuver.errors.ConfigError` naming the option and the value).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from maneuver.errors import ConfigError
from maneuver.executors import WORKERS_PER_CPU, usable_cpus
from maneuver.outputs import prepare_output_file
from maneuver.plugins.learning.resume import curves_path, resume_path

__all__ = ["MAX_THREADS_FLOOR", "check_seed", "check_threads", "max_threads",
           "prepare_training_outputs"]

#: ``--threads`` may always go up to this many, whatever the CPU count.
MAX_THREADS_FLOOR = 256


def max_threads() -> int:
    """The largest ``--threads`` a trainer accepts: four per usable CPU (as the
    executors' worker cap, :func:`maneuver.executors.worker_count`), and at least
    :data:`MAX_THREADS_FLOOR`.  Why a cap: torch starts every thread it is told to,
    and a million of them crash the process instead of raising an error."""
    return max(MAX_THREADS_FLOOR, WORKERS_PER_CPU * usable_cpus())


def check_threads(value: int, flag: str = "--threads") -> None:
    """Refuse a thread count below 1 or above :func:`max_threads` (one line)."""
    cap = max_threads()
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= cap:
        raise ConfigError(f"expected a thread count from 1 to {cap} (4 per CPU, at least "
                          f"{MAX_THREADS_FLOOR})", field=flag, value=value)


def check_seed(value: int, flag: str = "--seed") -> None:
    """Refuse a negative seed (numpy's generators take seeds >= 0 only)."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 0:
        raise ConfigError("expected a seed >= 0", field=flag, value=value)


def prepare_training_outputs(out: Path | str, *, resume: bool, field: str = "--out",
                             beside: Iterable[Path] = ()) -> Path:
    """Prove every file a training run writes can be written, before any work.

    ``out`` is the best checkpoint; its resume file and curves lie beside it, and
    ``beside`` names any other file the trainer writes there (the feasibility
    baseline's checkpoint, the policy gradient's window).  Each is checked with
    :func:`maneuver.outputs.prepare_output_file` (its folder created, a probe written),
    and with ``resume`` the resume file must already exist.  Returns ``out``.
    """
    target = prepare_output_file(out, field=field)
    for path in (resume_path(target), curves_path(target), *beside):
        prepare_output_file(path, field=field)
    if resume and not resume_path(target).is_file():
        raise ConfigError(f"no resume file {resume_path(target)} to continue from (train "
                          "without --resume first)", field="--resume")
    return target
