"""What a solver receives besides its instance: its components and the solve's
context (the running deadline, coarse events).

Engines hold direct references to their components (ARCHITECTURE.md, "Engines and
components"); events go to plugins through :func:`~maneuver.events.fire_event`,
never from inside a search loop.
"""

from __future__ import annotations

from typing import Any

from maneuver.budget import Deadline
from maneuver.config import component_tables
from maneuver.events import fire_event


class SolverComponents:
    """The components a stack hands its solver (engines hold direct references).

    One attribute per stack table a solver may use (``bound``, ``heuristics``,
    ``backend``, ``model``, and any kind declared later in :mod:`maneuver.specs`):
    the built object, ``None`` when the stack names none, or a list for an array of
    tables such as ``[[heuristics]]``.
    """

    def __init__(self, built: dict[str, Any] | None = None, **by_table: Any) -> None:
        self._built = {**(built or {}), **by_table}
        self._tables = component_tables()

    def __getattr__(self, table: str) -> Any:
        if table.startswith("_"):
            raise AttributeError(table)
        tables = self._tables
        if table not in tables:
            raise AttributeError(f"no component table {table!r}; tables: {', '.join(tables)}")
        return self._built.get(table, [] if tables[table] else None)


class SolveContext:
    """Per-solve context: the running deadline and coarse event reporting."""

    def __init__(self, stack: Any, deadline: Deadline) -> None:
        # ``stack``: the maneuver.stack.Stack running the solve (not imported: the
        # stack module builds contexts, so this module stays below it)
        self.stack = stack
        self.deadline = deadline
        self.incumbents: list[tuple[float, str, float]] = []

    def report_incumbent(self, objective: float, source: str) -> None:
        """Record a new incumbent and fire ``maneuver_incumbent`` (never per node)."""
        self.incumbents.append((objective, source, self.deadline.elapsed()))
        fire_event(self.stack.host, "maneuver_incumbent", stack=self.stack,
                   objective=objective, source=source)
