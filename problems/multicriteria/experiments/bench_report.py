"""The report of ``maneuver bench multicriteria``: thesis Table 5.1 (distance and
interventions, mean / median / std per weather class and method) and Table 5.2 (paired
t-test on distance, chi-square on interventions), the thesis' figures beside, and the
PNGs (summary, Pareto fronts).

The chi-square test: §5.2.4 names a chi-square test on the intervention counts whose
high p-values "validate the hypothesis that MLP+PCMCO acts independently of PCO"; we
read it as the test of independence on the contingency table of the paired counts
(rows: PCO's interventions on a mission, columns: MLP + PCMCO's), empty rows and
columns dropped (``scipy.stats.chi2_contingency``); with fewer than two distinct counts
on either side it is undefined and reported as ``n/a``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from maneuver.plotting import save_figure
from maneuver.problems.multicriteria.weather import CLASSES as CLASS_RANGES

#: Table 5.1: (distance mean, median, std, interventions mean, median, std)
THESIS_TABLE_5_1 = {
    ("fine", "pco"): (4463, 4246, 840, 1.6, 2, 1.1),
    ("fine", "mlp+pcmco"): (4912, 5016, 954, 0.1, 0, 0.3),
    ("moderate", "pco"): (4166, 4102, 675, 2.3, 2, 1.2),
    ("moderate", "mlp+pcmco"): (5431, 5390, 1003, 0.4, 0, 0.6),
    ("difficult", "pco"): (4207, 4115, 687, 4.1, 4, 1.2),
    ("difficult", "mlp+pcmco"): (5153, 5256, 881, 2.5, 2, 1.4),
}
#: Table 5.2: (t, p of the paired t-test; chi2, p of the chi-square test)
THESIS_TABLE_5_2 = {"fine": (7.28, "1e-9", 19.1, 0.99),
                    "moderate": (8.18, "1e-9", 19.4, 0.89),
                    "difficult": (6.51, "1e-7", 9.37, 0.99)}
CLASSES = tuple(CLASS_RANGES)
METHOD_NAMES = {"pco": "PCO", "mlp+pcmco": "MLP + PCMCO"}


@dataclass(frozen=True)
class Setting:
    """What the header says about the run."""

    terrain: str
    nodes: int
    per_class: int
    mandatory: int
    slack: float
    model: str
    time_limit: float
    instances: int | None = None


def _number(value: Any) -> float | None:
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def paired(rows: list[dict[str, Any]], name: str) -> dict[int, dict[str, dict[str, Any]]]:
    """``instance -> method -> row`` of class ``name``, missions where both methods
    returned a walk only (the tests are paired)."""
    by: dict[int, dict[str, dict[str, Any]]] = {}
    for row in rows:
        if row["weather_class"] == name and _number(row["distance"]) is not None:
            by.setdefault(int(row["instance"]), {})[row["method"]] = row
    return {k: v for k, v in by.items() if len(v) == 2}


def _stats(values: list[float]) -> tuple[float, float, float]:
    array = np.asarray(values, dtype=float)
    return float(array.mean()), float(np.median(array)), float(array.std(ddof=1)) \
        if len(array) > 1 else 0.0


def statistics(pairs: dict[int, dict[str, dict[str, Any]]]) -> tuple[str, str]:
    """The Table 5.2 cells of one class: the paired t-test on distance (MLP + PCMCO
    minus PCO) and the chi-square test of independence on interventions."""
    from scipy import stats

    pco = [float(p["pco"]["distance"]) for p in pairs.values()]
    mlp = [float(p["mlp+pcmco"]["distance"]) for p in pairs.values()]
    if len(pco) < 2 or np.allclose(np.subtract(mlp, pco), np.subtract(mlp, pco)[0]):
        t_cell = "t n/a (fewer than 2 pairs or constant differences)"
    else:
        t = stats.ttest_rel(mlp, pco)
        t_cell = f"t = {t.statistic:.2f}, p = {t.pvalue:.2g}"
    a = [int(float(p["pco"]["interventions"])) for p in pairs.values()]
    b = [int(float(p["mlp+pcmco"]["interventions"])) for p in pairs.values()]
    rows, cols = sorted(set(a)), sorted(set(b))
    if len(rows) < 2 or len(cols) < 2:
        return t_cell, "chi2 n/a (fewer than 2 distinct counts)"
    table = np.zeros((len(rows), len(cols)))
    for x, y in zip(a, b, strict=True):
        table[rows.index(x), cols.index(y)] += 1
    chi = stats.chi2_contingency(table)
    return t_cell, f"chi2 = {chi.statistic:.2f}, p = {chi.pvalue:.2g} (dof {chi.dof})"


def report_lines(rows: list[dict[str, Any]], setting: Setting,
                 fronts: list[dict[str, Any]]) -> list[str]:
    """Table 5.1 and 5.2 as text, the thesis' figures in brackets."""
    lines = [f"maneuver bench multicriteria: terrain {setting.terrain} ({setting.nodes} "
             f"nodes), {setting.per_class} Algorithm 1 missions per class"
             + (f" drawn from {setting.instances}" if setting.instances else "") + ", "
             f"{setting.mandatory} mandatory nodes, MLP {setting.model}, PCMCO "
             f"distance_slack {setting.slack:g}, {setting.time_limit:g} s per solve",
             "", "Table 5.1 layout: distance (m) mean / med / std, interventions "
             "mean / med / std   [thesis]"]
    for name in CLASSES:
        pairs = paired(rows, name)
        lines.append(f"{name} weather ({len(pairs)} paired missions)")
        for method in ("pco", "mlp+pcmco"):
            thesis = THESIS_TABLE_5_1[(name, method)]
            ref = (f"[{thesis[0]} / {thesis[1]} / {thesis[2]}, "
                   f"{thesis[3]} / {thesis[4]} / {thesis[5]}]")
            if not pairs:
                lines.append(f"  {METHOD_NAMES[method]:<12} -   {ref}")
                continue
            d = _stats([float(p[method]["distance"]) for p in pairs.values()])
            i = _stats([float(p[method]["interventions"]) for p in pairs.values()])
            lines.append(f"  {METHOD_NAMES[method]:<12} {d[0]:.0f} / {d[1]:.0f} / "
                         f"{d[2]:.0f}, {i[0]:.2f} / {i[1]:.1f} / {i[2]:.2f}   {ref}")
    lines += ["", "Table 5.2 layout: paired t-test on distance, chi-square on "
              "interventions   [thesis]"]
    for name in CLASSES:
        pairs = paired(rows, name)
        t, chi = statistics(pairs) if pairs else ("t n/a", "chi2 n/a")
        ref = THESIS_TABLE_5_2[name]
        lines.append(f"  {name:<10} {t}; {chi}   [t = {ref[0]}, p = {ref[1]}; "
                     f"chi2 = {ref[2]}, p = {ref[3]}]")
    failed = [row for row in rows if _number(row["distance"]) is None]
    if failed:
        lines.append(f"\n{len(failed)} solve(s) returned no walk (left out of the tables)")
    if fronts:
        lines += ["", "Pareto fronts (multicriteria/pareto, MLP-predicted interventions)"]
        for front in fronts:
            points = ", ".join(f"{d:.0f} m / {e:.2f}" for d, e in front["points"])
            lines.append(f"  {front['label']}: {len(front['points'])} points "
                         f"({front['status']}): {points}")
    return lines


