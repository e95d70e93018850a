"""Torch devices named in stack files: ``"cpu"``, ``"cuda"`` or ``"cuda:N"``.

Why a module of its own: the name is checked twice, at two moments.  Its spelling
is checked when a stack file is read (:func:`parse_device`, no torch needed, so a
typo is a :class:`~maneuver.errors.ConfigError` naming the key); whether this torch
can reach the device is checked when the model is built (:func:`resolve_device`).
A CUDA device on a torch without CUDA is refused: a model never falls back to the
CPU silently, since the timings and the answer of a benchmark would then lie about
where they were measured.
"""

from __future__ import annotations

import re
from typing import TYPE_CHECKING

from maneuver.errors import ModelError

if TYPE_CHECKING:
    import torch

_DEVICE = re.compile(r"(cpu|cuda)(?::(\d+))?")


def parse_device(name: str) -> str:
    """The normalised device name (``"cuda:0"`` stays ``"cuda:0"``); ValueError if malformed."""
    match = _DEVICE.fullmatch(name.strip()) if isinstance(name, str) else None
    if match is None or (match.group(1) == "cpu" and match.group(2) is not None):
        raise ValueError(f"device: expected 'cpu', 'cuda' or 'cuda:N', got {name!r}")
    return name.strip()


def resolve_device(name: str, *, source: str | None = None) -> torch.device:
    """The torch device ``name`` means here, or a ModelError saying why it is out of reach."""
    import torch

    try:
        name = parse_device(name)
    except ValueError:
        raise ModelError("expected 'cpu', 'cuda' or 'cuda:N'", source=source, field="device",
                         value=name) from None
    device = torch.device(name)
    if device.type == "cuda":
        if not torch.cuda.is_available():
            raise ModelError(
                f"device {name!r} requested but this torch ({torch.__version__}) has no "
                "CUDA device available; set device = \"cpu\" or install a CUDA build of "
                "torch (models never fall back to the CPU silently)",
                source=source, field="device")
        count = torch.cuda.device_count()
        if device.index is not None and device.index >= count:
            raise ModelError(f"device {name!r} requested but torch sees {count} CUDA "
                             f"device(s): cuda:0 to cuda:{count - 1}",
                             source=source, field="device")
    return device
