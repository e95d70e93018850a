"""The coarse events of a solve (``maneuver_solve_start``, ``maneuver_incumbent``,
``maneuver_solve_finish``) delivered to every plugin that listens.

Each plugin's hook runs through pluggy's own calling (a hook caller for that plugin
alone, :meth:`pluggy.PluginManager.subset_hook_caller`), so wrappers, argument
selection and ordering are pluggy's; one plugin failing must not stop the others
nor the solve, hence one call per plugin.
"""

from __future__ import annotations

import sys
from typing import Any

from maneuver.errors import PluginError
from maneuver.plugin_host import PluginHost


def _callers(host: PluginHost, hook_name: str) -> list[tuple[str, Any]]:
    """``(plugin name, hook caller for that plugin alone)``, in pluggy's order (last
    registered first); computed once per host and hook."""
    key = f"event callers {hook_name}"
    if key not in host.memo:
        manager = host.manager
        listeners = [impl.plugin for impl in getattr(host.hook, hook_name).get_hookimpls()]
        everyone = list(manager.get_plugins())
        host.memo[key] = [
            (manager.get_name(plugin) or repr(plugin),
             manager.subset_hook_caller(hook_name, remove_plugins=[
                 other for other in everyone if other is not plugin]))
            for plugin in reversed(listeners)]
    return host.memo[key]


def fire_event(host: PluginHost, hook_name: str, **kwargs: Any) -> None:
    """Call the event hook ``hook_name`` of every plugin, each on its own: a plugin
    whose hook raises is reported once (one line on standard error) and the solve goes
    on; with ``MANEUVER_STRICT_PLUGINS=1`` (``host.strict``) it is a
    :class:`~maneuver.errors.PluginError`."""
    for plugin_name, caller in _callers(host, hook_name):
        try:
            caller(**kwargs)
        except (Exception, SystemExit) as exc:  # KeyboardInterrupt still stops the solve
            message = (f"plugin {plugin_name!r}: event hook {hook_name} failed: "
                       f"{type(exc).__name__}: {exc}").replace("\n", " ")
            if getattr(host, "strict", False):
                raise PluginError(message) from exc
            reported = host.event_failures
            if plugin_name not in reported:
                reported.add(plugin_name)
                print(f"maneuver: warning: {message} (reported once per plugin)",
                      file=sys.stderr)
