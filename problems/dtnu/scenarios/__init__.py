"""Application scenarios expressed as DTNUs (thesis §1.1.3 and §6.3)."""

from maneuver.problems.dtnu.scenarios.perroquet import THESIS_PARAMETERS, perroquet

__all__ = ["THESIS_PARAMETERS", "perroquet"]
