"""Building the plugin host: built-ins and third-party entry points alike.

The manager is built by :func:`build_plugin_host`, never at import time.  Built-in
plugins register through the same hooks and the same mechanism as third parties:
entry points, of the group ``maneuver.builtins`` (declared by the maneuver
distribution itself, in ``pyproject.toml``) where third parties use ``maneuver``.
The framework holds no list of them.  A broken third-party plugin is
reported with its name and traceback and does not stop the others, unless
``MANEUVER_STRICT_PLUGINS=1``; ``MANEUVER_DISABLE_PLUGIN_AUTOLOAD=1`` skips entry
points altogether.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import os
import traceback
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

import pluggy

from maneuver import hookspecs
from maneuver.errors import PluginError
from maneuver.registry import Registry
from maneuver.specs import SPEC_KINDS, ensure_specs

ENTRY_POINT_GROUP = "maneuver"
BUILTIN_ENTRY_POINT_GROUP = "maneuver.builtins"


def builtin_plugins() -> dict[str, str]:
    """``entry-point name -> module`` of the plugins shipped with maneuver: the entry
    points of group ``maneuver.builtins`` that the maneuver distribution itself
    declares (another distribution declaring that group is not a built-in)."""
    points = importlib.metadata.entry_points(group=BUILTIN_ENTRY_POINT_GROUP)
    return {point.name: point.value for point in sorted(points, key=lambda p: p.name)
            if point.dist is not None and point.dist.name == "maneuver"}


@dataclass
class PluginLoadError:
    """A plugin that could not be loaded or registered."""

    plugin: str
    distribution: str | None
    error: str
    traceback: str

    def __str__(self) -> str:
        origin = f" (from {self.distribution})" if self.distribution else ""
        return f"plugin {self.plugin!r}{origin} failed: {self.error}"


def _env_flag(name: str) -> bool:
    return os.environ.get(name, "").strip().lower() in {"1", "true", "yes", "on"}


class PluginHost:
    """The plugin manager together with the registry it filled."""

    def __init__(self, manager: pluggy.PluginManager, registry: Registry,
                 errors: list[PluginLoadError], distributions: dict[str, str | None],
                 strict: bool = False):
        self.manager = manager
        self.registry = registry
        self.errors = errors
        self.distributions = distributions
        #: ``MANEUVER_STRICT_PLUGINS``: a misbehaving plugin (a failing event hook, a
        #: command shadowing a built-in one) is an error instead of a warning.
        self.strict = strict
        #: plugins whose event hook failed (each is reported once)
        self.event_failures: set[str] = set()
        #: what is computed once per host and kept (the shipped stacks' TOML texts,
        #: the per-plugin event callers)
        self.memo: dict[str, Any] = {}

    @property
    def hook(self) -> Any:
        """The pluggy hook relay (for event hooks)."""
        return self.manager.hook


def _register_module(manager: pluggy.PluginManager, plugin: Any, name: str) -> None:
    manager.register(plugin, name=name)


def build_plugin_host(
    *,
    autoload: bool | None = None,
    strict: bool | None = None,
    extra_plugins: Iterable[tuple[str, Any]] = (),
    builtins: bool = True,
) -> PluginHost:
    """Build a fresh plugin manager and collect every registered spec.

    ``autoload`` defaults to the opposite of ``MANEUVER_DISABLE_PLUGIN_AUTOLOAD``;
    ``strict`` to ``MANEUVER_STRICT_PLUGINS``.  ``extra_plugins`` are ``(name,
    object)`` pairs registered after the built-ins (tests use them).
    """
    if autoload is None:
        autoload = not _env_flag("MANEUVER_DISABLE_PLUGIN_AUTOLOAD")
    if strict is None:
        strict = _env_flag("MANEUVER_STRICT_PLUGINS")
    manager = pluggy.PluginManager(hookspecs.PROJECT_NAME)
    manager.add_hookspecs(hookspecs)
    later_kinds = hookspecs.later_kind_hookspecs()
    if later_kinds is not None:
        manager.add_hookspecs(later_kinds)
    errors: list[PluginLoadError] = []
    distributions: dict[str, str | None] = {}

    def fail(name: str, dist: str | None, exc: BaseException) -> None:
        record = PluginLoadError(name, dist, f"{type(exc).__name__}: {exc}",
                                 traceback.format_exc())
        if strict:
            raise PluginError(str(record)) from exc
        errors.append(record)

    builtin_names: set[str] = set()
    if builtins:
        found = builtin_plugins()
        if not found:
            raise PluginError("no built-in plugins found: maneuver is not installed (run "
                              "pip install -e . in the repository)")
        for module_name in found.values():
            # Built-ins are part of maneuver itself: a failure here is a bug, always fatal.
            _register_module(manager, importlib.import_module(module_name), module_name)
            distributions[module_name] = "maneuver"
            builtin_names.add(module_name)
    # SystemExit is no Exception: a plugin calling sys.exit() at import or in a hook
    # must not end the command (KeyboardInterrupt still does).
    for name, plugin in extra_plugins:
        try:
            _register_module(manager, plugin, name)
            distributions[name] = None
        except (Exception, SystemExit) as exc:  # a broken plugin must not stop the others
            fail(name, None, exc)
    entry_point_names: set[str] = set()
    if autoload:
        for entry_point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            dist = entry_point.dist.name if entry_point.dist is not None else None
            try:
                plugin = entry_point.load()
                _register_module(manager, plugin, entry_point.name)
                distributions[entry_point.name] = dist
                entry_point_names.add(entry_point.name)
            except (Exception, SystemExit) as exc:
                fail(entry_point.name, dist, exc)
    _check_hook_names(manager, entry_point_names, distributions, fail)

    # Built-ins register first, whatever a third party's tryfirst/trylast says: of two
    # plugins registering one name the first is kept and the second reported.
    order = {name: index for index, (name, _) in enumerate(manager.list_name_plugin())}

    def rank(impl: Any) -> tuple[int, int]:
        name = manager.get_name(impl.plugin) or ""
        return (0 if name in builtin_names else 1, order.get(name, len(order)))

    registry = Registry()
    for hook_name, kind in hookspecs.registration_hooks().items():
        caller = getattr(manager.hook, hook_name)
        for impl in sorted(caller.get_hookimpls(), key=rank):
            plugin_name = manager.get_name(impl.plugin) or repr(impl.plugin)
            try:
                specs = ensure_specs(impl.function(), SPEC_KINDS[kind], plugin_name)
                for spec in specs:
                    registry.add(spec, plugin=plugin_name,
                                 distribution=distributions.get(plugin_name))
            except (Exception, SystemExit) as exc:
                if plugin_name in builtin_names:
                    raise
                fail(plugin_name, distributions.get(plugin_name), exc)
    return PluginHost(manager, registry, errors, distributions, strict=strict)


def _check_hook_names(manager: pluggy.PluginManager, entry_point_names: set[str],
                      distributions: dict[str, str | None], fail: Any) -> None:
    """A hook implementation that matches no hook (a misspelled name): an installed
    (entry-point) plugin holding one is unregistered and reported (fatal in strict
    mode, where ``fail`` raises); one in a built-in or in a plugin handed over
    in-process (``extra_plugins``) is a bug of the caller, always fatal."""
    while True:
        try:
            manager.check_pending()
            return
        except pluggy.PluginValidationError as exc:
            name = manager.get_name(exc.plugin)
            if name not in entry_point_names:
                raise PluginError(f"misspelled hook implementation: {exc}") from exc
            manager.unregister(name=name)
            try:
                raise PluginError(f"misspelled hook implementation: {exc}; the plugin "
                                  "is skipped") from exc
            except PluginError as error:
                fail(name, distributions.pop(name, None), error)
