"""The report of ``maneuver bench dtnu --guided`` (:mod:`.guided_bench`): curves of
instances decided vs allocated time with the MPNN's time counted (thesis Figures
6.7-6.10 layout), the share of solve time spent in the MPNN, gains beside the
thesis', our headline (``met`` / ``missed``), the verdict check, the
architecture table (Figure 6.10) and the perroquet timings (§6.3), and the PNGs.

Rows are those of ``dtnu-guided.csv`` (strings when read back: numbers go through
:func:`_float`).
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from maneuver.plotting import finish_axes, pyplot_or_none, save_figure
from maneuver.problems.dtnu.experiments.benchmark_data import curve_grid, outcome_counts
from maneuver.problems.dtnu.experiments.generated_benchmarks import (
    is_dynamic,
    is_generated,
    thesis_name,
)
from maneuver.problems.dtnu.experiments.guided_plan import (
    ARCHITECTURE_BENCHMARK,
    REFERENCE,
    SEARCH_ONLY,
    GuidedPlan,
    TrainedArchitecture,
    architecture_label,
    mpnn_label,
)
from maneuver.problems.dtnu.experiments.hard_core import hard_core_lines
from maneuver.problems.dtnu.experiments.thesis_figures import (
    BENCHMARKS,
    FIGURE_6_10,
    GUIDED_TARGET_BENCHMARKS,
    GUIDED_TARGET_GAIN,
    GUIDED_TARGET_SAMPLE,
    GUIDED_TARGET_SECONDS,
    MPNN_DEPTHS_REPORTED,
    MPNN_TRAINING_CONTROLLABLES,
    PERROQUET_REMARKS,
    PERROQUET_SECONDS,
    THESIS_SOLVER_OF_STACK,
)
from maneuver.problems.dtnu.status import DECIDED, DtnuStatus

__all__ = ["Disagreement", "architecture_report", "benchmark_report", "by_stack",
           "decided_within", "headline", "inference_share", "perroquet_report", "plot",
           "target_met", "verdict_disagreements"]

WIDTH = 38  # the stack column of the report


# -- analysis --------------------------------------------------------------------------


def _float(value: Any) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return 0.0


def decided_within(rows: Iterable[dict[str, Any]], seconds: float) -> int:
    """Instances decided (strategy or proof) in at most ``seconds``, inference counted."""
    return sum(1 for r in rows if r["status"] in DECIDED and _float(r["seconds"]) <= seconds)


def inference_share(rows: Sequence[dict[str, Any]]) -> tuple[float, float, int]:
    """``(forward-pass share, encoding share, solves the MPNN guided)`` of these rows'
    solve seconds."""
    total = sum(_float(r["seconds"]) for r in rows)
    inference = sum(_float(r["inference_seconds"]) for r in rows)
    encoding = sum(_float(r["encoding_seconds"]) for r in rows)
    used = sum(1 for r in rows if _float(r["guided_nodes"]) > 0)
    if total <= 0:
        return 0.0, 0.0, used
    return inference / total, encoding / total, used


@dataclass(frozen=True)
class Disagreement:
    """An instance ``dtnu/ts`` and a guided variant both decided, differently."""

    section: str
    benchmark: str
    instance: int
    reference_stack: str
    reference: str
    stack: str
    status: str
    message: str

    def line(self) -> str:
        return (f"VERDICT DISAGREEMENT {self.benchmark} #{self.instance}: "
                f"{self.reference_stack} {self.reference}, {self.stack} {self.status} "
                f"({self.message or 'no message'})")


def verdict_disagreements(rows: Iterable[dict[str, Any]]
                          ) -> tuple[dict[str, int], list[Disagreement]]:
    """Instances decided by both ``dtnu/ts`` and each guided variant (by variant), and
    those where the verdicts differ: the child order never changes what is proved, so
    any such instance is a bug.  A variant without the strong check is compared with
    ``dtnu/ts`` without it."""
    groups: dict[tuple[str, str, int], list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[(row["section"], row["benchmark"], int(row["instance"]))].append(row)
    both: dict[str, int] = defaultdict(int)
    found = []
    for (section, benchmark, instance), members in sorted(groups.items()):
        decided = {r["stack"]: r for r in members if r["status"] in DECIDED}
        for row in members:
            if str(row["depth"]) == "" or row["stack"] not in decided:
                continue
            name = REFERENCE + SEARCH_ONLY if row["stack"].endswith(SEARCH_ONLY) else REFERENCE
            reference = decided.get(name)
            if reference is None:
                continue
            both[row["stack"]] += 1
            if row["status"] != reference["status"]:
                found.append(Disagreement(section, benchmark, instance, name,
                                          reference["status"], row["stack"], row["status"],
                                          row["message"]))
    return dict(both), found


def _gain(ours: int, base: int) -> str:
    return f"{(ours - base) / base * 100:+.0f}%" if base else "n/a (baseline 0)"


def target_met(guided: int, reference: int) -> bool:
    """At least :data:`GUIDED_TARGET_GAIN` more decided than the reference (and one)."""
    return guided > 0 and guided >= (1 + GUIDED_TARGET_GAIN) * reference - 1e-9


def headline(by_benchmark: dict[str, dict[str, list[dict[str, Any]]]], plan: GuidedPlan,
             names: Sequence[str]) -> list[str]:
    """Our target on B2 and B3: ``met`` when the best MPNN-TS-X decides at
    least 20% more than ``dtnu/ts`` within 10 s on both."""
    head = (f"headline: MPNN-TS decides >= {GUIDED_TARGET_GAIN:.0%} more "
            f"instances than {REFERENCE} within {GUIDED_TARGET_SECONDS:g} s on "
            f"{' and '.join(GUIDED_TARGET_BENCHMARKS)} (samples of {GUIDED_TARGET_SAMPLE})")
    if plan.time_limit < GUIDED_TARGET_SECONDS:
        return [f"{head}: not computed (time-out {plan.time_limit:g} s < "
                f"{GUIDED_TARGET_SECONDS:g} s)"]
    if REFERENCE not in plan.baselines:
        return [f"{head}: not computed ({REFERENCE} not among --baselines)"]
    lines, verdicts = [head + ":"], []
    for name in GUIDED_TARGET_BENCHMARKS:
        if name not in names:
            lines.append(f"  {name}: not measured (--benchmarks"
                         f"{_drawn_instead(names)})")
            verdicts.append(None)
            continue
        stacks = by_benchmark[name]
        reference = decided_within(stacks.get(REFERENCE, []), GUIDED_TARGET_SECONDS)
        best = max(plan.depths, key=lambda d: decided_within(stacks.get(mpnn_label(d), []),
                                                             GUIDED_TARGET_SECONDS))
        guided = decided_within(stacks.get(mpnn_label(best), []), GUIDED_TARGET_SECONDS)
        total = len({int(r["instance"]) for rows in stacks.values() for r in rows})
        met = target_met(guided, reference)
        verdicts.append(met)
        small = (f" (sample of {total} < {GUIDED_TARGET_SAMPLE}: indicative)"
                 if total < GUIDED_TARGET_SAMPLE else "")
        lines.append(f"  {name}: best {mpnn_label(best)} {guided} vs {REFERENCE} {reference} "
                     f"of {total} ({_gain(guided, reference)}) -> "
                     f"{'met' if met else 'missed'}{small}")
    if all(v is not None for v in verdicts):
        lines.append(f"  -> {'met' if all(verdicts) else 'missed'}")
    else:
        lines.append("  -> not computed on every benchmark of the target")
    return lines


def _draw_line(name: str, stacks: dict[str, list[dict[str, Any]]]) -> list[str]:
    """For ``--dynamic-only``: how many draws the strong check rejected (thesis §2.6)."""
    if not is_dynamic(name):
        return []
    from maneuver.problems.dtnu.experiments.dynamic_benchmarks import draw_counts

    seeds = {str(r["seed"]) for rows in stacks.values() for r in rows}
    counts = draw_counts(name, int(next(iter(seeds)))) if len(seeds) == 1 else None
    return [] if counts is None else [f"  {counts.line()}"]


def _drawn_instead(names: Sequence[str]) -> str:
    """What the headline's benchmarks were replaced by, if by drawn DTNUs."""
    if any(map(is_dynamic, names)):
        return ", --dynamic-only DTNUs"
    return ", --generate stand-ins" if any(map(is_generated, names)) else ""


