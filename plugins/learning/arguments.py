"""Refusals of a learning function's named options, said the same way everywhere.

Why a module: networks, trainers and the driver take options that are one of a few
names (a readout, a head, an architecture, an optimiser, what to keep); a wrong one
must be refused before any work, in one line that names the option, the choices and
the value given, whichever function was called.  No torch, no numpy: the driver and
the networks import it alike.
"""

from __future__ import annotations

from collections.abc import Collection

__all__ = ["require_one_of"]


def require_one_of(name: str, value: object, choices: Collection[str]) -> None:
    """Raise ``ValueError`` unless ``value`` is one of ``choices``."""
    if value not in choices:
        raise ValueError(f"{name} must be one of {choices}, got {value!r}")
