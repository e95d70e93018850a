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

#: Our targets for proven-optimal medians on a 2-core machine (seconds).
SCALING_TARGETS: dict[int, float] = {12: 0.020, 50: 0.5, 100: 3.0, 200: 15.0}

# -- ``bench itinerary --guided`` -------------------------------------------------------

#: Our guided-bench graph -> the thesis graph it stands for (§3.3.5: G3 22 nodes, G4 23).
GUIDED_GRAPHS: dict[str, str] = {"terrain-22": "G3", "terrain-23": "G4"}

#: Thesis Table 3.6 (graph G4, 23 nodes, Algorithm 1 instances, 5-minute time-out), the
#: rows the guided bench prints: (node visits per |M| 5/7/9/11/12, seconds per |M|).
TABLE_3_6: dict[str, tuple[tuple[object, ...], tuple[object, ...]]] = {
    "DP": (("11.7K", "876K", "98.6M", "T/O", "T/O"), (None, 0.24, 30.53, "T/O", "T/O")),
    "B&B": (("545", "7.58K", "193K", "11.8M", "122M"), (None, None, 0.09, 5.28, 70.8)),
    "A*, h=MST": (("41.8", "96.8", "226", "787", "1.09K"), (0.15, 0.44, 0.96, 3.18, 4.36)),
    "B&B + GCN": (("233", "2.46K", "29.1K", "235K", "859K"), (None, None, 0.02, 0.11, 0.56)),
}

#: Thesis graph -> its B&B / A* / B&B + GCN rows (Tables 3.5 and 3.6).
THESIS_BNB_TABLES: dict[str, dict[str, tuple[tuple[object, ...], tuple[object, ...]]]] = {
    "G3": {row: TABLE_3_5[row] for row in ("B&B", "B&B + GCN", "A*, h=MST")},
    "G4": {row: TABLE_3_6[row] for row in ("B&B", "B&B + GCN", "A*, h=MST")},
}

#: Thesis Table 3.2: instances solved with proof of optimality within 3 s, for |M| =
#: 3, 5, 7, 9; CP (flow model) vs GCN + CP (first-node probing, §3.2.4); benchmarks B1
#: (graph G1, 15 nodes) and B2 (G2, 23 nodes).
TABLE_3_2: dict[str, dict[str, tuple[int, ...]]] = {
    "B1": {"CP": (167, 99, 43, 15), "GCN+CP": (220, 185, 131, 89)},
    "B2": {"CP": (104, 29, 4, 1), "GCN+CP": (210, 65, 18, 4)},
}

#: Thesis Table 3.3 (B1 / B2, 3 s time-out): instances solved, mean ms of proven
#: solves, mean backtracks of proven solves.
TABLE_3_3: dict[str, dict[str, tuple[int, int]]] = {
    "solved": {"CP": (324, 138), "GCN+CP": (625, 297)},
    "ms": {"CP": (504, 1044), "GCN+CP": (394, 1203)},
    "backtracks": {"CP": (55787, 26065), "GCN+CP": (35176, 26504)},
}