def _cells(values: Iterable[object], width: int = 7) -> str:
    return "".join(f"{'-' if v is None else v!s:>{width}}" for v in values)


def _share(rows: Sequence[dict[str, Any]]) -> str:
    inference, encoding, used = inference_share(rows)
    within, _, _ = inference_share([r for r in rows if _float(r["guided_nodes"]) > 0])
    passes = sum(_float(r["forward_passes"]) for r in rows)
    per_pass = (f"{1000 * sum(_float(r['inference_seconds']) for r in rows) / passes:.2f}"
                if passes else "-")
    return f"{used:>7}{inference:>8.1%}{encoding:>8.1%}{within:>8.1%}{per_pass:>8}"


def benchmark_report(name: str, stacks: dict[str, list[dict[str, Any]]], plan: GuidedPlan,
                     figure: str | None = None) -> list[str]:
    """One benchmark's outcome counts, curves (inference counted), the MPNN's share of
    solve time, gains beside the thesis', and the verdict check."""
    generated = is_generated(name)
    thesis = BENCHMARKS[thesis_name(name)]
    timeout = plan.time_limit
    total = len({int(r["instance"]) for rows in stacks.values() for r in rows})
    seen = (f"generated by the training data's generator (§6.2.5) with {thesis.name}'s "
            "sizes, other seeds, kept only when proven not strongly controllable"
            if is_dynamic(name) else
            f"generated by the training data's generator (§6.2.5) with {thesis.name}'s "
            "sizes, other seeds" if generated else
            f"{thesis.file}, never seen in training: the MPNN is trained on generated "
            "DTNUs only (§6.2.5)")
    if figure is None:
        scale = f"thesis {thesis.figure}: {thesis.instances} instances, {thesis.timeout:g} s"
    else:  # Figure 6.10: its own benchmark, B2's sizes
        scale = (f"thesis {figure}: {FIGURE_6_10['instances']} DTNUs like {thesis.name}, "
                 f"{FIGURE_6_10['timeout']:g} s")
    lines = [f"\n{name} ({seen}), {total} instances, time-out {timeout:g} s ({scale})",
             *_draw_line(name, stacks),
             f"{'stack':<{WIDTH}}{'strategy':>9}{'not R-TDC':>10}{'time-out':>9}"
             f"{'error':>6}{'late':>5}{'guided':>7}{'infer.':>8}{'encode':>8}{'in g.':>8}"
             f"{'ms/pass':>8}"]
    for stack, members in stacks.items():
        c = outcome_counts(members)
        label = f"{stack} ({THESIS_SOLVER_OF_STACK[stack]})" \
            if stack in THESIS_SOLVER_OF_STACK else stack
        lines.append(f"{label:<{WIDTH}}{c['strategy']:>9}{c['not_rtdc']:>10}"
                     f"{c['timeout']:>9}{c['error']:>6}{c['late']:>5}{_share(members)}")
    lines.append("  guided: solves in which the MPNN ordered a d-OR node (the others were "
                 "answered by the strong check, or never branched); infer./encode: share of "
                 "all solve seconds in forward passes / graph encoding; in g.: forward-pass "
                 "share of the guided solves' seconds; ms/pass: milliseconds per forward "
                 "pass (one graph)")
    grid = curve_grid(timeout)
    lines.append(f"instances decided within allocated time t, MPNN time included "
                 f"(thesis {figure or thesis.figure} layout)")
    lines.append(f"{'t (s)':<{WIDTH}}" + _cells(f"{t:g}" for t in grid))
    for stack, members in stacks.items():
        lines.append(f"{stack:<{WIDTH}}" + _cells(decided_within(members, t) for t in grid))
    if figure is None:
        of_files = f" ({thesis.file})" if generated else ""
        depth = MPNN_DEPTHS_REPORTED.get(thesis.name, thesis.best_mpnn_depth)
        lines.append(f"  thesis{of_files}: best depth X = {depth}; MPNN-TS-{depth} solves "
                     f"{thesis.mpnn_gain_percent:+.0f}% instances over its TS at "
                     f"{thesis.timeout:g} s (l. 2577); its MPNN was trained on DTNUs of "
                     f"{MPNN_TRAINING_CONTROLLABLES[0]}-{MPNN_TRAINING_CONTROLLABLES[1]} "
                     "controllables")
        counts = thesis.solved_at_timeout()
        if counts:
            lines.append(f"  thesis{of_files} at {thesis.timeout:g} s: " + ", ".join(
                f"{solver} {count}" for solver, count in counts.items()))
        guided = [s for s in stacks if s not in plan.baselines]
        for base in ("dtnu/ts-plain", REFERENCE):
            if base not in stacks:
                continue
            base_count = decided_within(stacks[base], timeout)
            gains = ", ".join(f"{s} {_gain(decided_within(stacks[s], timeout), base_count)}"
                              for s in guided)
            lines.append(f"  gain over {base} at {timeout:g} s: {gains}"
                         + (" (the thesis' TS: compare with its gain above)"
                            if base == "dtnu/ts-plain" else ""))
    both, disagreements = verdict_disagreements(r for rows in stacks.values() for r in rows)
    checked = ", ".join(f"{s} {n}" for s, n in both.items()) or "none"
    lines.append(f"  verdicts: instances decided by both {REFERENCE} and the guided stack: "
                 f"{checked}; disagreements: {len(disagreements)}")
    lines.extend(f"  {d.line()}" for d in disagreements)
    lines.extend(hard_core_lines(name, stacks))
    return lines


