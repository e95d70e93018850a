"""The training set of randomized simulations (thesis §6.2.5), a JSON Lines file that grows.

Line 1 is a header recording the generation parameters (the seed, the generator's
sizes, ``nu``, ``tau``): a run that resumes the file with other parameters is refused,
since the indices already there were drawn from another stream.  Every other line
is one :class:`Example`: the DTNU of one index (its JSON text, written and read back
by :mod:`~maneuver.problems.dtnu.formats.json_format`), the labels of the children of
its root d-OR node and how each was decided.

Lines are appended as simulations finish, each flushed and synced to disk, so a
crash loses at most the jobs in flight and at most tears the last line: the reader
drops a torn last line (no final line break, or not valid JSON) and says so on
stderr, as the benchmarks' CSV reader does (:func:`maneuver.batch.read_rows`); a
malformed earlier line, or an index given twice, is an
:class:`~maneuver.errors.InputError` naming the file, the line and the field.
"""

from __future__ import annotations

import json
import math
import os
import random
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from maneuver.errors import InputError
from maneuver.json_data import no_duplicate_keys
from maneuver.problems.dtnu.formats.json_format import dumps_dtnus, loads_dtnus
from maneuver.problems.dtnu.model import DTNU

__all__ = ["OUTCOMES", "ChildOutcome", "Dataset", "DatasetWriter", "Example",
           "open_for_append", "read_dataset"]

FORMAT = "maneuver-dtnu-simulations"
VERSION = 1
#: How a child of the root d-OR node was settled: a strategy found, a complete
#: exploration without one, or every exploration out of time (labelled 0, §6.2.5).
OUTCOMES = ("proved_true", "proved_false", "timed_out")
WAIT = "wait"  # the ``action`` of the WAIT child in :class:`ChildOutcome`

_EXAMPLE_KEYS = {"index", "seed", "dtnu", "labels", "wait_label", "outcomes", "nu", "tau",
                 "seconds"}
_OUTCOME_KEYS = {"action", "outcome", "explorations", "nodes", "seconds", "strategy_nodes",
                 "validated"}


@dataclass(frozen=True)
class ChildOutcome:
    """One child ``psi_i`` of the root d-OR node: ``action`` is the controllable it
    schedules now, or ``"wait"``; ``explorations`` run (at most ``nu``), search
    ``nodes`` and ``seconds`` over all of them; for ``proved_true``, the size of the
    strategy found and whether the independent validator accepted it (``None``: not
    validated)."""

    action: str
    outcome: str
    explorations: int
    nodes: int
    seconds: float
    strategy_nodes: int | None = None
    validated: bool | None = None

    @property
    def label(self) -> int:
        """1 for a proven R-TDC child, else 0 (timed out counts as 0, thesis §6.2.5)."""
        return int(self.outcome == "proved_true")

    def to_json(self) -> dict[str, Any]:
        return {"action": self.action, "outcome": self.outcome,
                "explorations": self.explorations, "nodes": self.nodes,
                "seconds": self.seconds, "strategy_nodes": self.strategy_nodes,
                "validated": self.validated}


@dataclass(frozen=True)
class Example:
    """One training example: a DTNU and the labels of its root d-OR node's children.

    ``labels`` maps each controllable whose child was explored to 1 or 0;
    ``wait_label`` is the WAIT child's label (``None``: the node had no WAIT child).
    A DTNU whose root is already a leaf (no d-OR node) has no labels at all.
    """

    index: int
    seed: int
    dtnu: DTNU
    labels: dict[str, int]
    wait_label: int | None
    outcomes: tuple[ChildOutcome, ...]
    nu: int
    tau: float
    seconds: float

    def to_json(self) -> dict[str, Any]:
        return {"index": self.index, "seed": self.seed, "dtnu": dumps_dtnus(self.dtnu),
                "labels": dict(self.labels), "wait_label": self.wait_label,
                "outcomes": [o.to_json() for o in self.outcomes], "nu": self.nu,
                "tau": self.tau, "seconds": self.seconds}


@dataclass
class Dataset:
    """What a dataset file holds: its header's ``parameters`` and the examples, in
    file order (``torn``: a torn last line was dropped)."""

    parameters: dict[str, Any]
    examples: list[Example] = field(default_factory=list)
    torn: bool = False

    def indices(self) -> set[int]:
        return {example.index for example in self.examples}

    def split(self, train_fraction: float = 0.8, seed: int = 0) -> tuple[Dataset, Dataset]:
        """A random ``train_fraction`` / rest split (thesis: 25k / 5k of 30k, §6.2.6),
        the same for the same seed and examples whatever their order in the file."""
        if not 0.0 < train_fraction < 1.0:
            raise ValueError(f"train_fraction must lie in (0, 1), got {train_fraction!r}")
        ordered = sorted(self.examples, key=lambda example: example.index)
        random.Random(seed).shuffle(ordered)
        cut = round(train_fraction * len(ordered))
        return (Dataset(dict(self.parameters), ordered[:cut]),
                Dataset(dict(self.parameters), ordered[cut:]))


