"""The report of ``maneuver bench local-search``: thesis Table 4.2 layout (§4.3.3).

Per ``|M|``, one line per method: mean cost and seconds (thesis Table 4.2's two
columns), how often the GCN start beats the random and the nearest-neighbour
starts (its "Better Sol. found", which compares GCN+2-OPT with 2-OPT only), the
certified gap (closure MILP cut LP) of the stacks that have one, the gap to LKH-3's
cost on the same mission with how many are within 1% of it (our target for
``itinerary/local``), and how many ``local-prove`` proved optimal; the thesis'
figures for graph G1 printed beneath.  The instance graphs are not the thesis'
(same generator setting), so only trends compare, not single numbers.
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from maneuver.plotting import finish_axes, pyplot_or_none, save_figure

__all__ = ["TABLE_4_2", "Setting", "bound_violations", "plot", "report_lines", "summarize"]

#: Thesis Table 4.2 (graph G1): |M| -> row -> (mean cost, mean seconds, better share).
TABLE_4_2: dict[int, dict[str, tuple[int, int, float]]] = {
    300: {"2-OPT": (1250, 21, 0.08), "GCN+2-OPT": (1198, 14, 0.92)},
    500: {"2-OPT": (1839, 115, 0.03), "GCN+2-OPT": (1754, 58, 0.97)},
    700: {"2-OPT": (2331, 214, 0.06), "GCN+2-OPT": (2268, 98, 0.94)},
}
#: Which of our methods stands for each thesis row.
THESIS_METHOD = {"2-OPT": "2-opt/random", "GCN+2-OPT": "2-opt/gcn"}
#: The "better than" comparisons printed (method -> the methods it is compared with).
BETTER_THAN = {"2-opt/gcn": ("2-opt/random", "2-opt/nn"), "2-opt/random": ("2-opt/gcn",),
               "local/gcn": ("local",)}
REFERENCE = "lkh3"
WITHIN = 0.01
METHOD_ORDER = ("2-opt/random", "2-opt/nn", "2-opt/gcn", "default", "default-cli", "local",
                "local/gcn",
                "local-fast", "local-prove", "local-fast-prove", "default-prove", "lkh3",
                "ortools", "cpsat")
LABELS = {"lkh3": "LKH-3", "ortools": "OR-Tools", "cpsat": "CP-SAT"}


@dataclass
class Setting:
    """What the report says of the run: the graph, the missions per ``|M|``, the time
    limits, and the methods that could not run (one line each)."""

    graph_name: str
    nodes: int
    generated: bool
    missions: dict[int, int]
    time_limit: float
    prove_time_limit: float
    missing: list[str]


def _number(text: Any) -> float | None:
    try:
        value = float(text)
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _costs(rows: list[dict[str, Any]]) -> dict[tuple[int, str], dict[int, float]]:
    """(|M|, method) -> instance -> cost."""
    out: dict[tuple[int, str], dict[int, float]] = defaultdict(dict)
    for row in rows:
        cost = _number(row["cost"])
        if cost is not None:
            out[(int(row["k"]), row["method"])][int(row["instance"])] = cost
    return out


def _share(ours: dict[int, float], theirs: dict[int, float], test: Any) -> tuple[int, int]:
    both = [i for i in ours if i in theirs]
    return sum(1 for i in both if test(ours[i], theirs[i])), len(both)


def summarize(rows: list[dict[str, Any]]) -> dict[tuple[int, str], dict[str, Any]]:
    """Per (|M|, method): runs, mean cost and seconds, the comparisons, gaps, proofs."""
    costs = _costs(rows)
    groups: dict[tuple[int, str], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(int(row["k"]), row["method"])].append(row)
    summary = {}
    for (k, method), members in groups.items():
        mine = costs.get((k, method), {})
        seconds = [s for s in (_number(r["seconds"]) for r in members) if s is not None]
        gaps = [g for g in (_number(r["gap"]) for r in members) if g is not None]
        proven = [r for r in members if r["status"] == "optimal"]
        entry: dict[str, Any] = {
            "runs": len(members), "found": len(mine),
            "mean_cost": statistics.fmean(mine.values()) if mine else None,
            "mean_seconds": statistics.fmean(seconds) if seconds else None,
            "gap_mean": statistics.fmean(gaps) if gaps else None,
            "gap_max": max(gaps) if gaps else None,
            "proven": len(proven),
            "proven_seconds": statistics.fmean(float(r["seconds"]) for r in proven)
            if proven else None,
            "better": {},
        }
        for other in BETTER_THAN.get(method, ()):
            wins, total = _share(mine, costs.get((k, other), {}), lambda a, b: a < b)
            if total:
                entry["better"][other] = wins / total
        reference = costs.get((k, REFERENCE), {})
        excess = [mine[i] / reference[i] - 1 for i in mine if i in reference
                  and reference[i] > 0]
        entry["vs_reference"] = statistics.fmean(excess) if excess else None
        entry["within"] = _share(mine, reference, lambda a, b: a <= b * (1 + WITHIN))
        summary[(k, method)] = entry
    return summary


def _fmt(value: float | None, spec: str, suffix: str = "") -> str:
    return "-" if value is None else f"{value:{spec}}{suffix}"


def _seconds(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value * 1000:.1f} ms" if value < 1 else f"{value:.2f} s"


def _label(method: str) -> str:
    return LABELS.get(method, method)


HEADER = (f"  {'method':<14}{'runs':>5}{'mean cost':>11}{'mean time':>11}  {'better than':<22}"
          f"{'cert. gap mean/max':>19}{'vs LKH-3':>10}{'<=1% LKH-3':>12}  proven")


def _line(method: str, entry: dict[str, Any]) -> str:
    better = ", ".join(f"{_label(o).removeprefix('2-opt/')} {share:.0%}"
                       for o, share in entry["better"].items())
    gap = "-" if entry["gap_mean"] is None else \
        f"{entry['gap_mean']:.2%} / {entry['gap_max']:.2%}"
    within, compared = entry["within"]
    proven = "-"
    if entry["gap_mean"] is not None or entry["proven"]:  # only a bound can prove
        proven = f"{entry['proven']}/{entry['runs']}"
    if entry["proven_seconds"] is not None:
        proven += f" in {_seconds(entry['proven_seconds'])} mean"
    return (f"  {_label(method):<14}{entry['runs']:>5}{_fmt(entry['mean_cost'], '.1f'):>11}"
            f"{_seconds(entry['mean_seconds']):>11}  {better or '-':<22}{gap:>19}"
            f"{_fmt(entry['vs_reference'], '+.2%'):>10}"
            f"{f'{within}/{compared}' if compared else '-':>12}  {proven}")


def _thesis_lines(k: int) -> list[str]:
    """The thesis' Table 4.2 rows of ``|M| = k`` (none for another size)."""
    lines = []
    for row, (cost, seconds, better) in TABLE_4_2.get(k, {}).items():
        versus = "2-OPT" if row == "GCN+2-OPT" else "GCN+2-OPT"
        lines.append(f"  {'thesis ' + row:<19}{cost:>11}{f'{seconds} s':>11}  "
                     f"{versus + f' {better:.0%}':<22}(graph G1; ours: {THESIS_METHOD[row]})")
    return lines


