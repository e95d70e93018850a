"""Application scenarios expressed as DTNUs (thesis §1.1.3 and §6.3).

"Thesis" in this package means K. Osanlou, *Learning off-road maneuver plans for
autonomous vehicles*, PhD thesis, Université PSL (Paris-Dauphine), 2021.
"""

from maneuver.problems.dtnu.scenarios.perroquet import THESIS_PARAMETERS, perroquet

__all__ = ["THESIS_PARAMETERS", "perroquet"]