def plot(rows: list[dict[str, Any]], fronts: list[dict[str, Any]],
         out: Path) -> list[Path]:
    """``multicriteria.png`` (mean distance and interventions per class and method) and
    ``multicriteria-fronts.png``; none without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return []
    written = []
    figure, axes = plt.subplots(1, 2, figsize=(10, 4))
    x = np.arange(len(CLASSES))
    for offset, method in ((-0.2, "pco"), (0.2, "mlp+pcmco")):
        dist, interv = [], []
        for name in CLASSES:
            pairs = paired(rows, name)
            dist.append(np.mean([float(p[method]["distance"]) for p in pairs.values()])
                        if pairs else 0.0)
            interv.append(np.mean([float(p[method]["interventions"])
                                   for p in pairs.values()]) if pairs else 0.0)
        axes[0].bar(x + offset, dist, 0.4, label=METHOD_NAMES[method])
        axes[1].bar(x + offset, interv, 0.4, label=METHOD_NAMES[method])
    for axis, title in ((axes[0], "mean distance (m)"), (axes[1], "mean interventions")):
        axis.set_xticks(x, CLASSES)
        axis.set_title(title)
        axis.legend()
    written.append(save_figure(plt, figure, out / "multicriteria.png", dpi=100))
    if fronts:
        figure, axis = plt.subplots(figsize=(6, 4))
        for front in fronts:
            if front["points"]:
                d, e = zip(*sorted(front["points"]), strict=True)
                axis.plot(d, e, marker="o", label=front["label"])
        axis.set_xlabel("distance (m)")
        axis.set_ylabel("expected interventions (MLP)")
        axis.set_title("Pareto fronts")
        axis.legend()
        written.append(save_figure(plt, figure, out / "multicriteria-fronts.png", dpi=100))
    return written
