"""Strict JSON reading and tidy JSON writing for maneuver's data files.

Duplicate keys and ``NaN``/``Infinity`` are refused (a file that means two things
is an error, not a guess); every failure is an :class:`~maneuver.errors.InputError`
naming the file, the line and the column.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.json_data import no_duplicate_keys

# -- JSON helpers ---------------------------------------------------------------------------

def read_text_file(path: Path) -> str:
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", source=str(path)) from None
    except UnicodeDecodeError as error:
        raise InputError(f"not UTF-8 text (byte {error.start})", source=str(path)) from None
    except OSError as error:
        raise InputError(f"cannot read file: {error.strerror or error}",
                         source=str(path)) from None


def _refuse_constant(name: str) -> Any:
    raise ValueError(f"{name} is not valid JSON")


def parse_json(text: str, source: str | None) -> Any:
    """Parse JSON strictly: no duplicate keys, no ``NaN``/``Infinity``."""
    try:
        return json.loads(text, object_pairs_hook=no_duplicate_keys,
                          parse_constant=_refuse_constant)
    except json.JSONDecodeError as error:
        raise InputError(f"malformed JSON at line {error.lineno}, column {error.colno}: "
                         f"{error.msg}", source=source) from None
    except ValueError as error:
        raise InputError(f"malformed JSON: {error}", source=source) from None
    except RecursionError:
        raise InputError("malformed JSON: nested too deeply", source=source) from None


def read_json_file(path: Path) -> Any:
    return parse_json(read_text_file(path), str(path))


def format_json(data: Any) -> str:
    """JSON text with one node or edge per line: readable and diff-friendly when large."""
    return _format(data, 0) + "\n"


def _format(value: Any, depth: int) -> str:
    pad = "  " * (depth + 1)
    if isinstance(value, dict) and value:
        items = [f"{pad}{json.dumps(k)}: {_format(v, depth + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + "  " * depth + "}"
    if isinstance(value, list) and value and any(isinstance(v, dict) for v in value):
        items = [pad + json.dumps(v, separators=(", ", ": ")) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + "  " * depth + "]"
    return json.dumps(value, separators=(", ", ": "))


def write_text_file(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise InputError(f"cannot write file: {error.strerror or error}",
                         source=str(path)) from None

