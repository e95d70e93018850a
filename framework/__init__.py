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

from maneuver.budget import Budget, Deadline
from maneuver.errors import (
    ConfigError,
    InputError,
    ManeuverError,
    MissingDependencyError,
    ModelError,
    PluginError,
    UnknownComponentError,
)
from maneuver.hookspecs import hookimpl
from maneuver.plugin_host import PluginHost, build_plugin_host, builtin_plugins
from maneuver.result import ParetoPoint, Result, Status
from maneuver.stack import Stack, load_stack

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
