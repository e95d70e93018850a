"""Generic search engines: they know nothing of graphs or time.

Depth-first branch and bound (the engine of thesis §3.3.4) and AND/OR search with
truth propagation (the engine of the R-TDC search, §6.2).  "thesis" means
K. Osanlou, *Learning off-road maneuver plans for autonomous vehicles*, PhD thesis,
Université PSL (Paris-Dauphine), 2021.
"""

from maneuver.search.and_or import AndOrOutcome, AndOrSearch, Kind, Truth
from maneuver.search.branch_and_bound import (
    BranchAndBoundOutcome,
    DepthFirstBranchAndBound,
    Incumbent,
)

__all__ = [
    "AndOrOutcome",
    "AndOrSearch",
    "BranchAndBoundOutcome",
    "DepthFirstBranchAndBound",
    "Incumbent",
    "Kind",
    "Truth",
]
