"""Checkpoint files: weights plus the metadata that says what they are for.

A checkpoint is a torch file holding one plain dict::

    {"format": "maneuver-checkpoint", "format_version": 1,
     "metadata": {"architecture": ..., "problem": ..., "hyperparameters": {...},
                  "graph_fingerprint": ... or None, "training": {...}, "created": ...},
     "state_dict": {name: tensor, ...}}

Why this shape: a checkpoint is read with ``torch.load(weights_only=True)``, which
unpickles tensors and plain data only, never arbitrary objects, so a checkpoint
from elsewhere cannot run code when it is opened.  The network is therefore not
pickled: it is rebuilt from ``metadata.hyperparameters`` by the plugin that knows
the architecture, and the weights are loaded into it
(:func:`maneuver.plugins.learning.models.model_factory`).  The metadata lets a
mismatch be refused with a message (another architecture, another problem,
another graph, another format version) instead of failing deep inside a search,
or worse, guiding it with weights meant for something else.
"""

from __future__ import annotations

import dataclasses
import io
import os
import pickle
import re
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from importlib.resources.abc import Traversable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from maneuver.errors import ModelError
from maneuver.plugins.learning.atomic import write_atomically
from maneuver.plugins.learning.devices import resolve_device
from maneuver.plugins.learning.locations import resolve_checkpoint

if TYPE_CHECKING:
    import torch

FORMAT = "maneuver-checkpoint"
FORMAT_VERSION = 1

_PLAIN_SCALARS = (str, int, float, bool, type(None))


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _plain_problem(value: Any) -> str | None:
    """Why ``value`` is not plain data (``None`` when it is): only plain data loads back."""
    if isinstance(value, _PLAIN_SCALARS):
        return None
    if isinstance(value, list | tuple):
        for item in value:
            problem = _plain_problem(item)
            if problem:
                return problem
        return None
    if isinstance(value, dict):
        for key, item in value.items():
            if not isinstance(key, str):
                return f"key {key!r} is not a string"
            problem = _plain_problem(item)
            if problem:
                return problem
        return None
    return f"{type(value).__name__} is not plain data (str, int, float, bool, None, " \
           "lists, tuples, dicts with string keys)"


def training_summary(*, instances: int, seconds: float, seed: int | None = None,
                     epochs: int | None = None, steps: int | None = None,
                     **extra: Any) -> dict[str, Any]:
    """The ``training`` metadata of a checkpoint, stamped with the maneuver version."""
    from maneuver import __version__

    summary: dict[str, Any] = {"instances": instances, "seconds": seconds, "seed": seed}
    if epochs is not None:
        summary["epochs"] = epochs
    if steps is not None:
        summary["steps"] = steps
    summary.update(extra)
    summary["maneuver_version"] = __version__
    return summary


