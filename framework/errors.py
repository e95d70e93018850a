"""Typed errors of maneuver.

Every error a user can cause derives from :class:`ManeuverError`; the CLI prints
``str(error)`` on one line and exits with code 2, so messages must name the file,
the field and the offending value.
"""

from __future__ import annotations


class ManeuverError(Exception):
    """Base of every error maneuver raises on purpose."""


class InputError(ManeuverError):
    """Bad data in an instance, graph or mission file (or an in-memory equivalent)."""

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None,
                 value: object = None) -> None:
        self.source = source
        self.field = field
        self.value = value
        parts = []
        if source:
            parts.append(str(source))
        if field:
            parts.append(f"field '{field}'")
        prefix = ": ".join(parts)
        text = f"{prefix}: {message}" if prefix else message
        if value is not None:
            text += f" (got {value!r})"
        super().__init__(text)


class ConfigError(InputError):
    """Bad stack configuration (TOML) or component options."""


class PluginError(ManeuverError):
    """A plugin could not be loaded or misbehaves."""


class UnknownComponentError(ManeuverError):
    """A component name that no registered plugin provides."""

    def __init__(self, kind: str, name: str, known: list[str], *, suggestion: str | None = None):
        self.kind = kind
        self.name = name
        self.known = sorted(known)
        hint = f" did you mean {suggestion!r}?" if suggestion else ""
        super().__init__(
            f"unknown {kind} {name!r};{hint} known: {', '.join(self.known) or '(none)'}"
        )


class MissingDependencyError(ManeuverError):
    """A component needs an optional module that is not installed."""

    def __init__(self, component: str, module: str, extra: str | None):
        self.component = component
        self.module = module
        self.extra = extra
        install = f": pip install 'maneuver[{extra}]'" if extra else ""
        super().__init__(f"{component} needs {module}{install}")


class ModelError(ManeuverError):
    """A learned model that cannot be used: a checkpoint that is missing, unreadable,
    of another format version, architecture, problem or graph, weights that do not
    fit the network, or a device this torch cannot reach.

    The message names the checkpoint (``source``) and the field at fault, as
    :class:`InputError` does for instance files.
    """

    def __init__(self, message: str, *, source: str | None = None, field: str | None = None,
                 value: object = None) -> None:
        self.source = source
        self.field = field
        self.value = value
        parts = [str(part) for part in (source, f"field '{field}'" if field else None) if part]
        text = f"{': '.join(parts)}: {message}" if parts else message
        if value is not None:
            text += f" (got {value!r})"
        super().__init__(text)


class BudgetError(ConfigError, ValueError):
    """A :class:`~maneuver.Budget` with a value of the wrong type or range (also a
    ``ValueError``, as it always was)."""


class ResultFormatError(InputError, ValueError):
    """A serialized :class:`~maneuver.Result` that is not valid (``Result.from_json``,
    ``Result.from_dict``); also a ``ValueError``."""


class ApiUsageError(ConfigError, TypeError):
    """A public function called with an argument of the wrong type
    (``stack.solve(mission, 5)``); also a ``TypeError``."""
