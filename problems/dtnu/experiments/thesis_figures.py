"""Figures the thesis reports for its DTNU experiments, printed beside ours by
``maneuver bench dtnu`` (thesis §6.2.6, Figures 6.6-6.9) and by its ``--guided``
run (MPNN-TS-X, Figure 6.10, §6.3).

The curves of Figures 6.6-6.9 (instances solved within the allocated time, per
solver) are pictures; only the numbers written in the text are kept here, each with
the line of the thesis text that gives it.  Counts the text gives only as a ratio
are marked ``derived``.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class ThesisBenchmark:
    """One benchmark of thesis §6.2.6: its file, time-out and the figures of the text.

    ``ts_solved`` / ``pydc_smt_solved`` / ``mpnn_ts_solved`` are instances solved
    at the time-out, ``None`` where the text gives no number.  ``mpnn_gain_percent``
    is the gain of MPNN-TS at its best depth over TS.
    """

    name: str
    file: str
    figure: str
    timeout: float
    controllables: tuple[int, int]
    uncontrollables: tuple[int, int]
    instances: int
    best_mpnn_depth: int
    mpnn_gain_percent: float
    ts_solved: int | None
    pydc_smt_solved: int | None
    mpnn_ts_solved: int | None
    not_controllable_proven: int
    remarks: tuple[str, ...]

    def solved_at_timeout(self) -> dict[str, int]:
        """Solver -> instances solved at the time-out, where the text gives a number."""
        points = {"TS": self.ts_solved, "PYDC-SMT": self.pydc_smt_solved,
                  f"MPNN-TS-{self.best_mpnn_depth}": self.mpnn_ts_solved}
        return {solver: count for solver, count in points.items() if count is not None}


#: B1-B3 (thesis §6.2.6, lines 2551, 2563, 2567-2577 of the thesis text).
BENCHMARKS: dict[str, ThesisBenchmark] = {
    "B1": ThesisBenchmark(
        name="B1", file="10-20.txt", figure="Figure 6.7", timeout=30.0,
        controllables=(10, 20), uncontrollables=(1, 3), instances=500,
        best_mpnn_depth=15, mpnn_gain_percent=91.0,
        ts_solved=None, pydc_smt_solved=None, mpnn_ts_solved=None, not_controllable_proven=0,
        remarks=("time-out 30 s per instance (l. 2551)",
                 "no solver proves non-R-TDC or non-DC before timing out (l. 2567)",
                 "PYDC-SMT performs poorly (l. 2569)",
                 "MPNN-TS-15 solves +91% instances over TS (l. 2577)")),
    "B2": ThesisBenchmark(
        name="B2", file="20-25.txt", figure="Figure 6.8", timeout=60.0,
        controllables=(20, 25), uncontrollables=(1, 3), instances=500,
        best_mpnn_depth=60, mpnn_gain_percent=980.0,
        ts_solved=None, pydc_smt_solved=0, mpnn_ts_solved=None, not_controllable_proven=0,
        remarks=("time-out 60 s per instance (l. 2563)",
                 "no solver proves non-R-TDC or non-DC before timing out (l. 2567)",
                 "PYDC-SMT solves no instance; TS underperforms (l. 2569)",
                 "MPNN-TS-60 solves +980% instances over TS (l. 2577)")),
    "B3": ThesisBenchmark(
        name="B3", file="25-30.txt", figure="Figure 6.9", timeout=180.0,
        controllables=(25, 30), uncontrollables=(1, 3), instances=500,
        best_mpnn_depth=120, mpnn_gain_percent=1150.0,
        ts_solved=2, pydc_smt_solved=0, mpnn_ts_solved=25, not_controllable_proven=0,
        remarks=("time-out 180 s per instance (l. 2575)",
                 "no solver proves non-R-TDC or non-DC before timing out (l. 2567)",
                 "PYDC-SMT solves no instance; TS solves only 2 instances (l. 2569)",
                 "MPNN-TS-120 solves +1150% instances over TS, i.e. 25 (derived) (l. 2577)")),
}

#: Figure 6.6, the benchmark of Cimatti, Micheli and Roveri (2016) without DTNs and
#: STNs (not shipped here): 290 DTNUs and 1042 STNUs, time-out 20 s (l. 2543-2565).
FIGURE_6_6: dict[str, object] = {
    "instances": 290 + 1042,
    "timeout": 20.0,
    "lines": (
        "290 DTNUs + 1042 STNUs, time-out 20 s per instance (l. 2543, 2555)",
        "TS solves 56% of all instances, the others time out (l. 2557)",
        "TS: strategy found for 89% of solved, 11% proven non-R-TDC (l. 2557)",
        "PYDC-SMT solves 37%: 85% DC strategies, 15% proven non-DC (l. 2557)",
        "TS solves roughly 50% more instances than PYDC-SMT (l. 2557)",
        "TS reaches the same conclusion on 97% of PYDC-SMT's solved instances (l. 2557)",
        "MPNN-TS-15: +6% instances solved over TS (l. 2557, 2565)",
    ),
}

#: Our stack -> the thesis solver it stands for (same algorithm, no MPNN).
THESIS_SOLVER_OF_STACK: dict[str, str] = {
    "dtnu/ts-plain": "TS (creation order)",
    "dtnu/ts": "TS (progress-first order)",
}

#: Our targets: fraction of a benchmark decided within 10 s per instance.
TARGET_SECONDS = 10.0
TARGET_DECIDED_FRACTION: dict[str, float] = {"B1": 0.50, "B2": 0.25}

# -- learned guidance: MPNN-TS-X (thesis §6.2.6, §6.2.6.1, §6.3), for --guided ----------

#: The d-OR depth X of MPNN-TS-X the thesis reports as best (l. 2555, 2577): 15 on
#: Cimatti et al.'s benchmark and on B1, 60 on B2, 120 on B3 ("the optimal maximum
#: depth use of the MPNN in the tree increases with the problem size"); 50 in the
#: architecture comparison of Figure 6.10 (l. 2589).
MPNN_DEPTHS_REPORTED: dict[str, int] = {"Cimatti et al. 2016": 15, "B1": 15, "B2": 60,
                                        "B3": 120, "Figure 6.10": 50}
#: What the thesis' MPNN was trained on (l. 2577): generated DTNUs of 10-20
#: controllables (§6.2.5), never the B1-B3 files.
MPNN_TRAINING_CONTROLLABLES = (10, 20)

#: Our target for the guided benchmark: at 10 s per instance,
#: MPNN-TS decides at least 20% more instances than ``dtnu/ts`` on samples of 100 of
#: B2 and B3.  (The thesis compares with its own TS, which ``dtnu/ts-plain`` stands
#: for; ``dtnu/ts`` decides far more than that.)
GUIDED_TARGET_GAIN = 0.20
GUIDED_TARGET_SECONDS = 10.0
GUIDED_TARGET_BENCHMARKS = ("B2", "B3")
GUIDED_TARGET_SAMPLE = 100

#: Figure 6.10 (§6.2.6.1, l. 2585-2593): MPNN architectures "XL-YN" (X layers, Y node
#: features, "-R" residual) guiding the search to depth 50 on 400 DTNUs of 20-25
#: controllables and up to 3 uncontrollables, 30 s each.  The figure is a picture;
#: the text gives no counts, only the ranking below.
FIGURE_6_10: dict[str, object] = {
    "instances": 400,
    "controllables": (20, 25),
    "uncontrollables": (0, 3),
    "timeout": 30.0,
    "max_depth": 50,
    "lines": (
        "400 DTNUs, 20-25 controllables, up to 3 uncontrollables, 30 s each, MPNN "
        "guidance to d-OR depth 50 (l. 2585, 2589)",
        "the smallest network is too small to learn efficiently and performs poorly (l. 2589)",
        "three-layer networks perform better (l. 2589)",
        "wider is slightly better at the same depth: 32 vs 16 features (l. 2589)",
        "5 layers work best overall; residual connections give slight but steady gains "
        "(l. 2589)",
        "8+ layers score lower than 5 (depth saturation), perhaps for lack of data (l. 2593)",
        "no counts in the text: the curves are a picture",
    ),
}

#: §6.3 (l. 2597): MPNN-TS on perroquet maneuvers, seconds by DTNU timepoints (the
#: pairs of ``maneuver perroquet`` are half of them): "under 1 second" for 20
#: timepoints (an upper bound), 2.5 s for 40, 6 s for 60; Listing 6.1 (3 pairs, the
#: scenario of Figure 1.6) took 0.24 s (l. 2599).
PERROQUET_SECONDS: dict[int, float] = {6: 0.24, 20: 1.0, 40: 2.5, 60: 6.0}
PERROQUET_REMARKS: tuple[str, ...] = (
    "MPNN-TS: under 1 s for 20 timepoints, 2.5 s for 40, 6 s for 60 (l. 2597)",
    "Listing 6.1 (3 pairs, Figure 1.6): 0.24 s (l. 2599)",
    "40 maneuvers ahead at most to stay under 3 s online (l. 2597)",
)
