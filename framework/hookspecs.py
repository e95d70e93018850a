"""Every hook of maneuver, one documented spec per hook (pytest's hookspec.py style).

Registration hooks return iterables of specs that the host collects into its
registry; there is one per component kind declared in :mod:`maneuver.specs`
(``maneuver_register_problems``, ``..._solvers``, ``..._bounds``, ``..._heuristics``,
``..._backends``, ``..._models``, ``..._executors``, ``..._benchmarks``,
``..._trainers``, ``..._commands``), written out below (a test checks that they are
the kinds' hooks); event hooks are called at coarse points of a solve, never inside
a search loop.  Plugins implement them with ``@maneuver.hookimpl``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import pluggy

from maneuver.specs import SPEC_KINDS, ComponentSpec

PROJECT_NAME = "maneuver"

hookspec = pluggy.HookspecMarker(PROJECT_NAME)
hookimpl = pluggy.HookimplMarker(PROJECT_NAME)


def _registration_hookspec(spec_class: type[ComponentSpec]) -> Callable[[], Iterable[Any]]:
    """The registration hook of one component kind, documented by its spec class."""

    def register() -> Iterable[Any]:
        raise NotImplementedError  # a hook specification is never called itself

    register.__name__ = register.__qualname__ = spec_class.hook_name()
    summary = (spec_class.__doc__ or "").strip().split("\n\n")[0]
    register.__doc__ = (f"Return the :class:`~maneuver.specs.{spec_class.__name__}` objects "
                        f"this plugin provides.\n\n{spec_class.__name__}: {summary}")
    return hookspec(register)


def registration_hooks() -> dict[str, str]:
    """Registration hook name -> spec kind it returns, for every kind declared so far."""
    return {cls.hook_name(): kind for kind, cls in SPEC_KINDS.items()}


def later_kind_hookspecs() -> type | None:
    """Hook specifications of kinds declared after this module was imported (a plugin
    package declaring a kind of its own), as a namespace pluggy can add; ``None``
    when there are none."""
    later = {cls.hook_name(): _registration_hookspec(cls) for cls in SPEC_KINDS.values()
             if cls.hook_name() not in globals()}
    return type("LaterKindHooks", (), later) if later else None


#: Registration hook name -> spec kind, for the kinds of :mod:`maneuver.specs`.
REGISTRATION_HOOKS: dict[str, str] = registration_hooks()


# -- registration hooks: one per kind of maneuver.specs, written out so that readers,
# IDEs and type checkers see them (tests/framework/test_hookspecs.py checks that they
# are exactly the kinds' hooks); kinds a plugin package declares later get theirs
# from later_kind_hookspecs().

@hookspec
def maneuver_register_problems() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.ProblemSpec` objects this plugin provides:
    problem definitions (instance loading, formatting, statuses)."""
    raise NotImplementedError


@hookspec
def maneuver_register_solvers() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.SolverSpec` objects this plugin provides:
    solvers or engines, each building an object with ``solve(instance, context)``."""
    raise NotImplementedError


@hookspec
def maneuver_register_bounds() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.BoundSpec` objects this plugin provides:
    admissible lower bounds (interface :class:`maneuver.protocols.Bound`)."""
    raise NotImplementedError


@hookspec
def maneuver_register_heuristics() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.HeuristicSpec` objects this plugin provides:
    initial incumbents of exact searches, or child orders of tree searches."""
    raise NotImplementedError


@hookspec
def maneuver_register_child_orders() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.ChildOrderSpec` objects this plugin provides:
    orders of the children of OR nodes in an AND/OR search (``[child_order]``)."""
    raise NotImplementedError


@hookspec
def maneuver_register_backends() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.BackendSpec` objects this plugin provides:
    backends for leaves or subproblems (MILP, SAT, difference constraints...)."""
    raise NotImplementedError


@hookspec
def maneuver_register_capabilities() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.CapabilitySpec` objects this plugin provides:
    capabilities a backend may offer, each with the Protocol its backends implement."""
    raise NotImplementedError


@hookspec
def maneuver_register_models() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.ModelSpec` objects this plugin provides:
    learned models, whose ``factory(config)`` loads a checkpoint once per stack."""
    raise NotImplementedError


@hookspec
def maneuver_register_executors() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.ExecutorSpec` objects this plugin provides:
    where batches of independent jobs run (:mod:`maneuver.executors`)."""
    raise NotImplementedError


@hookspec
def maneuver_register_benchmarks() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.BenchmarkSpec` objects this plugin provides:
    the benchmarks behind ``maneuver bench NAME``."""
    raise NotImplementedError


@hookspec
def maneuver_register_trainers() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.TrainerSpec` objects this plugin provides:
    the offline phase behind ``maneuver train NAME`` (data generation and training)."""
    raise NotImplementedError


@hookspec
def maneuver_register_commands() -> Iterable[Any]:
    """Return the :class:`~maneuver.specs.CommandSpec` objects this plugin provides:
    top-level CLI commands (``maneuver NAME ...``)."""
    raise NotImplementedError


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


#: Event hooks, called by the stack.
EVENT_HOOKS: tuple[str, ...] = (
    "maneuver_solve_start",
    "maneuver_incumbent",
    "maneuver_solve_finish",
)