@dataclass(frozen=True)
class CheckpointMetadata:
    """What a checkpoint's weights are for.

    - ``architecture``: the network family (``"gcn"``, ``"mpnn"``...); a loader for
      another architecture refuses the file.
    - ``problem``: the problem the network was trained on (``"itinerary"``).
    - ``hyperparameters``: plain values the architecture needs to rebuild the
      network (``build_module(**hyperparameters)``): layer sizes, depth...
    - ``graph_fingerprint``: set when the model was trained for one known terrain
      (the graph's fingerprint); ``None`` for a model that serves any graph.
    - ``training``: a summary of the training run (instances, epochs or steps,
      seconds, seed, maneuver version: see :func:`training_summary`).
    - ``created``: when the checkpoint was written (ISO 8601, UTC).
    """

    architecture: str
    problem: str
    hyperparameters: dict[str, Any] = field(default_factory=dict)
    graph_fingerprint: str | None = None
    training: dict[str, Any] = field(default_factory=dict)
    created: str = field(default_factory=_now)

    def __post_init__(self) -> None:
        _check_metadata(dataclasses.asdict(self), source=None)

    def to_dict(self) -> dict[str, Any]:
        """Plain data, as stored in the file."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Any, *, source: str | None = None) -> CheckpointMetadata:
        """Metadata read from a file; a ModelError names ``source`` and the bad field."""
        if not isinstance(data, dict):
            raise ModelError("expected a table of metadata", source=source, field="metadata",
                             value=type(data).__name__)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(str(key) for key in data if key not in known)
        if unknown:
            raise ModelError(f"unknown metadata keys {unknown}; format version "
                             f"{FORMAT_VERSION} knows {sorted(known)}", source=source,
                             field="metadata")
        missing = sorted(f.name for f in dataclasses.fields(cls) if f.name not in data)
        if missing:
            raise ModelError(f"missing metadata keys {missing}", source=source,
                             field="metadata")
        _check_metadata(data, source=source)
        return cls(**data)


def _check_metadata(values: Mapping[str, Any], *, source: str | None) -> None:
    """The type rules of every metadata field (one place for construction and reading)."""
    for name in ("architecture", "problem", "created"):
        value = values[name]
        if not isinstance(value, str) or not value:
            raise ModelError("expected a non-empty string", source=source,
                             field=f"metadata.{name}", value=value)
    fingerprint = values["graph_fingerprint"]
    if fingerprint is not None and (not isinstance(fingerprint, str) or not fingerprint):
        raise ModelError("expected a non-empty string or None", source=source,
                         field="metadata.graph_fingerprint", value=fingerprint)
    for name in ("hyperparameters", "training"):
        value = values[name]
        if not isinstance(value, dict):
            raise ModelError("expected a table", source=source, field=f"metadata.{name}",
                             value=type(value).__name__)
        problem = _plain_problem(value)
        if problem:
            raise ModelError(problem, source=source, field=f"metadata.{name}")


def save_checkpoint(path: str | os.PathLike[str], module_or_state_dict: Any,
                    metadata: CheckpointMetadata) -> Path:
    """Write a checkpoint atomically (a temporary file, then ``os.replace``).

    ``module_or_state_dict``: a ``torch.nn.Module`` (its ``state_dict()`` is saved)
    or a mapping of names to tensors.  A reader never sees a half-written file, and
    an interrupted save leaves the previous checkpoint in place.  Returns the path.
    """
    import torch

    if not isinstance(metadata, CheckpointMetadata):
        raise TypeError(f"metadata must be a CheckpointMetadata, not {type(metadata).__name__}")
    state_dict = getattr(module_or_state_dict, "state_dict", None)
    state = state_dict() if callable(state_dict) else module_or_state_dict
    if not isinstance(state, Mapping):
        raise TypeError("expected a torch.nn.Module or a mapping of names to tensors, "
                        f"not {type(state).__name__}")
    for key, value in state.items():
        if not isinstance(key, str):
            raise TypeError(f"state_dict key {key!r} is not a string")
        if not isinstance(value, torch.Tensor) and _plain_problem(value):
            raise TypeError(f"state_dict[{key!r}]: {_plain_problem(value)}")
    payload = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "metadata": metadata.to_dict(),
        # a module's OrderedDict is kept as is: its ``_metadata`` (per-layer versions)
        # is what load_state_dict reads back
        "state_dict": state if isinstance(state, dict) else dict(state),
    }
    return write_atomically(path, lambda stream: torch.save(payload, stream))


def load_checkpoint(location: str | os.PathLike[str] | Traversable, *, architecture: str,
                    problem: str, device: str = "cpu",
                    ) -> tuple[dict[str, torch.Tensor], CheckpointMetadata]:
    """Read a checkpoint for ``architecture`` on ``problem``, its tensors on ``device``.

    ``location`` is a path or ``package:<pkg>/<file>`` (see
    :func:`~maneuver.plugins.learning.locations.resolve_checkpoint`).  Refused with a
    :class:`~maneuver.errors.ModelError` naming the file and the field: a missing or
    unreadable file, a file that is not a maneuver checkpoint (including one holding
    objects that ``weights_only`` loading refuses), an unsupported format version,
    another architecture, another problem, a device this torch cannot reach.
    """
    source = str(location)
    resource = (resolve_checkpoint(location) if isinstance(location, str | os.PathLike)
                else location)
    target = resolve_device(device, source=source)
    payload = _read(resource, target, source)
    state_dict, metadata = _unpack(payload, source)
    if metadata.architecture != architecture:
        raise ModelError(f"checkpoint is for architecture {metadata.architecture!r}, "
                         f"expected {architecture!r}", source=source,
                         field="metadata.architecture")
    if metadata.problem != problem:
        raise ModelError(f"checkpoint was trained for problem {metadata.problem!r}, "
                         f"expected {problem!r}", source=source, field="metadata.problem")
    return state_dict, metadata


def _read(resource: Path | Traversable, device: torch.device, source: str) -> Any:
    """``torch.load(weights_only=True)`` of the file, every failure a ModelError."""
    import torch

    try:
        # torch warns (two lines on stderr) about a plain pickle's protocol before it
        # refuses the file; the refusal below is the one line the user gets
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            if isinstance(resource, Path):
                return torch.load(resource, map_location=device, weights_only=True)
            with resource.open("rb") as stream:
                data = io.BytesIO(stream.read())
            return torch.load(data, map_location=device, weights_only=True)
    except pickle.UnpicklingError as exc:
        text = str(exc)
        pickled = re.search(r"GLOBAL (\S+)", text)
        if pickled:
            raise ModelError(f"not a maneuver checkpoint: the file holds a pickled object "
                             f"({pickled.group(1)}), and checkpoints are only read with "
                             "torch.load(weights_only=True), tensors and plain data",
                             source=source) from None
        reason = re.search(r"WeightsUnpickler error:\s*(.+?)(?:\n\n|$)", text, re.DOTALL)
        raise ModelError(f"not a readable torch file "
                         f"({_one_line(reason.group(1) if reason else text)})",
                         source=source) from None
    except OSError as exc:
        raise ModelError(f"cannot read the checkpoint ({exc.strerror or exc})",
                         source=source) from None
    except Exception as exc:  # torch raises KeyError, EOFError, RuntimeError... on garbage
        raise ModelError(f"not a readable torch file ({type(exc).__name__}: "
                         f"{_one_line(exc)})", source=source) from None


def _unpack(payload: Any, source: str) -> tuple[dict[str, Any], CheckpointMetadata]:
    """Check the outer dict (format, version first: a newer file may differ anywhere)."""
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        value = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise ModelError(f"not a maneuver checkpoint (expected format {FORMAT!r})",
                         source=source, field="format", value=value)
    version = payload.get("format_version")
    if version != FORMAT_VERSION or isinstance(version, bool):
        raise ModelError(f"unsupported checkpoint format version; this maneuver reads "
                         f"version {FORMAT_VERSION}", source=source, field="format_version",
                         value=version)
    unknown = sorted(str(key) for key in payload
                     if key not in ("format", "format_version", "metadata", "state_dict"))
    if unknown:
        raise ModelError(f"unknown keys {unknown}", source=source)
    metadata = CheckpointMetadata.from_dict(payload.get("metadata"), source=source)
    state_dict = payload.get("state_dict")
    if not isinstance(state_dict, dict) or not all(isinstance(k, str) for k in state_dict):
        raise ModelError("expected a table of named tensors", source=source,
                         field="state_dict", value=type(state_dict).__name__)
    return state_dict, metadata


def check_graph_fingerprint(metadata: CheckpointMetadata, fingerprint: str, *,
                            source: str | None = None) -> None:
    """Refuse a checkpoint bound to another graph than the one ``fingerprint`` names.

    A checkpoint with ``graph_fingerprint = None`` serves any graph.
    """
    bound = metadata.graph_fingerprint
    if bound is None or bound == fingerprint:
        return
    raise ModelError(f"checkpoint is bound to graph {_short(bound)}, the instance's graph is "
                     f"{_short(fingerprint)}; use a checkpoint trained for this graph, or one "
                     "not bound to a graph", source=source, field="metadata.graph_fingerprint")


def _short(fingerprint: str) -> str:
    return fingerprint if len(fingerprint) <= 16 else f"{fingerprint[:16]}..."


def _one_line(exc: BaseException | str) -> str:
    text = " ".join(str(exc).split())  # one line: the CLI prints errors on one
    return text if len(text) <= 300 else f"{text[:300]}..."
