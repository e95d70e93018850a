"""The training examples every itinerary data generator fills (thesis §3.2.3, §3.3.3, §4.2.1).

One example is a (sub)instance ``(current, dest, R)`` of a mission on one graph with
what an optimal walk does from there: the next mandatory node it first visits
(§3.3.2, the label of the next-mandatory head), the node right after ``current``
(§3.2, the first-node head) and the optimal cost (§4.2, the value head).  The solver
teacher (:mod:`.teacher`), the backwards A* (:mod:`.backwards_astar`) and value
iteration (:mod:`.value_iteration`) all produce an :class:`ExampleSet`, so training
reads one format whatever made the data.

``group`` names the root instance an example comes from: Lemma 1 splits one optimal
walk into many sub-instances that share most of their features, so
:meth:`ExampleSet.split` keeps a group on one side; a validation set holding the
siblings of training examples would overstate accuracy.  Backwards A* examples
come from one search tree per termination state and get a group each (their
states are distinct instances).

Files are ``.npz`` written atomically and read with ``allow_pickle=False``; every
array is checked on load (names, dtypes, shapes, index ranges, the graph
fingerprint), and a bad file is an :class:`~maneuver.errors.InputError` naming the
file and the field.
"""

from __future__ import annotations

import math
import os
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maneuver.errors import InputError
from maneuver.plugins.learning.atomic import write_atomically

__all__ = ["FORMAT_VERSION", "SOURCES", "ExampleSet", "write_npz_atomically"]

FORMAT_VERSION = 1

#: The generators that make examples (``concat`` of several gives ``"mixed"``).
SOURCES = ("teacher", "backwards_astar", "value_iteration", "mixed")

#: Per-example arrays and their dtypes, in file order.
_ARRAYS: dict[str, type] = {
    "current": np.int32,
    "dest": np.int32,
    "mandatory": np.bool_,
    "next_mandatory": np.int32,
    "first_step": np.int32,
    "value": np.float64,
    "group": np.int64,
}
_SCALARS = ("format_version", "graph_fingerprint", "n", "source")
#: Keys of caller data stored beside the examples (:meth:`ExampleSet.save` ``extra``).
EXTRA_PREFIX = "extra_"


