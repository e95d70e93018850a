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


def _item_encoder() -> Any:
    """``json.dumps(item, separators=(", ", ": "))`` for one item of a long list, with
    the C encoder built once: ``json.dumps`` builds it on every call, which is most of
    the time of writing a graph of half a million edges one per line.  Where the
    private C encoder is missing or differs, ``JSONEncoder.encode`` is used."""
    encoder = json.JSONEncoder(separators=(", ", ": "))
    make = getattr(json.encoder, "c_make_encoder", None)
    if make is None:
        return encoder.encode
    try:
        fast = make({}, encoder.default, json.encoder.encode_basestring_ascii, None,
                    ": ", ", ", False, False, True)
        probe = {"id": "a\u00e9", "pos": [1, 2.5], "x": None, "y": True}
        if "".join(fast(probe, 0)) != encoder.encode(probe):
            return encoder.encode
    except TypeError:
        return encoder.encode
    return lambda item: "".join(fast(item, 0))


class EncodedItems(list):
    """A list whose items are already JSON text, one item per line: :func:`format_json`
    writes them as they are (a terrain of half a million edges encodes its plain
    numeric rows with one ``%`` template, in half the time of the encoder)."""


def format_json(data: Any) -> str:
    """JSON text with one node or edge per line: readable and diff-friendly when large."""
    return _format(data, 0, _item_encoder()) + "\n"


def _format(value: Any, depth: int, encode: Any) -> str:
    pad = "  " * (depth + 1)
    if isinstance(value, dict) and value:
        items = [f"{pad}{json.dumps(k)}: {_format(v, depth + 1, encode)}"
                 for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + "  " * depth + "}"
    if isinstance(value, EncodedItems) and value:
        return "[\n" + ",\n".join(pad + item for item in value) + "\n" + "  " * depth + "]"
    if isinstance(value, list) and value and any(isinstance(v, dict) for v in value):
        items = [pad + encode(v) for v in value]
        return "[\n" + ",\n".join(items) + "\n" + "  " * depth + "]"
    return json.dumps(value, separators=(", ", ": "))


def write_text_file(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise InputError(f"cannot write file: {error.strerror or error}",
                         source=str(path)) from None

