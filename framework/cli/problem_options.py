"""``maneuver solve``'s problem options: the flags a problem takes for itself
(``ProblemSpec.solve_options``), refused before any work where the stack's problem
does not take them, and the pictures of the answer they ask for."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from maneuver.errors import ManeuverError
from maneuver.result import Result
from maneuver.stack import Stack

#: ``maneuver solve``'s problem options (``ProblemSpec.solve_options``): flag -> key.
PROBLEM_SOLVE_OPTIONS = {"--weight": "weight", "--plot": "plot", "--geojson": "geojson",
                         "--dem": "dem"}


def problem_options(args: argparse.Namespace, stack: Stack) -> dict[str, Any]:
    """The problem options given on the command line, refused in one line when the
    stack's problem does not take them (before any work)."""
    given = {key: getattr(args, key) for key in PROBLEM_SOLVE_OPTIONS.values()
             if getattr(args, key, None) is not None}
    for flag, key in PROBLEM_SOLVE_OPTIONS.items():
        if key in given and key not in stack.problem.solve_options:
            raise ManeuverError(f"{flag}: problem {stack.problem.name!r} does not take this "
                                "option")
    check = stack.problem.check_output
    for kind in ("plot", "geojson", "dem"):
        if kind in given and check is not None:
            check(kind, Path(given[kind]))  # a bad file name is refused before the solve
    return given


def write_outputs(stack: Stack, instance: Any, result: Result,
                   options: dict[str, Any], paths: list[Path]) -> None:
    """``--plot`` / ``--geojson``: the problem's pictures of the answer (the problem
    reads its own options, e.g. ``--dem``, and the files solved)."""
    writer = stack.problem.write_output
    for kind in ("plot", "geojson"):
        if kind in options and writer is not None:
            writer(kind, instance, result, Path(options[kind]), options=options,
                   files=tuple(paths))
