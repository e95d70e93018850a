"""Generic search engines: they know nothing of graphs or time."""

from maneuver.search.branch_and_bound import (
    BranchAndBoundOutcome,
    DepthFirstBranchAndBound,
    Incumbent,
)

__all__ = ["BranchAndBoundOutcome", "DepthFirstBranchAndBound", "Incumbent"]
