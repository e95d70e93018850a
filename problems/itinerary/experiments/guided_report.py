"""The report of ``maneuver bench itinerary --guided`` (:mod:`.guided_bench`): per
graph, variant and ``|M|`` the instances proven optimal, mean visits and seconds
(GCN inference counted), beside the thesis' Tables 3.2-3.3 and 3.5-3.6 (§3.2.4,
§3.3.5, §4.2); the verdict of where guidance pays; the exact variants' agreement;
the PNG.

Rows are those of ``guided.csv`` (strings when read back).
"""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from maneuver.plotting import finish_axes, pyplot_or_none, save_figure
from maneuver.problems.itinerary.experiments.guided_plan import VARIANT_OF
from maneuver.problems.itinerary.experiments.table_cells import format_count
from maneuver.problems.itinerary.experiments.thesis_figures import (
    GUIDED_GRAPHS,
    TABLE_3_2,
    TABLE_3_3,
    THESIS_BNB_TABLES,
)
from maneuver.result import Status

__all__ = ["GraphModels", "disagreements", "plot", "print_report", "summarize", "verdicts"]

SECTION_TITLES = {
    "bnb": "B&B (thesis Tables 3.5-3.6 layout): avg nodes and seconds of proven optima",
    "flow": "flow model with and without probing (thesis Tables 3.2-3.3 layout)",
    "astar": "A* with MST h vs A* with a learned h (thesis §3.3.5, §4.2)",
}
#: Our best non-learned variant of each section: what a learned one must beat.
BEST_PLAIN = {"bnb": "bnb+nn2opt", "flow": "flow+nn2opt", "astar": "astar"}


@dataclass
class GraphModels:
    """The per-graph models of one graph and what the report says of them."""

    next_path: Path
    value_path: Path
    data_examples: int
    data_seconds: float
    dropped_from_training: int
    overlap: int
    notes: list[str]
    next_accuracy: float
    value_loss: float
    train_seconds: dict[str, float]
    validation: Any


# -- analysis ---------------------------------------------------------------------------

def summarize(rows: list[dict[str, Any]]) -> dict[tuple[str, str, int], dict[str, Any]]:
    """Per (graph, variant, k): solved (proven optimal), count, mean seconds/visits of
    proven solves, and for A* the mean relative excess of the cost found."""
    optimum: dict[tuple[str, int, int], float] = {}
    for row in rows:
        if row["status"] == Status.OPTIMAL.value:
            optimum[(row["graph"], int(row["k"]), int(row["instance"]))] = float(row["objective"])
    groups: dict[tuple[str, str, int], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(row["graph"], row["variant"], int(row["k"]))].append(row)
    summary = {}
    for key, members in groups.items():
        proven = [r for r in members if r["status"] == Status.OPTIMAL.value]
        found = [r for r in members if r["objective"] not in ("", None)]
        excess = []
        for r in found:
            best = optimum.get((r["graph"], int(r["k"]), int(r["instance"])))
            if best is not None and best > 0:
                excess.append(float(r["objective"]) / best - 1)
        chosen = proven if key[1] not in ("astar+gcn", "astar+gcn-agnostic") else found
        seconds = [float(r["seconds"]) for r in chosen]
        visits = [float(r["visits"]) for r in chosen if r["visits"] not in ("", None)]
        summary[key] = {
            "count": len(members), "solved": len(proven), "found": len(found),
            "mean_seconds": statistics.fmean(seconds) if seconds else None,
            "mean_visits": statistics.fmean(visits) if visits else None,
            "mean_excess": statistics.fmean(excess) if excess else None,
            "optimal_found": sum(1 for e in excess if e <= 1e-9),
            "total_seconds": sum(float(r["seconds"]) for r in members),
        }
    return summary


def disagreements(rows: list[dict[str, Any]]) -> list[str]:
    """Instances on which two proven-optimal variants report different costs."""
    seen: dict[tuple[str, int, int], tuple[str, float]] = {}
    problems = []
    for row in rows:
        if row["status"] != Status.OPTIMAL.value:
            continue
        key = (row["graph"], int(row["k"]), int(row["instance"]))
        value = float(row["objective"])
        if key in seen and not math.isclose(value, seen[key][1], rel_tol=1e-7, abs_tol=1e-6):
            problems.append(f"{key}: {row['variant']} says {value}, {seen[key][0]} says "
                            f"{seen[key][1]}")
        seen.setdefault(key, (row["variant"], value))
    return problems


# -- the report -------------------------------------------------------------------------

def _seconds(value: float | None) -> str:
    if value is None:
        return "-"
    return f"{value * 1000:.1f}ms" if value < 1 else f"{value:.2f}s"


def _thesis(value: object) -> str:
    if value is None:
        return "-"
    return f"{value:g}s" if isinstance(value, float | int) else str(value)


