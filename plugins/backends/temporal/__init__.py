"""Problem-agnostic backends for difference constraints (STN and DTN, thesis §2.6).

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.

- :mod:`.time_values`: exact times (:data:`Time`) and the one converter :func:`to_time`;
- :mod:`.model`: exact types (:class:`Difference`, :class:`DTN`, :class:`DTNSolution`);
- :mod:`.stn`: simple temporal networks, exactly (negative cycles, minimal network);
- :mod:`.milp`: disjunctive networks by a big-M MILP on HiGHS (as the thesis does for
  the DTN leaves of the R-TDC search, §6.2.2.1), verified exactly;
- :mod:`.sat`: disjunctive networks by lazy SAT modulo difference logic (python-sat);
- :mod:`.dispatch`: :func:`solve_dtn`, choosing among them.
"""

from __future__ import annotations

import importlib
from typing import Any

#: ``name -> module`` of the public names, imported on first use (PEP 562) so that
#: registering the backends (every command does) imports no solver.
_LAZY = {
    "DTN": "model",
    "DTNSolution": "model",
    "Difference": "model",
    "Time": "time_values",
    "minimal_network": "stn",
    "solve_dtn": "dispatch",
    "solve_stn": "stn",
    "to_time": "time_values",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
