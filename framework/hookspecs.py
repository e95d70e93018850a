"""Every hook of maneuver, one documented spec per hook (pytest's hookspec.py style).

Registration hooks return iterables of specs that the host collects into its
registry; event hooks are called at coarse points of a solve, never inside a
search loop.  Plugins implement them with ``@maneuver.hookimpl``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import pluggy

PROJECT_NAME = "maneuver"

hookspec = pluggy.HookspecMarker(PROJECT_NAME)
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)


@hookspec
def maneuver_register_problems() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.ProblemSpec` objects this plugin provides."""


@hookspec
def maneuver_register_solvers() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.SolverSpec` objects (solvers and engines)."""


@hookspec
def maneuver_register_bounds() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.BoundSpec` objects (admissible lower bounds)."""


@hookspec
def maneuver_register_heuristics() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.HeuristicSpec` objects (initial incumbents)."""


@hookspec
def maneuver_register_backends() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.BackendSpec` objects (MILP, SAT, STN...)."""


@hookspec
def maneuver_register_models() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.ModelSpec` objects (learned guidance)."""


@hookspec
def maneuver_register_executors() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.ExecutorSpec` objects (batch job runners)."""


@hookspec
def maneuver_register_benchmarks() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.BenchmarkSpec` objects (``maneuver bench NAME``)."""


@hookspec
def maneuver_register_commands() -> Iterable[Any]:
    """Return :class:`~maneuver.specs.CommandSpec` objects (top-level ``maneuver`` commands)."""


@hookspec
def maneuver_solve_start(stack: Any, instance: Any) -> None:
    """Called once when ``Stack.solve`` starts, before the solver runs."""


@hookspec
def maneuver_incumbent(stack: Any, objective: float, source: str) -> None:
    """Called when a solver reports a new incumbent (coarse: initial heuristics, improvements
    reported by the solver at most a few times per solve, never per search node)."""


@hookspec
def maneuver_solve_finish(stack: Any, instance: Any, result: Any) -> None:
    """Called once when ``Stack.solve`` returns, with the final result."""


#: Registration hook name -> spec kind it returns.
REGISTRATION_HOOKS: dict[str, str] = {
    "maneuver_register_problems": "problem",
    "maneuver_register_solvers": "solver",
    "maneuver_register_bounds": "bound",
    "maneuver_register_heuristics": "heuristic",
    "maneuver_register_backends": "backend",
    "maneuver_register_models": "model",
    "maneuver_register_executors": "executor",
    "maneuver_register_benchmarks": "benchmark",
    "maneuver_register_commands": "command",
}

#: Event hooks, called by the stack.
EVENT_HOOKS: tuple[str, ...] = (
    "maneuver_solve_start",
    "maneuver_incumbent",
    "maneuver_solve_finish",
)