# -- reading -------------------------------------------------------------------------


class _Line:
    """Checks of one line's fields, each failure naming the file, line and field."""

    def __init__(self, source: str, number: int) -> None:
        self.source, self.lineno = source, number

    def fail(self, message: str, field_name: str | None = None, value: object = None) -> None:
        raise InputError(message, source=f"{self.source} line {self.lineno}",
                         field=field_name, value=value)

    def keys(self, data: object, allowed: set[str], where: str) -> dict[str, Any]:
        if not isinstance(data, dict):
            self.fail(f"{where} must be a JSON object", where)
        assert isinstance(data, dict)
        missing = sorted(allowed - set(data))
        unknown = sorted(set(data) - allowed)
        if missing:
            self.fail("missing field", f"{where}.{missing[0]}" if where else missing[0])
        if unknown:
            self.fail("unknown field", f"{where}.{unknown[0]}" if where else unknown[0])
        return data

    def integer(self, value: object, name: str, low: int = 0) -> int:
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            self.fail(f"expected an integer >= {low}", name, value)
        assert isinstance(value, int)
        return value

    def number(self, value: object, name: str) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value) or value < 0:
            self.fail("expected a finite number >= 0", name, value)
        assert isinstance(value, int | float)
        return float(value)

    def label(self, value: object, name: str) -> int:
        if value not in (0, 1) or isinstance(value, bool):
            self.fail("expected the label 0 or 1", name, value)
        assert isinstance(value, int)
        return value


def _outcome(line: _Line, data: object, position: int) -> ChildOutcome:
    where = f"outcomes[{position}]"
    item = line.keys(data, _OUTCOME_KEYS, where)
    if not isinstance(item["action"], str):
        line.fail("expected a timepoint name or 'wait'", f"{where}.action", item["action"])
    if item["outcome"] not in OUTCOMES:
        line.fail(f"expected one of {', '.join(OUTCOMES)}", f"{where}.outcome",
                  item["outcome"])
    strategy_nodes = item["strategy_nodes"]
    if strategy_nodes is not None:
        line.integer(strategy_nodes, f"{where}.strategy_nodes", 1)
    if item["validated"] not in (None, True, False):
        line.fail("expected true, false or null", f"{where}.validated", item["validated"])
    return ChildOutcome(item["action"], item["outcome"],
                        line.integer(item["explorations"], f"{where}.explorations"),
                        line.integer(item["nodes"], f"{where}.nodes"),
                        line.number(item["seconds"], f"{where}.seconds"),
                        strategy_nodes, item["validated"])


def _example(line: _Line, data: object) -> Example:
    item = line.keys(data, _EXAMPLE_KEYS, "")
    if not isinstance(item["dtnu"], str):
        line.fail("expected the DTNU's JSON text", "dtnu")
    dtnus = loads_dtnus(item["dtnu"], source=f"{line.source} line {line.lineno}, field 'dtnu'")
    if len(dtnus) != 1:
        line.fail(f"expected one DTNU, found {len(dtnus)}", "dtnu")
    dtnu = dtnus[0]
    labels = item["labels"]
    if not isinstance(labels, dict):
        line.fail("expected an object {timepoint: 0 or 1}", "labels")
    for name, value in labels.items():
        if name not in dtnu.controllables:
            line.fail("not a controllable timepoint of the DTNU", "labels", name)
        line.label(value, f"labels.{name}")
    wait_label = item["wait_label"]
    if wait_label is not None:
        line.label(wait_label, "wait_label")
    if not isinstance(item["outcomes"], list):
        line.fail("expected a list", "outcomes")
    outcomes = tuple(_outcome(line, o, k) for k, o in enumerate(item["outcomes"]))
    expected = {o.action: o.label for o in outcomes if o.action != WAIT}
    waits = [o.label for o in outcomes if o.action == WAIT]
    if expected != labels or len(waits) > 1 or (waits[0] if waits else None) != wait_label:
        line.fail("labels and wait_label disagree with the outcomes", "labels")
    return Example(line.integer(item["index"], "index"), line.integer(item["seed"], "seed"),
                   dtnu, dict(labels), wait_label, outcomes,
                   line.integer(item["nu"], "nu", 1), line.number(item["tau"], "tau"),
                   line.number(item["seconds"], "seconds"))


def _header(line: _Line, data: object) -> dict[str, Any]:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        line.fail(f"not a dataset of randomized simulations (its first line must be the "
                  f"header of format {FORMAT!r})", "format")
    assert isinstance(data, dict)
    if data.get("version") != VERSION:
        line.fail(f"unsupported version (this reader knows {VERSION})", "version",
                  data.get("version"))
    parameters = data.get("parameters")
    if not isinstance(parameters, dict):
        line.fail("expected an object", "parameters")
    assert isinstance(parameters, dict)
    return parameters


