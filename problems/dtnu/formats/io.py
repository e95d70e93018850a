"""Reading and writing DTNU files (thesis §6.1 model; formats in
:mod:`maneuver.problems.dtnu.formats`).

Format detection by :func:`read_dtnus`, first rule that applies:

1. ``format=`` given (``"json"``, ``"thesis"``, ``"cimatti"``): that format.
2. The name ends in ``.json``: maneuver's JSON.
3. Otherwise by content, whatever the extension (``.txt``, ``.dtnu``, none):
   the first non-blank line starts with ``Set of controllables`` -> the thesis
   benchmark format; the first line that is not blank or a ``#`` comment is two
   non-negative integers ``N M`` -> the Cimatti et al. format; the text starts with
   ``{`` -> JSON.  Anything else is an error that lists the formats.

Every DTNU read is validated (:func:`maneuver.problems.dtnu.instance_checks.validate`);
every error is an :class:`~maneuver.errors.InputError` naming the file, the DTNU
(index or line number) and the field.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from maneuver.errors import InputError
from maneuver.problems.dtnu.formats.cimatti_format import loads_cimatti, looks_like_cimatti_format
from maneuver.problems.dtnu.formats.json_format import dumps_dtnus, loads_dtnus
from maneuver.problems.dtnu.formats.thesis_format import (
    dumps_thesis,
    loads_thesis,
    looks_like_thesis_format,
)
from maneuver.problems.dtnu.model import DTNU

__all__ = ["EXAMPLES", "FORMATS", "detect_format", "read_dtnu", "read_dtnus", "write_dtnus"]

FORMATS = ("json", "thesis", "cimatti")

EXAMPLES = Path(__file__).parent.parent / "examples"
"""Shipped example DTNUs (e.g. ``cimatti-figure-6-2.json``, the DTNU of thesis Figure 6.2)."""


def detect_format(path: str | Path, text: str) -> str:
    """The format of a file by the rules of this module's docstring."""
    if Path(path).suffix.lower() == ".json":
        return "json"
    if looks_like_thesis_format(text):
        return "thesis"
    if looks_like_cimatti_format(text):
        return "cimatti"
    if text.lstrip().startswith("{"):
        return "json"
    raise InputError("unrecognised DTNU file: expected JSON ('.json' or text starting "
                     "with '{'), the thesis format (first line 'Set of controllables = ...') "
                     "or the Cimatti et al. format (first line 'N M')", source=str(path))


def read_dtnus(path: str | Path, format: str | None = None) -> list[DTNU]:
    """Every DTNU in a file, validated, in file order."""
    path = Path(path)
    source = str(path)
    if format is not None and format not in FORMATS:
        raise InputError(f"unknown DTNU format; known: {', '.join(FORMATS)}", source=source,
                         field="format", value=format)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot read the file: {exc.strerror or exc}", source=source) from None
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text: {exc.reason}", source=source) from None
    chosen = format or detect_format(path, text)
    if chosen == "json":
        return loads_dtnus(text, source=source)
    if chosen == "thesis":
        return loads_thesis(text, source=source, stem=path.stem)
    return [loads_cimatti(text, source=source, name=path.stem)]


def read_dtnu(path: str | Path, format: str | None = None) -> DTNU:
    """The one DTNU of a file; an error if it holds none or several."""
    dtnus = read_dtnus(path, format)
    if len(dtnus) != 1:
        raise InputError("expected exactly one DTNU", source=str(path), field="dtnus",
                         value=len(dtnus))
    return dtnus[0]


def write_dtnus(dtnus: DTNU | Sequence[DTNU], path: str | Path, format: str = "json") -> Path:
    """Write ``dtnus`` as maneuver JSON (one DTNU as one object, a sequence as
    ``{"dtnus": [...]}``) or, with ``format="thesis"``, in the thesis' benchmark text.

    Bounds are written exactly (integers, ``"p/q"``, ``"inf"``; the thesis text holds
    decimals only), so :func:`read_dtnus` gives back equal DTNUs (in the thesis
    format, up to the names of timepoints and DTNUs).
    """
    path = Path(path)
    if format not in ("json", "thesis"):
        raise InputError("unknown DTNU format to write; known: json, thesis",
                         source=str(path), field="format", value=format)
    try:
        text = dumps_dtnus(dtnus) if format == "json" else dumps_thesis(dtnus)
    except ValueError as exc:
        raise InputError(str(exc), source=str(path), field="format", value=format) from None
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"cannot write the file: {exc.strerror or exc}",
                         source=str(path)) from None
    return path
