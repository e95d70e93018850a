"""Resume files of a training run: written atomically, read as plain data.

Why: a training interrupted (Ctrl-C, a lost machine) must lose at most the epoch in
progress, and a resumed run must continue exactly the run it continues, not another
one under the same file name.  The shared trainer
(:mod:`maneuver.plugins.learning.trainer`, which every trainer runs on) writes
``<checkpoint stem>.resume.pt`` through :func:`save_resume` and reads it back with
:func:`load_resume`, which reads with
``torch.load(weights_only=True)`` (no object is unpickled: tensors and plain data
only), checks the file's format and version, and refuses a file whose recorded
options differ from the run's.  Every refusal is an
:class:`~maneuver.errors.InputError` naming the file and the field.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from maneuver.errors import InputError
from maneuver.plugins.learning.atomic import write_atomically


def resume_path(checkpoint: str | os.PathLike[str]) -> Path:
    """The resume file of ``checkpoint``: ``model.pt`` -> ``model.resume.pt``."""
    path = Path(checkpoint)
    return path.with_name(f"{path.stem}.resume.pt")


def curves_path(checkpoint: str | os.PathLike[str]) -> Path:
    """The training-curves PNG of ``checkpoint``: ``model.pt`` -> ``model.curves.png``."""
    path = Path(checkpoint)
    return path.with_name(f"{path.stem}.curves.png")


def save_resume(payload: dict[str, Any], path: Path) -> None:
    """Write ``payload`` to ``path`` atomically (temp file, fsync, rename), mode 0644
    like the checkpoint beside it, so a crash never leaves half a file."""
    import torch

    write_atomically(path, lambda stream: torch.save(payload, stream))


def load_resume(path: Path, *, format_name: str, version: int, config: dict[str, Any],
                what: str = "training resume file") -> dict[str, Any]:
    """The payload of the resume file ``path``, checked against the run's ``config``
    (each key must have been recorded with the same value)."""
    import torch

    source = str(path)
    if not path.exists():
        raise InputError("no resume file to continue from (train without --resume first)",
                         source=source)
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # any unreadable file is one message
        text = " ".join(str(exc).split())[:200]
        raise InputError(f"not a readable resume file ({text})", source=source) from None
    if not isinstance(payload, dict) or payload.get("format") != format_name:
        raise InputError(f"not a {what}", source=source, field="format")
    if payload.get("version") != version:
        raise InputError(f"resume format version {payload.get('version')!r} is not "
                         f"{version}", source=source, field="version")
    saved = payload.get("config", {})
    for key, value in config.items():
        if saved.get(key) != value:
            raise InputError(f"the resume file was written by another training run "
                             f"({key} {saved.get(key)!r}, now {value!r}); train without "
                             "--resume or restore the original options",
                             source=source, field=f"config.{key}")
    return payload