def report_lines(rows: list[dict[str, Any]], setting: Setting) -> list[str]:
    """The text report: setting, one table per |M| with the thesis' rows, notes."""
    summary = summarize(rows)
    graph = (f"generated random graph {setting.graph_name} (weights 1-100)"
             if setting.generated else f"graph {setting.graph_name} ({setting.nodes} nodes)")
    lines = ["Local search at hundreds of mandatory nodes - thesis Table 4.2 layout (§4.3.3)",
             f"{graph}; Algorithm 1 missions; local/local-fast/OR-Tools "
             f"{setting.time_limit:g} s, local-prove {setting.prove_time_limit:g} s"]
    methods = [m for m in METHOD_ORDER if any(key[1] == m for key in summary)]
    for k in sorted({key[0] for key in summary} | set(setting.missions)):
        lines.append(f"\n|M| = {k} ({setting.missions.get(k, '?')} missions)")
        lines.append(HEADER)
        for method in methods:
            if (k, method) in summary:
                lines.append(_line(method, summary[(k, method)]))
        lines.extend(_thesis_lines(k))
    measured = {key[0] for key in summary} | set(setting.missions)
    others = [k for k in TABLE_4_2 if k not in measured]
    if others:
        lines.append("\nthesis Table 4.2 (graph G1) for the |M| not measured here:")
        for k in others:
            lines.append(f"|M| = {k}")
            lines.extend(_thesis_lines(k))
    lines.append("")
    lines.extend(setting.missing)
    lines += [
        "notes: the instance graphs are not the thesis' (same generator setting: 1000 nodes, "
        "p = 0.1, weights 1-100, Algorithm 1), so compare trends, not single numbers;",
        "  2-opt/* = solver 'local' with 2-opt moves only, no kick, no bound: run to "
        "convergence with O(1) move deltas (the thesis re-prices the whole order per move);",
        "  'better than' = share of missions with a strictly lower cost; the thesis' "
        "2-OPT share is against GCN+2-OPT, its GCN+2-OPT share against 2-OPT;",
        "  default = the default stack 'itinerary' at the local columns' limit; "
        "default-prove = the same stack at local-prove's; default-cli = 'maneuver solve "
        "GRAPH INSTANCE' in a fresh process, its time the command's wall time;",
        "  local-prove / local-fast-prove / default-prove run on the first missions of each "
        "|M| only "
        "(their mean cost is over those; their 'vs LKH-3' compares the same missions);",
        "  2-opt/gcn seconds include the GCN inference; cert. gap = (cost - bound) / cost "
        "with the closure MILP's cut LP as bound;",
        "  vs LKH-3 = mean over missions of cost / LKH-3 cost - 1 (same missions);",
        "  LKH-3 / OR-Tools / CP-SAT seconds = the library call on the terminal matrix "
        "(shortest paths excluded; LKH-3 has no time limit, OR-Tools uses all of its own, "
        "CP-SAT runs on the prove sample at local-prove's limit, one worker, and proves).",
    ]
    return lines


