"""A fixed schedule of controllables written as an R-TDC strategy (Definition 4).

A strongly controllable DTNU (:mod:`~maneuver.problems.dtnu.solvers.strong`) is solved by
one schedule whatever nature does.  As a strategy: a chain of nodes, one per
distinct scheduled time, each waiting until the next time; every set of
uncontrollables that may occur in a wait leads to the same next node (the
strategy is a DAG: ``2^k`` child entries, one node).  After the last time, one
wait long enough for every uncontrollable still pending, then an empty leaf, as
for the "free" leaves of the search.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable
from fractions import Fraction

from maneuver.plugins.backends.temporal.time_values import Time
from maneuver.problems.dtnu.solvers.state import Bound, CompiledDtnu, finite
from maneuver.problems.dtnu.strategies.tree import StrategyNode

#: Uncontrollables that may occur in one wait, past which the strategy is not
#: written (``2^k`` child entries); the caller then falls back to the search.
MAX_OUTCOME_SET = 12



def fixed_schedule_strategy(compiled: CompiledDtnu,
                            schedule: dict[int, Bound]) -> StrategyNode | None:
    """The strategy executing ``schedule`` (controllable index -> time in internal
    units), or ``None`` when a wait could see more than :data:`MAX_OUTCOME_SET`
    uncontrollables."""
    names, to_time = compiled.names, compiled.to_time
    windows: dict[int, tuple[Bound, Bound]] = {}
    for u, activator in compiled.link_activator.items():
        pieces = compiled.link_intervals[u]
        windows[u] = (schedule[activator] + pieces[0][0], schedule[activator] + pieces[-1][1])
    times = sorted(set(schedule.values()))
    start = compiled.start_time
    if not times or times[0] > start:
        times = [start, *times]
    latest = max((high for _, high in windows.values()), default=start)
    # A last wait for what may still occur after the last time, when that is bounded.
    finite_end = finite(latest) and latest >= times[-1]
    ends: list[Bound | None] = [*times[1:], (latest + 1) if finite_end else None]

    def possible(begin: Bound, end: Bound) -> list[int]:
        return sorted(u for u, (low, high) in windows.items()
                      if schedule[compiled.link_activator[u]] <= begin
                      and low < end and high >= begin)

    nodes: list[StrategyNode] = []
    seen_in_wait: list[list[int]] = []
    for begin, end in zip(times, ends, strict=True):
        at = tuple(names[a] for a in sorted(schedule) if schedule[a] == begin)
        if end is None:
            nodes.append(StrategyNode(start=_exact(to_time, begin), schedule=at,
                                      leaf_schedule={}))
            continue
        nodes.append(StrategyNode(start=_exact(to_time, begin), schedule=at,
                                  end=_exact(to_time, end)))
        seen_in_wait.append(possible(begin, end))
        if len(seen_in_wait[-1]) > MAX_OUTCOME_SET:
            return None
    if finite_end:
        nodes.append(StrategyNode(start=_exact(to_time, ends[-1]), leaf_schedule={}))
    for node, nxt, seen in zip(nodes, nodes[1:], seen_in_wait, strict=False):
        for size in range(len(seen) + 1):
            for subset in itertools.combinations(seen, size):
                node.children[frozenset(names[u] for u in subset)] = nxt
    return nodes[0]


def _exact(to_time: Callable[[Bound], Time], value: Bound) -> Fraction:
    """Internal units (an int or, after counterexamples, a Fraction) to a time."""
    time = to_time(value)
    assert isinstance(time, Fraction)
    return time
