"""Generic search engines: they know nothing of graphs or time."""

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
