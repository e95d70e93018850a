"""Output locations checked before any work starts.

A training run, a benchmark or a data generation may take an hour; finding at the end
that its ``--out`` cannot be written loses all of it.  Every command that writes a
file or a folder calls :func:`prepare_output_folder` or :func:`prepare_output_file`
first: the folder is created if missing and proven writable (a probe file is written
and removed), and anything in the way (a file where a folder must be, a folder where
a file must be, an existing file that must not be replaced) is refused in one line
naming the option and the path.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from maneuver.errors import ConfigError


def _refuse(message: str, field: str, path: Path) -> ConfigError:
    return ConfigError(message, field=field, value=str(path))


def prepare_output_folder(path: Path | str, *, field: str, keep: bool = True) -> Path:
    """Create the folder ``path`` if needed and check a file can be written in it.

    Refused (:class:`~maneuver.errors.ConfigError` naming ``field``) when ``path`` or
    one of its parents is a file, when the folder cannot be created, or when it is
    not writable.  With ``keep=False`` the folders created for the check are removed
    again, so that a command refused later for another reason leaves nothing behind
    (its writer creates them when it writes).  Returns the folder.
    """
    folder = Path(path)
    missing = []
    for above in (folder, *folder.parents):
        if above.exists():
            if not above.is_dir():
                raise _refuse(f"{above} is a file, not a folder", field, folder)
            break
        missing.append(above)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        try:
            handle, probe = tempfile.mkstemp(prefix=".maneuver-write-check-", dir=folder)
        except OSError as exc:
            raise _refuse(f"cannot write in the folder {folder}: {exc.strerror or exc}",
                          field, folder) from None
        os.close(handle)
        os.unlink(probe)
    except OSError as exc:
        raise _refuse(f"cannot create the folder {folder}: {exc.strerror or exc}",
                      field, folder) from None
    finally:
        if not keep:
            for created in missing:  # deepest first
                if created.is_dir():
                    created.rmdir()
    return folder


def prepare_output_file(path: Path | str, *, field: str, replace: bool = True,
                        keep: bool = True) -> Path:
    """Check the file ``path`` can be written, creating its folder if needed.

    Refused when ``path`` is a folder, when its folder cannot be created or written,
    and, with ``replace=False``, when the file already exists; ``keep`` is
    :func:`prepare_output_folder`'s, for the file's folder.  Returns the path.
    """
    target = Path(path)
    if target.is_dir():
        raise _refuse(f"{target} is a folder, not a file", field, target)
    if target.exists() and not replace:
        raise _refuse(f"{target} exists already (choose another path or remove it)",
                      field, target)
    if target.exists() and not os.access(target, os.W_OK):
        raise _refuse(f"cannot write the file {target}: permission denied", field, target)
    prepare_output_folder(target.parent, field=field, keep=keep)
    return target
