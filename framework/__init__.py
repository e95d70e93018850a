"""maneuver: mission and maneuver planning for autonomous ground vehicles.

The core engine (this package) knows nothing of graphs, time or torch; problems
and reusable components plug in through :mod:`maneuver.hookspecs`.  "thesis §..."
in this package refers to K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*,
PhD thesis, Université PSL (Paris-Dauphine), 2021.

Typical use::

    import maneuver
    stack = maneuver.load_stack("itinerary/dp")
    result = stack.solve(mission, maneuver.Budget(time_limit=10))
"""

from typing import TYPE_CHECKING, Any

from maneuver.errors import (
    ConfigError,
    InputError,
    ManeuverError,
    MissingDependencyError,
    ModelError,
    PluginError,
    UnknownComponentError,
)

if TYPE_CHECKING:
    from maneuver.budget import Budget, Deadline
    from maneuver.hookspecs import hookimpl
    from maneuver.plugin_host import PluginHost, build_plugin_host, builtin_plugins
    from maneuver.result import ParetoPoint, Result, Status
    from maneuver.stack import Stack, load_stack

#: public name -> the module that defines it, imported at first use (PEP 562), so that
#: ``import maneuver`` loads only this package and its errors
_LAZY = {
    "Budget": "maneuver.budget",
    "Deadline": "maneuver.budget",
    "hookimpl": "maneuver.hookspecs",
    "PluginHost": "maneuver.plugin_host",
    "build_plugin_host": "maneuver.plugin_host",
    "builtin_plugins": "maneuver.plugin_host",
    "ParetoPoint": "maneuver.result",
    "Result": "maneuver.result",
    "Status": "maneuver.result",
    "Stack": "maneuver.stack",
    "load_stack": "maneuver.stack",
}


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'maneuver' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__version__ = "0.1.0"

__all__ = [
    "Budget",
    "ConfigError",
    "Deadline",
    "InputError",
    "ManeuverError",
    "MissingDependencyError",
    "ModelError",
    "ParetoPoint",
    "PluginError",
    "PluginHost",
    "Result",
    "Stack",
    "Status",
    "UnknownComponentError",
    "__version__",
    "build_plugin_host",
    "builtin_plugins",
    "hookimpl",
    "load_stack",
]