def architecture_report(stacks: dict[str, list[dict[str, Any]]], plan: GuidedPlan,
                        trained: Sequence[TrainedArchitecture]) -> list[str]:
    """Figure 6.10: training summary and decided counts per architecture."""
    lines = benchmark_report(next(iter({r["benchmark"] for rows in stacks.values()
                                        for r in rows}), ARCHITECTURE_BENCHMARK),
                             stacks, plan, figure="Figure 6.10")
    lines[0] = "\narchitecture comparison (thesis Figure 6.10), " + lines[0].lstrip("\n")
    lines.append(f"{'network':<{WIDTH}}{'thesis':>10}{'epochs':>8}{'seconds':>9}{'node acc':>10}"
                 f"{'top-1':>8}  {'decided at ' + format(plan.time_limit, 'g') + ' s':>16}")
    grid = curve_grid(plan.time_limit)
    for model in trained:
        label = architecture_label(plan, model.architecture)
        decided = decided_within(stacks.get(label, []), grid[-1])
        lines.append(f"{label:<{WIDTH}}{model.architecture.thesis_label:>10}{model.epochs:>8}"
                     f"{model.seconds:>9.0f}{model.node_accuracy:>10.1%}"
                     f"{model.top1_accuracy:>8.1%}  {decided:>16}")
    lines.extend(f"  thesis: {text}" for text in FIGURE_6_10["lines"])  # type: ignore[union-attr]
    return lines


