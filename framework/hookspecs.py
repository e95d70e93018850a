"""Every hook of maneuver, one documented spec per hook (pytest's hookspec.py style).

Registration hooks return iterables of specs that the host collects into its
registry; there is one per component kind declared in :mod:`maneuver.specs`
(``maneuver_register_problems``, ``..._solvers``, ``..._bounds``, ``..._heuristics``,
``..._backends``, ``..._models``, ``..._executors``, ``..._benchmarks``,
``..._commands``), generated from the kind's declaration; event hooks are called
at coarse points of a solve, never inside a search loop.  Plugins implement them
with ``@maneuver.hookimpl``.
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

for _kind, _spec_class in SPEC_KINDS.items():
    globals()[_spec_class.hook_name()] = _registration_hookspec(_spec_class)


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
