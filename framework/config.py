"""Stack files: which problem, solver, bound, heuristics, child order, backend, model,
executor, budget.

A stack is a TOML file (stdlib ``tomllib``)::

    problem = "itinerary"
    description = "Held-Karp dynamic programming"

    [solver]
    name = "dp"            # every other key is an option of the solver

    [bound]                # optional
    name = "zeta"

    [[heuristics]]         # optional, ordered
    name = "nearest_neighbour_two_opt"

    [child_order]          # optional (AND/OR searches: the DTNU's d-OR children)
    name = "progress_first"

    [backend]              # optional
    name = "highs"

    [budget]               # optional
    time_limit = 60.0
    node_limit = 1_000_000

Parsing checks the shape; the options of each table are checked against their
component's config dataclass when the stack is assembled (:mod:`maneuver.stack`).
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from maneuver.budget import Budget, check_time_limit
from maneuver.errors import ConfigError
from maneuver.registry import suggest
from maneuver.specs import stack_tables


def component_tables() -> dict[str, bool]:
    """``TOML key -> is an array of tables``, for every kind a stack selects
    (derived from the kinds declared in :mod:`maneuver.specs`)."""
    return {table: cls.stack_many for table, cls in stack_tables().items()}


def top_level_keys() -> tuple[str, ...]:
    """Every key a stack file may hold at its top level."""
    return ("problem", "description", *component_tables(), "budget")


@dataclass(frozen=True)
class ComponentChoice:
    """A component named in a stack, with its raw options and where they came from.

    ``fallback``: the component built instead (with its default options) when this
    one's extra is not installed, e.g. a compiled local search replaced by the
    pure-Python one; the stack records the substitution and every result says so.
    """

    name: str
    options: dict[str, Any] = field(default_factory=dict)
    table: str = ""
    fallback: str | None = None


@dataclass(frozen=True)
class StackConfig:
    """A parsed stack file: the problem, the components chosen per table, the budget.

    ``choices`` maps each table present in the file to its choices (one, or several
    in order for an array of tables such as ``[[heuristics]]``).
    """

    problem: str
    source: str
    choices: dict[str, tuple[ComponentChoice, ...]]
    description: str = ""
    budget: Budget = field(default_factory=Budget)

    @property
    def solver(self) -> ComponentChoice:
        """The ``[solver]`` table (always present)."""
        return self.choices["solver"][0]

    def one(self, table: str) -> ComponentChoice | None:
        """The choice of a single-table kind (``bound``, ``backend``...), or ``None``."""
        chosen = self.choices.get(table, ())
        return chosen[0] if chosen else None

    def many(self, table: str) -> tuple[ComponentChoice, ...]:
        """The choices of a table (in order; empty when the file has none)."""
        return self.choices.get(table, ())

    def with_budget(self, budget: Budget | None) -> StackConfig:
        """Copy with ``budget``'s set fields overriding the file's."""
        return replace(self, budget=self.budget.merged(budget))

    def with_choice(self, choice: ComponentChoice) -> StackConfig:
        """Copy with ``choice`` replacing the table ``choice.table`` (e.g. a CLI override)."""
        return replace(self, choices={**self.choices, choice.table: (choice,)})


def _component(value: Any, table: str, source: str) -> ComponentChoice:
    if not isinstance(value, dict):
        raise ConfigError("expected a table", source=source, field=table, value=value)
    options = dict(value)
    name = options.pop("name", None)
    if not isinstance(name, str) or not name:
        raise ConfigError("missing or empty 'name'", source=source, field=f"{table}.name",
                          value=name)
    fallback = options.pop("fallback", None)
    if fallback is not None and (not isinstance(fallback, str) or not fallback):
        raise ConfigError("expected the name of a component", source=source,
                          field=f"{table}.fallback", value=fallback)
    return ComponentChoice(name, options, table, fallback)


def _budget(value: Any, source: str) -> Budget:
    if not isinstance(value, dict):
        raise ConfigError("expected a table", source=source, field="budget", value=value)
    known = {"time_limit", "node_limit"}
    for key in value:
        if key not in known:
            close = suggest(key, sorted(known))
            hint = f"; did you mean {close!r}?" if close else ""
            raise ConfigError(f"unknown key{hint} known keys: node_limit, time_limit",
                              source=source, field=f"budget.{key}")
    time_limit = value.get("time_limit")
    node_limit = value.get("node_limit")
    check_time_limit(time_limit, source=source, field="budget.time_limit")
    if node_limit is not None and (isinstance(node_limit, bool)
                                   or not isinstance(node_limit, int) or node_limit <= 0):
        raise ConfigError("expected a positive integer", source=source,
                          field="budget.node_limit", value=node_limit)
    try:
        return Budget(time_limit=float(time_limit) if time_limit is not None else None,
                      node_limit=node_limit)
    except ValueError as exc:
        raise ConfigError(str(exc), source=source, field="budget") from exc


def parse_stack(data: dict[str, Any], source: str) -> StackConfig:
    """Check the shape of a stack document (already decoded from TOML)."""
    known = top_level_keys()
    for key in data:
        if key not in known:
            close = suggest(key, list(known))
            hint = f"; did you mean {close!r}?" if close else ""
            raise ConfigError(f"unknown key{hint} known keys: {', '.join(known)}",
                              source=source, field=key)
    problem = data.get("problem")
    if not isinstance(problem, str) or not problem:
        raise ConfigError("missing or empty 'problem'", source=source, field="problem",
                          value=problem)
    if "solver" not in data:
        raise ConfigError("missing [solver] table", source=source, field="solver")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ConfigError("expected a string", source=source, field="description",
                          value=description)
    choices: dict[str, tuple[ComponentChoice, ...]] = {}
    for table, is_array in component_tables().items():
        if table not in data:
            continue
        raw = data[table]
        if is_array:
            if not isinstance(raw, list):
                raise ConfigError(f"expected an array of tables ([[{table}]])", source=source,
                                  field=table, value=raw)
            choices[table] = tuple(_component(item, f"{table}[{i}]", source)
                                   for i, item in enumerate(raw))
        else:
            choices[table] = (_component(raw, table, source),)
    return StackConfig(problem=problem, source=source, choices=choices,
                       description=description,
                       budget=_budget(data.get("budget", {}), source))


def parse_stack_text(text: str, source: str) -> StackConfig:
    """Parse TOML text into a :class:`StackConfig`."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"malformed TOML: {exc}", source=source) from exc
    return parse_stack(data, source)


def load_stack_file(path: str | Path) -> StackConfig:
    """Read and parse a stack file."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"cannot read stack file: {exc.strerror}", source=str(path)) from exc
    except UnicodeDecodeError as exc:
        raise ConfigError("stack file is not UTF-8 text", source=str(path)) from exc
    return parse_stack_text(text, str(path))