def perroquet_report(rows: Sequence[dict[str, Any]], plan: GuidedPlan) -> list[str]:
    """§6.3: seconds per pair count, each stack, beside the thesis' MPNN-TS."""
    pairs = list(plan.perroquet_pairs)
    stacks = list(dict.fromkeys(r["stack"] for r in rows))
    lines = [f"\nperroquet (thesis §6.3; delta 10, Delta1 25, Delta2 65, Dmax = Hmax = 40), "
             f"seconds per solve (validation included), time-out {plan.time_limit:g} s",
             f"{'pairs (timepoints)':<{WIDTH}}" + "".join(f"{f'{p} ({2 * p})':>12}" for p in pairs)]
    for stack in stacks:
        cells = []
        for p in pairs:
            row = next((r for r in rows if r["stack"] == stack and int(r["instance"]) == p),
                       None)
            if row is None:
                cells.append("-")
            elif row["status"] == DtnuStatus.CONTROLLABLE.value:
                guided = int(_float(row["guided_nodes"]))
                cells.append(f"{_float(row['seconds']):.3f}" + (f" g{guided}"
                                                                if row["depth"] != "" else ""))
            else:
                cells.append(str(row["status"])[:11])
        lines.append(f"{stack:<{WIDTH}}" + "".join(f"{c:>12}" for c in cells))
    thesis = [("<1.0" if 2 * p == 20 else f"{PERROQUET_SECONDS[2 * p]:g}")
              if 2 * p in PERROQUET_SECONDS else "-" for p in pairs]
    lines.append(f"{'thesis MPNN-TS':<{WIDTH}}" + "".join(f"{c:>12}" for c in thesis))
    lines.append("  gN: d-OR nodes the MPNN ordered (0: the strong check answered first)")
    lines.extend(f"  thesis: {text}" for text in PERROQUET_REMARKS)
    return lines


def plot(stacks: dict[str, list[dict[str, Any]]], timeout: float, path: Path,
         title: str) -> bool:  # False: matplotlib is missing, nothing written
    """Cumulative instances decided vs allocated time (Figures 6.7-6.10 layout)."""
    plt = pyplot_or_none()
    if plt is None:
        return False
    figure, axes = plt.subplots(figsize=(7, 4.5))
    for stack, members in stacks.items():
        seconds = sorted(_float(r["seconds"]) for r in members
                         if r["status"] in DECIDED and _float(r["seconds"]) <= timeout)
        axes.step([0.0, *seconds, timeout], [0, *range(1, len(seconds) + 1), len(seconds)],
                  where="post", label=stack)
    if timeout >= GUIDED_TARGET_SECONDS:
        axes.axvline(GUIDED_TARGET_SECONDS, color="grey", linestyle=":", linewidth=1)
    axes.set_xlim(0, timeout * 1.02)
    axes.set_ylim(bottom=0)
    axes.yaxis.get_major_locator().set_params(integer=True)
    axes.set_xlabel("allocated time per instance (s), MPNN inference included")
    axes.set_ylabel("instances decided within allocated time")
    axes.set_title(title, fontsize=10)
    finish_axes(axes)
    save_figure(plt, figure, path, dpi=120)
    return True


def by_stack(rows: Iterable[dict[str, Any]], order: Sequence[str]
              ) -> dict[str, list[dict[str, Any]]]:
    grouped: dict[str, list[dict[str, Any]]] = {stack: [] for stack in order}
    for row in rows:
        if row["stack"] in grouped:
            grouped[row["stack"]].append(row)
    return grouped