def bound_violations(rows: list[dict[str, Any]]) -> list[str]:
    """Missions where a certified lower bound exceeds a cost found (a bug somewhere)."""
    bounds: dict[tuple[int, int], tuple[float, str]] = {}
    costs: dict[tuple[int, int], tuple[float, str]] = {}
    for row in rows:
        key = (int(row["k"]), int(row["instance"]))
        bound, cost = _number(row["bound"]), _number(row["cost"])
        if bound is not None and (key not in bounds or bound > bounds[key][0]):
            bounds[key] = (bound, row["method"])
        if cost is not None and (key not in costs or cost < costs[key][0]):
            costs[key] = (cost, row["method"])
    problems = []
    for key, (bound, owner) in sorted(bounds.items()):
        if key in costs:
            cost, method = costs[key]
            if bound > cost + 1e-6 * max(1.0, abs(cost)):
                problems.append(f"|M|={key[0]} mission {key[1]}: {owner}'s lower bound "
                                f"{bound:g} exceeds {method}'s cost {cost:g}")
    return problems


def plot(rows: list[dict[str, Any]], path: Path) -> Path | None:
    """Mean cost and mean seconds per |M| per method, the thesis' G1 rows dashed
    (``None`` without matplotlib or rows)."""
    plt = pyplot_or_none()
    summary = summarize(rows)
    if plt is None or not summary:
        return None
    figure, (cost_axis, time_axis) = plt.subplots(1, 2, figsize=(11, 4.3))
    for colour, method in enumerate(METHOD_ORDER):  # one colour per method, both panels
        points = sorted((k, e) for (k, m), e in summary.items() if m == method)
        if not points:
            continue
        panels = ((cost_axis, "mean_cost"), (time_axis, "mean_seconds"))
        for axis, field in panels[1:] if method.endswith("-prove") else panels:
            shown = [(k, e[field]) for k, e in points if e[field] is not None]
            if shown:
                label = _label(method) + (" (first missions)" if method.endswith("-prove")
                                          else "")
                axis.plot([p[0] for p in shown], [p[1] for p in shown], marker="o",
                          color=f"C{colour}", label=label)
    ks = sorted(k for k in TABLE_4_2 if any(key[0] == k for key in summary))
    for row, style in (("2-OPT", "--"), ("GCN+2-OPT", ":")) if ks else ():
        for axis, index in ((cost_axis, 0), (time_axis, 1)):
            axis.plot(ks, [TABLE_4_2[k][row][index] for k in ks], linestyle=style,
                      marker="x", color="black", label=f"thesis {row} (G1)")
    cost_axis.set_ylabel("mean cost")
    time_axis.set_ylabel("mean seconds per mission")
    time_axis.set_yscale("log")
    for axis in (cost_axis, time_axis):
        axis.set_xlabel("mandatory nodes |M|")
        finish_axes(axis, log=True, legend_size=7)
    figure.suptitle("local search, thesis Table 4.2 layout")
    save_figure(plt, figure, path, dpi=110)
    return path