def _split_lines(text: str) -> tuple[list[str], bool]:
    """Complete lines, and whether a torn tail (no final line break) was dropped."""
    lines = text.split("\n")
    tail = lines.pop()  # "" when the text ends with a line break
    return lines, bool(tail)


def _parse(text: str) -> object:
    try:
        return json.loads(text, object_pairs_hook=no_duplicate_keys)
    except (ValueError, RecursionError):
        return _INVALID


_INVALID: Any = object()


def _read(path: Path) -> tuple[Dataset, int]:
    """The dataset and the byte length of its intact part (what a resume keeps)."""
    source = str(path)
    if path.is_dir():
        raise InputError("expected a dataset file, found a folder", source=source)
    data = path.read_bytes()
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        # a crash can cut a multi-byte character, but only in the last line
        cut = data.rfind(b"\n") + 1
        try:
            text = data[:cut].decode("utf-8") + "\x00"
        except UnicodeDecodeError as error:
            raise InputError(f"not UTF-8 text ({error.reason} at byte {error.start})",
                             source=source) from None
    lines, torn = _split_lines(text)
    if torn and not lines:
        print(f"maneuver: warning: dropped the torn header of {path}", file=sys.stderr)
        return Dataset({}, [], torn=True), 0
    if not lines:
        raise InputError("empty dataset file (no header line)", source=source)
    parsed = [_parse(line) for line in lines]
    if len(parsed) > 1 and parsed[-1] is _INVALID:  # a torn last line that had its "\n"
        parsed.pop()
        lines.pop()
        torn = True
    if parsed[0] is _INVALID:
        raise InputError("not valid JSON (expected the header)", source=f"{source} line 1")
    parameters = _header(_Line(source, 1), parsed[0])
    examples: list[Example] = []
    seen: dict[int, int] = {}
    for number, item in enumerate(parsed[1:], start=2):
        line = _Line(source, number)
        if item is _INVALID:
            line.fail("not valid JSON")
        example = _example(line, item)
        if example.index in seen:
            line.fail(f"index {example.index} already on line {seen[example.index]}",
                      "index", example.index)
        seen[example.index] = number
        examples.append(example)
    if torn:
        print(f"maneuver: warning: dropped a torn last line of {path}", file=sys.stderr)
    intact = sum(len(line.encode("utf-8")) + 1 for line in lines)
    return Dataset(parameters, examples, torn=torn), intact


def read_dataset(path: str | Path) -> Dataset:
    """Every example of a dataset file, each line verified (see the module docstring)."""
    path = Path(path)
    if not path.exists():
        raise InputError("no such dataset file", source=str(path))
    return _read(path)[0]


# -- writing -------------------------------------------------------------------------


def _describe(parameters: Mapping[str, Any]) -> str:
    return ", ".join(f"{key}={json.dumps(value, sort_keys=True)}"
                     for key, value in sorted(parameters.items()))


class DatasetWriter:
    """Appends examples, each line flushed and synced to disk (:meth:`append`)."""

    def __init__(self, handle: TextIO) -> None:
        self.handle = handle

    def append(self, examples: Iterable[Example]) -> None:
        for example in examples:
            self.handle.write(json.dumps(example.to_json(), separators=(",", ":")) + "\n")
        self.handle.flush()
        os.fsync(self.handle.fileno())

    def close(self) -> None:
        self.handle.close()

    def __enter__(self) -> DatasetWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def open_for_append(path: str | Path, parameters: Mapping[str, Any]) -> tuple[Dataset,
                                                                              DatasetWriter]:
    """The examples already in ``path`` and a writer that appends after them.

    A new (or empty) file gets the header of ``parameters``; an existing one must have
    been generated with the same parameters (else an :class:`InputError` in one line
    naming both); a torn last line is cut off before anything is appended.
    """
    path = Path(path)
    params = json.loads(json.dumps(dict(parameters)))  # as the file will hold them
    existing = Dataset(params)
    intact = 0
    if path.exists() and path.stat().st_size:
        existing, intact = _read(path)
    if intact and existing.parameters != params:
        raise InputError(f"generated with {_describe(existing.parameters)}, not "
                         f"{_describe(params)}: resume with the same parameters or choose "
                         "another output file", source=str(path), field="parameters")
    handle = path.open("r+" if path.exists() else "w", encoding="utf-8")
    handle.truncate(intact)
    handle.seek(intact)
    if not intact:
        handle.write(json.dumps({"format": FORMAT, "version": VERSION, "parameters": params},
                                sort_keys=True) + "\n")
        handle.flush()
        os.fsync(handle.fileno())
        existing = Dataset(params)
    return existing, DatasetWriter(handle)