def print_report(summary: dict, graphs: list[str], counts: list[int], variants: list[str],
                 models: dict[str, GraphModels], accuracy: dict[str, dict[str, float]],
                 skipped: list[str], out: Any) -> None:
    """Every section, ours beside the thesis, then the verdicts."""
    width = 11
    for line in skipped:
        print(line, file=out)
    print("\nOffline phase (per-graph models; benchmark instances of another seed)", file=out)
    for name in graphs:
        m = models.get(name)
        if m is None:
            continue
        acc = accuracy.get(name, {})
        print(f"  {name}: {m.data_examples} training examples ({m.data_seconds:.0f} s to "
              f"make; {m.dropped_from_training} equal to a benchmark instance removed before "
              f"training), benchmark instances found in the training data: {m.overlap}",
              file=out)
        parts = [f"{label} {value:.1%}" for label, value in acc.items()
                 if not math.isnan(value)]
        trained = ", ".join(f"{h} {s:.0f} s" for h, s in m.train_seconds.items())
        print(f"    next-mandatory validation accuracy: {', '.join(parts) or '-'}"
              f" (thesis G3 91%, G4 89%); training {trained or 'reused'}", file=out)
    for section in ("bnb", "flow", "astar"):
        names = [v for v in variants if VARIANT_OF[v].section == section]
        if not names:
            continue
        print(f"\n{SECTION_TITLES[section]}", file=out)
        for graph in graphs:
            thesis_name = GUIDED_GRAPHS.get(graph)
            print(f"{graph}" + (f" (thesis {thesis_name})" if thesis_name else "")
                  + "   |M| ->" + "".join(f"{k:>{width}}" for k in counts), file=out)
            for variant in names:
                cells = [summary.get((graph, variant, k)) for k in counts]
                if not any(cells):
                    continue
                _print_variant(section, variant, cells, width, out)
            if section in ("bnb", "astar") and thesis_name in THESIS_BNB_TABLES:
                table = THESIS_BNB_TABLES[thesis_name]
                for row, (visits, secs) in table.items():
                    if (row == "A*, h=MST") != (section == "astar"):
                        continue
                    by_k = dict(zip((5, 7, 9, 11, 12), zip(visits, secs, strict=True),
                                    strict=True))
                    unit = "states" if section == "astar" else "nodes"
                    print(f"  {'thesis ' + row + ' ' + unit:<26}"
                          + "".join(f"{by_k[k][0] if k in by_k else '':>{width}}"
                                    for k in counts), file=out)
                    print(f"  {'thesis ' + row + ' time':<26}"
                          + "".join(f"{_thesis(by_k[k][1]) if k in by_k else '':>{width}}"
                                    for k in counts), file=out)
        if section == "flow":
            print("  thesis Table 3.2 (CP vs GCN+CP, 3 s time-out, instances solved of "
                  "|M| = 3/5/7/9):", file=out)
            for bench, rows in TABLE_3_2.items():
                print(f"    {bench}: " + "; ".join(f"{r} {'/'.join(map(str, v))}"
                                               for r, v in rows.items()), file=out)
            print("  thesis Table 3.3 (B1 / B2): " + "; ".join(
                f"{what}: " + ", ".join(f"{r} {'/'.join(map(str, v))}" for r, v in rows.items())
                for what, rows in TABLE_3_3.items()), file=out)
    for line in verdicts(summary, graphs, counts, variants):
        print(line, file=out)


def _print_variant(section: str, variant: str, cells: list, width: int, out: Any) -> None:
    def fmt(cell: dict | None, what: str) -> str:
        if cell is None:
            return ""
        if what == "solved":
            return f"{cell['solved']}/{cell['count']}"
        if what == "visits":
            return format_count(cell["mean_visits"])
        if what == "excess":
            return "-" if cell["mean_excess"] is None else f"+{cell['mean_excess']:.1%}"
        return _seconds(cell["mean_seconds"])

    learned_astar = section == "astar" and "gcn" in variant
    lines = [("proven/run", "solved")] if not learned_astar else [("cost vs opt", "excess")]
    lines += [("states" if section == "astar" else "MIP nodes" if section == "flow"
               else "nodes", "visits"), ("time", "seconds")]
    print(f"  {variant}", file=out)
    for label, what in lines:
        print(f"    {label:<24}" + "".join(f"{fmt(c, what):>{width}}" for c in cells), file=out)


