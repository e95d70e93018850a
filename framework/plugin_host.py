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


def _new_manager() -> pluggy.PluginManager:
    """A plugin manager that knows every hook (those of later component kinds too)."""
    manager = pluggy.PluginManager(hookspecs.PROJECT_NAME)
    manager.add_hookspecs(hookspecs)
    later_kinds = hookspecs.later_kind_hookspecs()
    if later_kinds is not None:
        manager.add_hookspecs(later_kinds)
    return manager


class _Loading:
    """One build of a host in progress: the manager, which plugin came from where,
    and the failures of third-party plugins (collected, or raised when ``strict``).

    Built-ins are part of maneuver itself: a failure in one is a bug, always fatal.
    SystemExit is no Exception: a plugin calling sys.exit() at import or in a hook
    must not end the command (KeyboardInterrupt still does).
    """

    def __init__(self, manager: pluggy.PluginManager, strict: bool) -> None:
        self.manager = manager
        self.strict = strict
        self.errors: list[PluginLoadError] = []
        self.distributions: dict[str, str | None] = {}
        self.builtin_names: set[str] = set()
        self.entry_point_names: set[str] = set()

    def fail(self, name: str, dist: str | None, exc: BaseException) -> None:
        """Report a broken third-party plugin (called inside its ``except``)."""
        record = PluginLoadError(name, dist, f"{type(exc).__name__}: {exc}",
                                 traceback.format_exc())
        if self.strict:
            raise PluginError(str(record)) from exc
        self.errors.append(record)

    def register_builtins(self) -> None:
        """The plugins the maneuver distribution declares."""
        found = builtin_plugins()
        if not found:
            raise PluginError("no built-in plugins found: maneuver is not installed (run "
                              "pip install -e . in the repository)")
        for module_name in found.values():
            _register_module(self.manager, importlib.import_module(module_name), module_name)
            self.distributions[module_name] = "maneuver"
            self.builtin_names.add(module_name)

    def register_extra(self, extra_plugins: Iterable[tuple[str, Any]]) -> None:
        """``(name, object)`` pairs handed over in-process."""
        for name, plugin in extra_plugins:
            try:
                _register_module(self.manager, plugin, name)
                self.distributions[name] = None
            except (Exception, SystemExit) as exc:  # a broken plugin must not stop others
                self.fail(name, None, exc)

    def register_entry_points(self) -> None:
        """Third-party plugins: the entry points of group ``maneuver``."""
        for entry_point in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP):
            dist = entry_point.dist.name if entry_point.dist is not None else None
            try:
                plugin = entry_point.load()
                _register_module(self.manager, plugin, entry_point.name)
                self.distributions[entry_point.name] = dist
                self.entry_point_names.add(entry_point.name)
            except (Exception, SystemExit) as exc:
                self.fail(entry_point.name, dist, exc)

    def collect_specs(self) -> Registry:
        """Every spec the registration hooks return, built-ins first whatever a third
        party's tryfirst/trylast says: of two plugins registering one name the first
        is kept and the second reported."""
        manager = self.manager
        order = {name: index for index, (name, _) in enumerate(manager.list_name_plugin())}

        def rank(impl: Any) -> tuple[int, int]:
            name = manager.get_name(impl.plugin) or ""
            return (0 if name in self.builtin_names else 1, order.get(name, len(order)))

        registry = Registry()
        for hook_name, kind in hookspecs.registration_hooks().items():
            caller = getattr(manager.hook, hook_name)
            for impl in sorted(caller.get_hookimpls(), key=rank):
                plugin_name = manager.get_name(impl.plugin) or repr(impl.plugin)
                distribution = self.distributions.get(plugin_name)
                try:
                    for spec in ensure_specs(impl.function(), SPEC_KINDS[kind], plugin_name):
                        registry.add(spec, plugin=plugin_name, distribution=distribution)
                except (Exception, SystemExit) as exc:
                    if plugin_name in self.builtin_names:
                        raise
                    self.fail(plugin_name, distribution, exc)
        return registry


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
    loading = _Loading(_new_manager(), strict)
    if builtins:
        loading.register_builtins()
    loading.register_extra(extra_plugins)
    if autoload:
        loading.register_entry_points()
    _check_hook_names(loading.manager, loading.entry_point_names, loading.distributions,
                      loading.fail)
    registry = loading.collect_specs()
    return PluginHost(loading.manager, registry, loading.errors, loading.distributions,
                      strict=strict)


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
