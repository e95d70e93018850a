"""Strict JSON reading and tidy JSON writing for maneuver's data files.

Duplicate keys and ``NaN``/``Infinity`` are refused (a file that means two things
is an error, not a guess); every failure is an :class:`~maneuver.errors.InputError`
naming the file, the line and the column.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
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


class EncodedItems:
    """The items of a list as JSON texts, one item per line, made on demand: a terrain
    of millions of edges encodes its plain numeric rows with one ``%`` template, a
    chunk of rows at a time (:func:`write_json_file` then never holds the whole text).
    ``lines`` is read once."""

    def __init__(self, lines: Iterable[str], count: int) -> None:
        self._lines = lines
        self._count = count

    def __len__(self) -> int:
        return self._count

    def __iter__(self) -> Iterator[str]:
        return iter(self._lines)


def format_json(data: Any) -> str:
    """JSON text with one node or edge per line: readable and diff-friendly when large."""
    return "".join(_pieces(data, 0, _item_encoder())) + "\n"


def write_json_file(path: Path, data: Any) -> None:
    """:func:`format_json` of ``data`` written to ``path`` as it is made, in blocks
    (a million-cell terrain is 600 MB of text: never held whole)."""
    try:
        with path.open("w", encoding="utf-8") as handle:
            block: list[str] = []
            for piece in _pieces(data, 0, _item_encoder()):
                block.append(piece)
                if len(block) >= WRITE_BLOCK:
                    handle.write("".join(block))
                    block.clear()
            handle.write("".join(block) + "\n")
    except OSError as error:
        raise InputError(f"cannot write file: {error.strerror or error}",
                         source=str(path)) from None


#: Pieces of text joined per write of :func:`write_json_file`.
WRITE_BLOCK = 20_000


def _pieces(value: Any, depth: int, encode: Any) -> Iterator[str]:
    """The text of ``value`` in pieces: objects one key per line, lists of objects
    one item per line, anything else on one line."""
    pad = "  " * (depth + 1)
    close = "\n" + "  " * depth
    if isinstance(value, dict) and value:
        for position, (key, item) in enumerate(value.items()):
            yield ("{\n" if position == 0 else ",\n") + f"{pad}{json.dumps(key)}: "
            yield from _pieces(item, depth + 1, encode)
        yield close + "}"
        return
    lines: Iterable[str] | None = None
    if isinstance(value, EncodedItems) and len(value):
        lines = iter(value)
    elif isinstance(value, list) and value and any(isinstance(v, dict) for v in value):
        lines = map(encode, value)
    if lines is None:
        yield json.dumps(value, separators=(", ", ": "))
        return
    for position, line in enumerate(lines):
        yield ("[\n" if position == 0 else ",\n") + pad + line
    yield close + "]"


def write_text_file(path: Path, text: str) -> None:
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as error:
        raise InputError(f"cannot write file: {error.strerror or error}",
                         source=str(path)) from None

