"""Figures the thesis reports, printed beside ours by ``maneuver bench itinerary``.

Thesis Table 3.5 (graph G3, 22 nodes, instances from Algorithm 1, 5-minute time-out,
Intel i5 laptop).  ``None`` marks a cell the thesis leaves blank (time too small to
measure); ``"T/O"`` a time-out.
"""

from __future__ import annotations

MANDATORY_COUNTS: tuple[int, ...] = (5, 7, 9, 11, 12)

#: Thesis row -> (node visits per |M|, seconds per |M|).
TABLE_3_5: dict[str, tuple[tuple[object, ...], tuple[object, ...]]] = {
    "DP": (("11.7K", "876K", "98.6M", "T/O", "T/O"), (None, 0.26, 30.52, "T/O", "T/O")),
    "B&B": (("418", "4.94K", "146K", "11.1M", "120M"), (None, None, 0.07, 5.39, 71.1)),
    "A*, h=MST": (("26.4", "58.5", "141", "342", "503"), (0.14, 0.29, 0.73, 1.84, 2.70)),
    "B&B + GCN": (("148", "1.24K", "10.8K", "161K", "642K"), (None, None, 0.01, 0.08, 0.34)),
}

#: Our stack -> the thesis row it corresponds to (same algorithm, or same role).
THESIS_ROW_OF_STACK: dict[str, str] = {
    "itinerary/dp": "DP",
    "itinerary/bnb-plain": "B&B",
    "itinerary/astar": "A*, h=MST",
    "itinerary/bnb": "B&B + GCN",
}

#: The issue's targets for proven-optimal medians on a 2-core machine (seconds).
SCALING_TARGETS: dict[int, float] = {12: 0.020, 50: 0.5, 100: 3.0, 200: 15.0}
