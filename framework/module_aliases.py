"""Old module names kept for one release after a module moved.

A documented module that moves keeps working under its old name for one release,
with a :class:`DeprecationWarning` naming the new one (docs/architecture.md,
"Deprecated module names").  A package installs its aliases in its ``__init__``
with :func:`install_module_aliases`; the old name then imports a module object whose
names are those of the new module (the same objects: classes compare equal, and
``isinstance`` holds).  No file is left behind at the old place, so the new layout
is the only one a reader sees.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from collections.abc import Mapping
from types import ModuleType


class _AliasLoader(importlib.abc.Loader):
    def __init__(self, old: str, new: tuple[str, ...], release: str) -> None:
        self.old, self.new, self.release = old, new, release

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType | None:
        return None  # the default module object; exec_module fills it

    def exec_module(self, module: ModuleType) -> None:
        warnings.warn(f"{self.old} is deprecated and goes away in {self.release}: "
                      f"import {' or '.join(self.new)}", DeprecationWarning, stacklevel=2)
        for position, name in enumerate(reversed(self.new)):
            target = importlib.import_module(name)
            names = {key: value for key, value in vars(target).items()
                     if not (key.startswith("__") and key.endswith("__"))}
            module.__dict__.update(names)
            if position == len(self.new) - 1:
                module.__doc__ = target.__doc__
                if hasattr(target, "__path__"):  # a package: its old submodule names
                    module.__path__ = []         # are aliases of their own


class ModuleAliasFinder(importlib.abc.MetaPathFinder):
    """Finds the old names of moved modules, and only those."""

    def __init__(self, aliases: Mapping[str, str | tuple[str, ...]], release: str) -> None:
        self.aliases = {old: (new,) if isinstance(new, str) else tuple(new)
                        for old, new in aliases.items()}
        self.release = release

    def find_spec(self, fullname: str, path: object = None,
                  target: object = None) -> importlib.machinery.ModuleSpec | None:
        new = self.aliases.get(fullname)
        if new is None:
            return None
        return importlib.util.spec_from_loader(
            fullname, _AliasLoader(fullname, new, self.release))


def install_module_aliases(aliases: Mapping[str, str | tuple[str, ...]], *,
                           release: str) -> ModuleAliasFinder:
    """Make each old dotted name in ``aliases`` import its new module, with a
    :class:`DeprecationWarning`; installing the same aliases twice is harmless.

    A tuple of new modules merges their names, the first one winning: a module
    whose functions moved to two places keeps all of them under its old name.
    """
    finder = ModuleAliasFinder(aliases, release)
    for installed in sys.meta_path:
        if isinstance(installed, ModuleAliasFinder) and installed.aliases == finder.aliases:
            return installed
    sys.meta_path.append(finder)
    return finder
