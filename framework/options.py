"""Validation of component options against their config dataclasses (Pyomo-style typed config).

A stack table such as ``[solver] name = "bnb"  bound_order = "nearest"`` is turned
into the solver's config dataclass; an unknown key or a value of the wrong type is
a :class:`~maneuver.errors.ConfigError` naming the file, the key and the value.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from typing import Any, Literal, Union, get_args, get_origin

from maneuver.errors import ConfigError
from maneuver.registry import suggest
from maneuver.specs import resolve


def _matches(value: Any, annotation: Any) -> tuple[bool, Any]:
    """Check ``value`` against ``annotation``; returns (ok, converted value)."""
    if annotation is Any:
        return True, value
    origin = get_origin(annotation)
    if origin is Literal:
        return value in get_args(annotation), value
    if origin in (Union, types.UnionType):
        for option in get_args(annotation):
            ok, converted = _matches(value, option)
            if ok:
                return True, converted
        return False, value
    if annotation is type(None):
        return value is None, value
    if origin in (tuple, list):
        if not isinstance(value, list | tuple):
            return False, value
        args = get_args(annotation)
        item_type = args[0] if args else Any
        converted = []
        for item in value:
            ok, item_value = _matches(item, item_type)
            if not ok:
                return False, value
            converted.append(item_value)
        return True, (tuple(converted) if origin is tuple else converted)
    if origin is dict:
        return isinstance(value, dict), value
    if annotation is bool:
        return isinstance(value, bool), value
    if annotation is int:
        return isinstance(value, int) and not isinstance(value, bool), value
    if annotation is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return True, float(value)
        return False, value
    if annotation is str:
        return isinstance(value, str), value
    if isinstance(annotation, type):
        return isinstance(value, annotation), value
    return True, value


def _describe(annotation: Any) -> str:
    if get_origin(annotation) is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(annotation))
    text = getattr(annotation, "__name__", None) or str(annotation)
    return text.replace("typing.", "")


def build_options(config_cls: Any, options: dict[str, Any], *, source: str,
                  table: str) -> Any:
    """Instantiate ``config_cls`` from ``options``, checking every key and type
    (``config_cls`` may be a :class:`~maneuver.specs.Lazy` reference to the class)."""
    config_cls = resolve(config_cls)
    if not dataclasses.is_dataclass(config_cls):
        raise TypeError(f"{config_cls!r} is not a dataclass")
    hints = typing.get_type_hints(config_cls)
    fields = {f.name: f for f in dataclasses.fields(config_cls) if f.init}
    values: dict[str, Any] = {}
    for key, value in options.items():
        if key not in fields:
            close = suggest(key, list(fields))
            hint = f"; did you mean {close!r}?" if close else ""
            known = ", ".join(sorted(fields)) or "(none)"
            raise ConfigError(f"unknown key{hint} known keys: {known}", source=source,
                              field=f"{table}.{key}")
        ok, converted = _matches(value, hints[key])
        if not ok:
            raise ConfigError(f"expected {_describe(hints[key])}", source=source,
                              field=f"{table}.{key}", value=value)
        values[key] = converted
    try:
        return config_cls(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(str(exc), source=source, field=table) from exc