def write_npz_atomically(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Write ``arrays`` as a compressed ``.npz`` at ``path`` in one rename.

    A reader (or a resumed run) never sees a half-written file: an interruption
    leaves at most a temporary file beside it, which is removed when it can be.
    """
    write_atomically(path, lambda stream: np.savez_compressed(stream, **arrays))


@dataclass(frozen=True, eq=False)
class ExampleSet:
    """``N`` training examples on one graph of ``n`` nodes (see the module docstring).

    - ``current``, ``dest`` (int32, ``N``): the (sub)instance's start and destination.
    - ``mandatory`` (bool, ``N x n``): the mandatory nodes still to visit; never
      ``current`` nor ``dest`` (those count as visited, as in
      :attr:`~maneuver.problems.itinerary.model.Mission.required_indices`).
    - ``next_mandatory`` (int32): the node of ``mandatory`` an optimal walk reaches
      first; ``-1`` exactly when none remain.
    - ``first_step`` (int32): the node right after ``current`` on that walk; ``-1``
      when the walk is empty (``current == dest`` and nothing remains).
    - ``value`` (float64): the optimal cost of the (sub)instance.
    - ``group`` (int64): the root instance (``None`` at construction: one group per
      example).
    """

    current: np.ndarray
    dest: np.ndarray
    mandatory: np.ndarray
    next_mandatory: np.ndarray
    first_step: np.ndarray
    value: np.ndarray
    graph_fingerprint: str
    n: int
    source: str
    group: np.ndarray | None = None

    def __post_init__(self) -> None:
        if isinstance(self.n, bool) or not isinstance(self.n, int | np.integer) or self.n < 1:
            raise ValueError(f"n must be a positive integer, got {self.n!r}")
        object.__setattr__(self, "n", int(self.n))
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {self.source!r}")
        if not isinstance(self.graph_fingerprint, str):
            raise ValueError("graph_fingerprint must be a string")
        size = int(np.asarray(self.current).shape[0]) if np.ndim(self.current) else -1
        if self.group is None:
            object.__setattr__(self, "group", np.arange(max(size, 0), dtype=np.int64))
        for name, dtype in _ARRAYS.items():
            array = np.asarray(getattr(self, name))
            if array.dtype != dtype:
                if name == "mandatory" and array.dtype != np.bool_:
                    raise ValueError("mandatory must be a boolean array")
                if np.issubdtype(dtype, np.integer) and not (
                        np.issubdtype(array.dtype, np.integer) or array.size == 0):
                    raise ValueError(f"{name} must hold integers, not {array.dtype}")
                array = array.astype(dtype)
            array = np.ascontiguousarray(array)
            array.setflags(write=False)
            object.__setattr__(self, name, array)
        problem = _problem(self.arrays(), self.n)
        if problem is not None:
            field, message = problem
            raise ValueError(f"{field}: {message}")

    # -- basics ---------------------------------------------------------------------

    def __len__(self) -> int:
        return int(self.current.shape[0])

    def __repr__(self) -> str:
        return (f"ExampleSet({self.source}, {len(self)} examples, n={self.n}, "
                f"graph={self.graph_fingerprint[:12]})")

    def arrays(self) -> dict[str, np.ndarray]:
        """The per-example arrays by name (read-only views)."""
        return {name: getattr(self, name) for name in _ARRAYS}

    def subset(self, index: np.ndarray | Sequence[int]) -> ExampleSet:
        """The examples at ``index`` (an integer or boolean array), groups kept."""
        index = np.asarray(index)
        return ExampleSet(**{name: array[index] for name, array in self.arrays().items()},
                          graph_fingerprint=self.graph_fingerprint, n=self.n,
                          source=self.source)

    @classmethod
    def empty(cls, n: int, graph_fingerprint: str, source: str) -> ExampleSet:
        """No examples (what a generator returns before it found any)."""
        return cls(np.empty(0, np.int32), np.empty(0, np.int32), np.zeros((0, n), bool),
                   np.empty(0, np.int32), np.empty(0, np.int32), np.empty(0, np.float64),
                   graph_fingerprint, n, source, np.empty(0, np.int64))

    @staticmethod
    def concat(sets: Sequence[ExampleSet]) -> ExampleSet:
        """All examples of ``sets`` in order; groups renumbered so none is shared.

        The sets must be on the same graph (same ``n`` and fingerprint); a mix of
        sources gives ``source="mixed"``.
        """
        sets = list(sets)
        if not sets:
            raise ValueError("concat needs at least one ExampleSet")
        first = sets[0]
        for other in sets[1:]:
            if other.n != first.n or other.graph_fingerprint != first.graph_fingerprint:
                raise ValueError("cannot concatenate examples of different graphs "
                                 f"({first!r} and {other!r})")
        sources = {s.source for s in sets}
        groups, offset = [], 0
        for piece in sets:
            if len(piece):
                _, dense = np.unique(piece.group, return_inverse=True)
                groups.append(dense.astype(np.int64) + offset)
                offset += int(dense.max()) + 1
            else:
                groups.append(np.empty(0, np.int64))
        merged = {name: np.concatenate([getattr(s, name) for s in sets])
                  for name in _ARRAYS if name != "group"}
        return ExampleSet(**merged, group=np.concatenate(groups),
                          graph_fingerprint=first.graph_fingerprint, n=first.n,
                          source=sources.pop() if len(sources) == 1 else "mixed")

    def split(self, train_fraction: float = 0.8, seed: int = 0) -> tuple[ExampleSet, ExampleSet]:
        """``(train, validation)``: whole groups (root instances) on each side (§3.2.3.3).

        Groups are shuffled with ``seed`` and taken into the training side until it
        holds ``train_fraction`` of the examples, so the sides are about 80/20 of the
        examples (exactly, when every group has one example) and the sub-instances
        of one root instance never land on both sides.  With two groups or more,
        each side gets at least one.
        """
        if not 0 < train_fraction < 1:
            raise ValueError(f"train_fraction must be in (0, 1), got {train_fraction!r}")
        unique, inverse, counts = np.unique(self.group, return_inverse=True,
                                            return_counts=True)
        order = np.random.default_rng(seed).permutation(unique.size)
        cumulative = np.cumsum(counts[order])
        target = train_fraction * len(self)
        taken = int(np.searchsorted(cumulative, target - 1e-9) + 1) if len(self) else 0
        if unique.size >= 2:
            taken = min(max(taken, 1), unique.size - 1)
        in_train = np.zeros(unique.size, dtype=bool)
        in_train[order[:taken]] = True
        mask = in_train[inverse]
        return self.subset(np.flatnonzero(mask)), self.subset(np.flatnonzero(~mask))

    # -- files ----------------------------------------------------------------------

    def save(self, path: str | os.PathLike[str], *,
             extra: Mapping[str, np.ndarray] | None = None) -> Path:
        """Write the examples (and caller arrays ``extra``) as ``.npz``, atomically.

        ``extra`` values are stored under ``extra_<name>``; they must be plain
        (non-object) arrays, e.g. the counters of a teacher shard.
        """
        path = Path(path)
        data: dict[str, np.ndarray] = dict(self.arrays())
        data["format_version"] = np.array(FORMAT_VERSION, dtype=np.int64)
        data["graph_fingerprint"] = np.array(self.graph_fingerprint)
        data["n"] = np.array(self.n, dtype=np.int64)
        data["source"] = np.array(self.source)
        for name, value in (extra or {}).items():
            array = np.asarray(value)
            if array.dtype == object:
                raise ValueError(f"extra array {name!r} has dtype object; it would need pickle")
            data[EXTRA_PREFIX + name] = array
        write_npz_atomically(path, data)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike[str], *,
             expected_fingerprint: str | None = None) -> ExampleSet:
        """Read and verify a file written by :meth:`save` (see :meth:`load_with_extra`)."""
        return cls.load_with_extra(path, expected_fingerprint=expected_fingerprint)[0]

    @classmethod
    def load_with_extra(cls, path: str | os.PathLike[str], *,
                        expected_fingerprint: str | None = None,
                        ) -> tuple[ExampleSet, dict[str, np.ndarray]]:
        """``(examples, extra arrays)`` from ``path``; an ``InputError`` naming the file
        and the field for anything off (missing or unknown array, dtype, shape, an
        index out of range, another graph than ``expected_fingerprint``)."""
        source = str(path)
        try:
            with np.load(path, allow_pickle=False) as archive:
                data = {key: archive[key] for key in archive.files}
        except FileNotFoundError:
            raise InputError("no such example file", source=source) from None
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            raise InputError(f"not a readable .npz example file ({exc})",
                             source=source) from None
        for key in (*_ARRAYS, *_SCALARS):
            if key not in data:
                raise InputError("missing array", source=source, field=key)
        unknown = sorted(k for k in data if k not in _ARRAYS and k not in _SCALARS
                         and not k.startswith(EXTRA_PREFIX))
        if unknown:
            raise InputError("unknown array", source=source, field=unknown[0])
        version = _scalar(data, "format_version", np.integer, source)
        if int(version) != FORMAT_VERSION:
            raise InputError(f"format version {int(version)} is not {FORMAT_VERSION}",
                             source=source, field="format_version")
        n = int(_scalar(data, "n", np.integer, source))
        fingerprint = str(_scalar(data, "graph_fingerprint", np.str_, source))
        kind = str(_scalar(data, "source", np.str_, source))
        if n < 1:
            raise InputError("must be >= 1", source=source, field="n", value=n)
        if kind not in SOURCES:
            raise InputError(f"unknown source; known: {', '.join(SOURCES)}", source=source,
                             field="source", value=kind)
        if expected_fingerprint is not None and fingerprint != expected_fingerprint:
            raise InputError(
                f"the examples were made on another graph ({fingerprint[:12]}, this graph "
                f"is {expected_fingerprint[:12]})", source=source, field="graph_fingerprint")
        for key, dtype in _ARRAYS.items():
            if data[key].dtype != dtype:
                raise InputError(f"dtype {data[key].dtype} is not {np.dtype(dtype)}",
                                 source=source, field=key)
        problem = _problem(data, n)
        if problem is not None:
            raise InputError(problem[1], source=source, field=problem[0])
        examples = cls(**{key: data[key] for key in _ARRAYS}, graph_fingerprint=fingerprint,
                       n=n, source=kind)
        extra = {key[len(EXTRA_PREFIX):]: value for key, value in data.items()
                 if key.startswith(EXTRA_PREFIX)}
        return examples, extra


def _scalar(data: Mapping[str, np.ndarray], key: str, kind: type, source: str) -> object:
    value = data[key]
    if value.shape != () or not np.issubdtype(value.dtype, kind):
        raise InputError(f"expected one {kind.__name__} value", source=source, field=key)
    return value[()]


def _problem(data: Mapping[str, np.ndarray], n: int) -> tuple[str, str] | None:
    """``(field, message)`` of the first inconsistency of the arrays, else ``None``."""
    size = data["current"].shape[0] if data["current"].ndim == 1 else -1
    if size < 0:
        return "current", "must be one-dimensional"
    for key in _ARRAYS:
        expected = (size, n) if key == "mandatory" else (size,)
        if data[key].shape != expected:
            return key, f"shape {data[key].shape} is not {expected}"
    for key in ("current", "dest"):
        if size and (data[key].min() < 0 or data[key].max() >= n):
            return key, f"node index out of range 0..{n - 1}"
    for key in ("next_mandatory", "first_step"):
        if size and (data[key].min() < -1 or data[key].max() >= n):
            return key, f"node index out of range -1..{n - 1}"
    if not size:
        return None
    rows = np.arange(size)
    mandatory = data["mandatory"]
    if mandatory[rows, data["current"]].any() or mandatory[rows, data["dest"]].any():
        return "mandatory", "holds the example's current or dest node (those count as visited)"
    left = mandatory.any(axis=1)
    nxt = data["next_mandatory"]
    if ((nxt >= 0) != left).any():
        return "next_mandatory", "must be -1 exactly when no mandatory node remains"
    if left.any() and not mandatory[rows[left], nxt[left]].all():
        return "next_mandatory", "is not one of the remaining mandatory nodes"
    value = data["value"]
    if not np.isfinite(value).all() or (value < 0).any():
        return "value", "must be finite and >= 0"
    empty_walk = (data["current"] == data["dest"]) & ~left
    if ((data["first_step"] < 0) != empty_walk).any():
        return "first_step", "must be -1 exactly when current == dest and nothing remains"
    if not math.isfinite(float(value.sum())):
        return "value", "sum overflows"
    return None
