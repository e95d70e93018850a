"""Typed errors of maneuver.

Every error a user can cause derives from :class:`ManeuverError`; the CLI prints
``str(error)`` on one line and exits with code 2, so messages must name the file,
the field and the offending value.
"""

from __future__ import annotations

import math

#: A value's text in a message is cut to this many characters (a 400-digit number or
#: a megabyte string must not fill the terminal, and must not fail to print).
VALUE_TEXT_LIMIT = 80


def short_int(value: int) -> int | str:
    """An integer as itself, or, when it has about 100 digits or more, its first digits
    and its length (a JSON number may have thousands of digits, and Python refuses to
    write ints above 4300 digits as text)."""
    if value.bit_length() < 3 * 120:
        return value
    try:
        text = str(value)
    except ValueError:  # beyond Python's int-to-text digit limit
        return f"an integer of about {int(value.bit_length() * math.log10(2)) + 1} digits"
    return f"{text[:20]}... ({len(text.lstrip('-'))} digits)"


def value_text(value: object) -> str:
    """``repr(value)`` for a message, shortened past :data:`VALUE_TEXT_LIMIT`
    characters (huge ints as :func:`short_int` writes them)."""
    if isinstance(value, int) and not isinstance(value, bool):
        shown = short_int(value)
        if isinstance(shown, str):
            return shown
    try:
        text = repr(value)
    except (ValueError, RecursionError):
        return f"<a {type(value).__name__} that cannot be shown>"
    if len(text) <= VALUE_TEXT_LIMIT:
        return text
    return f"{text[:VALUE_TEXT_LIMIT - 20]}...{text[-10:]} ({len(text)} characters)"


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
            text += f" (got {value_text(value)})"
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
            text += f" (got {value_text(value)})"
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
