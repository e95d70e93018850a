"""Where a checkpoint lives: a file path, or a file shipped inside an installed package.

A stack file names its checkpoint as a string.  Two forms:

- a file path, ``~`` expanded, relative paths read from the current directory
  (``models/gcn.pt``);
- ``package:<dotted.package>/<file>``, a checkpoint shipped inside an installed
  package (``package:my_package.models/gcn-small.pt``), read with
  :mod:`importlib.resources`, so it works from a wheel and from a zip import alike.

Why the second form: a named stack shipped with maneuver cannot know where the
package is installed, and must not hold a machine path.
"""

from __future__ import annotations

import os
from importlib import resources
from importlib.resources.abc import Traversable
from pathlib import Path

from maneuver.errors import ModelError

PACKAGE_PREFIX = "package:"


def resolve_checkpoint(location: str | os.PathLike[str]) -> Path | Traversable:
    """The readable file ``location`` names (see the module docstring for the forms).

    Raises :class:`~maneuver.errors.ModelError` naming ``location`` when it does not
    name an existing file.
    """
    text = os.fspath(location)
    if text.startswith(PACKAGE_PREFIX):
        return _package_resource(text)
    path = Path(text).expanduser()
    if not path.exists():
        raise ModelError("checkpoint file not found (a relative path is read from the "
                         "current directory)", source=text)
    if not path.is_file():
        raise ModelError("checkpoint is not a file", source=text)
    return path


def _package_resource(location: str) -> Traversable:
    """The file behind ``package:<dotted.package>/<file>``."""
    package, _, resource = location[len(PACKAGE_PREFIX):].partition("/")
    parts = resource.split("/")
    if not package or not all(parts) or any(part in (".", "..") for part in parts):
        raise ModelError("expected 'package:<dotted.package>/<file>' (a file inside an "
                         "installed package, no '..')", source=location)
    try:
        node = resources.files(package)
    except ModuleNotFoundError:
        raise ModelError(f"package {package!r} is not installed", source=location) from None
    except (ImportError, TypeError, ValueError) as exc:
        raise ModelError(f"cannot read files of package {package!r}: {exc}",
                         source=location) from None
    for part in parts:
        node = node.joinpath(part)
    if not node.is_file():
        raise ModelError(f"package {package!r} holds no file {resource!r}", source=location)
    return node
