"""Which shortest-path table a mission's solve uses, within its budget (thesis §3.3.4).

Only the terminals' rows are needed to solve a mission.  On a small graph the
all-pairs matrices pay for themselves (they are cached in memory and on disk, and
every later mission on the graph reads them for free), so up to
:data:`~maneuver.problems.itinerary.paths.shortest_paths.ALL_PAIRS_MAX_NODES` nodes they
are used:

1. already in memory (any size: the generators may have computed them) -> used;
2. small graph and a valid file in ``MANEUVER_CACHE_DIR`` -> loaded;
3. small graph and no time limit -> computed and cached;
4. otherwise the terminals' rows run first, one Dijkstra each under the deadline
   (rows memoized from earlier missions are not rerun).  On a small graph the
   remaining rows follow when the time they will take (estimated from the
   terminals' latest runs) is at most :data:`ALL_PAIRS_BUDGET_SHARE` of what is left
   of the budget, and they get at most that share: the search keeps most of the
   budget.  The all-pairs matrices are then cached.  Else the solve
   goes on with the terminals' rows alone and a later mission with more time
   computes them.  A mission whose rows ran pruned (below) goes on with them alone
   too: it has many terminals, so its search needs the budget, and a later mission
   on the graph finds the rows it shares with this one in the memo and runs the
   others on pruned arcs, at the price they would cost this one now.

On a dense graph the rows of 3. and 4. run through
:class:`~maneuver.problems.itinerary.paths.terminal_paths.TerminalPaths`, on the
graph less the arcs that lie on no shortest path
(:mod:`~maneuver.problems.itinerary.paths.pruning`): several times faster, which also
makes the estimate of 4. that of the rows to come.  The costs are the same either
way, bit for bit; among equal-cost shortest paths the walk may differ.

Before the terminals' rows are committed to, :func:`matrix_seconds` says what they will
cost (a few of them timed, the rest estimated from those): where the whole matrix
would not fit the budget, the default solver orders the terminals on a sparse set of
exact legs instead (:mod:`~maneuver.problems.itinerary.paths.candidate_legs`).

A mission with exclusions routes on a graph of its own (its routing graph, see
:mod:`~maneuver.problems.itinerary.constraints`), which few other missions share: for
it only the terminals' rows are computed (unless that graph's all-pairs matrices are
already in memory or on disk), so a constrained mission never pays for, nor evicts the
cache with, an all-pairs table nobody else will read.
"""

from __future__ import annotations

import math
from pathlib import Path

from maneuver.budget import Budget, Deadline
from maneuver.problems.itinerary.model import Mission
from maneuver.problems.itinerary.paths import shortest_paths as all_pairs
from maneuver.problems.itinerary.paths.path_table import OutOfTime, PathTable
from maneuver.problems.itinerary.paths.pruning import PRUNE_SOURCES, worth_pruning
from maneuver.problems.itinerary.paths.reduction import terminal_nodes
from maneuver.problems.itinerary.paths.terminal_paths import TerminalPaths

#: Terminal rows :func:`matrix_seconds` runs and times (kept in the row memo, so a
#: solve on the full matrix reuses them).
ESTIMATE_ROWS = 3

#: Share of the remaining budget the rest of the all-pairs rows may take on a small graph
#: (they serve later missions; this one's search needs the budget more).
ALL_PAIRS_BUDGET_SHARE = 0.2


def mission_paths(mission: Mission, deadline: Deadline | None = None,
                  cache_dir: Path | str | None = None) -> PathTable:
    """The shortest-path table for ``mission`` (see the module docstring).

    Raises :class:`~maneuver.problems.itinerary.paths.path_table.OutOfTime` when the
    deadline passes before the terminals' rows are all computed.
    """
    graph = mission.routing_graph  # the exclusions removed (constraints.py)
    found = all_pairs.cached_shortest_paths(graph)
    if found is not None:
        return found
    small = graph.n <= all_pairs.ALL_PAIRS_MAX_NODES
    if small and cache_dir is not None:
        loaded = all_pairs.load_cached(graph, Path(cache_dir))
        if loaded is not None:
            return loaded
    if graph is not mission.graph:  # a mission's own routing graph: its terminals only
        table = TerminalPaths(graph)
        table.compute(terminal_nodes(mission).tolist(), deadline)
        return table
    if small and (deadline is None or math.isinf(deadline.remaining())):
        if worth_pruning(graph, graph.n - PRUNE_SOURCES):
            return _complete(TerminalPaths(graph), cache_dir)
        return all_pairs.shortest_paths(graph, cache_dir=cache_dir)
    table = TerminalPaths(graph)
    table.compute(terminal_nodes(mission).tolist(), deadline)
    if not small or deadline is None or table.row_seconds is None or table.pruned:
        return table  # large graph, no measured run to estimate the rest from, or pruned
    left = ALL_PAIRS_BUDGET_SHARE * deadline.remaining()
    if left <= 0 or table.row_seconds * (graph.n - len(table.sources)) > left:
        return table
    try:
        return _complete(table, cache_dir, Budget(time_limit=left).start())
    except OutOfTime:
        return table  # the estimate was off: most of the budget is left for the search


def matrix_seconds(mission: Mission, deadline: Deadline | None = None) -> float:
    """Seconds the terminal matrix of ``mission`` would take to prepare: 0 when the
    graph's all-pairs matrices are in memory; else :data:`ESTIMATE_ROWS` terminal
    rows run now and the rest priced at their measured time (0 when they were
    memoized: an earlier solve on the graph ran them, and likely the others)."""
    graph = mission.routing_graph
    if all_pairs.cached_shortest_paths(graph) is not None:
        return 0.0
    terminals = terminal_nodes(mission)
    table = TerminalPaths(graph)
    table.compute(terminals[:ESTIMATE_ROWS].tolist(), deadline)
    if table.row_seconds is None:
        return 0.0
    return table.row_seconds * max(0, terminals.size - ESTIMATE_ROWS)


def _complete(table: TerminalPaths, cache_dir: Path | str | None,
              deadline: Deadline | None = None) -> PathTable:
    """The all-pairs matrices from ``table``'s rows and the rest run through it, cached.

    Through the table, not a plain all-pairs run, so that on a dense graph the rows
    run on its arcs less those on no shortest path
    (:mod:`~maneuver.problems.itinerary.paths.pruning`): the same distances, several
    times faster.  The rows added here stay out of the row memo (the matrices are
    cached on their own)."""
    table.compute(range(table.n), deadline, memoize=False)
    return all_pairs.shortest_paths(table.graph, cache_dir=cache_dir,
                                    known=table.forward_rows())