def _compare(pairs: list[tuple[dict, dict]]) -> tuple[str, bool | None]:
    """``(text, pays)`` of a learned variant against another over the same |M|:
    proven counts, total seconds, node ratio; pays when it proves more, or as many
    at least 10% faster (``None``: no clear difference)."""
    ours_solved = sum(a["solved"] for a, _ in pairs)
    theirs_solved = sum(b["solved"] for _, b in pairs)
    ours = sum(a["total_seconds"] for a, _ in pairs)
    theirs = sum(b["total_seconds"] for _, b in pairs)
    both = [(a["mean_visits"], b["mean_visits"]) for a, b in pairs
            if a["mean_visits"] is not None and b["mean_visits"] is not None]
    ratio = sum(b for _, b in both) / sum(a for a, _ in both) \
        if both and sum(a for a, _ in both) > 0 else None
    if ratio is None:
        nodes = ""
    elif abs(ratio - 1) < 0.01:
        nodes = ", same nodes"
    else:
        nodes = f", {ratio:.2f}x fewer nodes" if ratio > 1 else f", {1 / ratio:.2f}x more nodes"
    text = f"proven {ours_solved} vs {theirs_solved}, {ours:.2f} s vs {theirs:.2f} s{nodes}"
    if ours_solved != theirs_solved:
        return text, ours_solved > theirs_solved
    if ours < 0.9 * theirs:
        return text, True
    if ours > 1.1 * theirs:
        return text, False
    return text, None


VERDICT_WORDS = {True: "PAYS", False: "does NOT pay", None: "no clear difference (within 10%)"}
#: The unguided variant of each section (the thesis' baseline).
PLAIN = {"bnb": "bnb-plain", "flow": "flow", "astar": "astar"}


def verdicts(summary: dict, graphs: list[str], counts: list[int],
             variants: list[str]) -> list[str]:
    """Where guidance pays and where it does not: each learned variant against the
    unguided one of its section (the thesis' comparison) and against the best
    non-learned one (the verdict), over the |M| both measured, inference counted."""
    lines = ["\nWhere guidance pays (learned variant vs the unguided one, then vs our best "
             "non-learned one; same instances, totals over |M|, GCN inference counted):"]
    for variant in variants:
        spec = VARIANT_OF[variant]
        if spec.model is None:
            continue
        for graph in graphs:
            if spec.section == "astar":
                base = PLAIN["astar"]
                pairs = [(summary.get((graph, variant, k)), summary.get((graph, base, k)))
                         for k in counts]
                pairs = [(a, b) for a, b in pairs if a and b]
                if not pairs:
                    continue
                excess = [a["mean_excess"] for a, _ in pairs if a["mean_excess"] is not None]
                if not excess:
                    lines.append(f"  {variant} on {graph}: no walk found")
                    continue
                ours = sum(a["total_seconds"] for a, _ in pairs)
                theirs = sum(b["total_seconds"] for _, b in pairs)
                found = sum(a["optimal_found"] for a, _ in pairs)
                runs = sum(a["count"] for a, _ in pairs)
                pays = ours < 0.9 * theirs and found == runs
                lines.append(
                    f"  {variant} on {graph}: optimal cost on {found}/{runs} (never proven), "
                    f"mean excess {statistics.fmean(excess):+.2%}, {ours:.2f} s vs "
                    f"{theirs:.2f} s for {base} (proven optimal): "
                    + ("PAYS" if pays else "does NOT pay"))
                continue
            parts = []
            verdict: bool | None = None
            for base in dict.fromkeys((PLAIN[spec.section], BEST_PLAIN[spec.section])):
                if base not in variants:
                    continue
                pairs = [(summary.get((graph, variant, k)), summary.get((graph, base, k)))
                         for k in counts]
                pairs = [(a, b) for a, b in pairs if a and b]
                if pairs:
                    text, verdict = _compare(pairs)
                    parts.append(f"vs {base}: {text}")
            if parts:
                lines.append(f"  {variant} on {graph}: " + "; ".join(parts) + " -> "
                             + VERDICT_WORDS[verdict]
                             + f" (against {parts[-1].split(':')[0][3:]})")
    if len(lines) == 1:
        lines.append("  (no learned variant measured)")
    return lines


def plot(summary: dict, graphs: list[str], variants: list[str], path: Path) -> Path | None:
    """Mean seconds per |M| per variant, one panel per section (``None`` without
    matplotlib or data)."""
    plt = pyplot_or_none()
    if plt is None or not summary:
        return None
    sections = [s for s in ("bnb", "flow", "astar")
                if any(VARIANT_OF[v].section == s for v in variants)]
    figure, axes = plt.subplots(1, len(sections), figsize=(5 * len(sections), 4.2),
                                squeeze=False)
    for axis, section in zip(axes[0], sections, strict=True):
        for variant in variants:
            if VARIANT_OF[variant].section != section:
                continue
            for graph in graphs:
                points = sorted((k, e["mean_seconds"]) for (g, v, k), e in summary.items()
                                if g == graph and v == variant and e["mean_seconds"])
                if points:
                    axis.plot([p[0] for p in points], [p[1] for p in points], marker="o",
                              linestyle="-" if graph == graphs[0] else "--",
                              label=f"{variant} ({graph})")
        axis.set_yscale("log")
        axis.set_xlabel("mandatory nodes |M|")
        axis.set_ylabel("mean seconds (inference included)")
        axis.set_title(section)
        finish_axes(axis, log=True, legend_size=6)
    save_figure(plt, figure, path, dpi=110)
    return path
