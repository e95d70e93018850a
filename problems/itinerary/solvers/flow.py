"""The flow model of thesis §3.2.1.2 on the original graph, and a corrected version.

The thesis plans with flow variables ``φ_e ∈ {0, 1}`` (Eq. 3.3-3.6): flow
conservation, one unit out of ``start`` and into ``dest``, an out-flow of at
least one at each mandatory node, and the path length as objective.  Read
literally this is **not a valid model** of the mission:

* a 0/1 flow cannot use an edge twice, yet a walk may have to (a mandatory leaf
  is entered and left through its only edge): the model can be infeasible, or
  too expensive when a detour replaces the second use;
* nothing ties a cycle through a mandatory node to the start-dest path: a cheap
  cycle far away satisfies Eq. 3.5, and the optimum can be too cheap and
  disconnected.

``formulation="thesis"`` keeps Eq. 3.3-3.6 as written, only to show the flaw; it
never claims ``proven_optimal`` and gives no bound.  ``formulation="connected"``
(the default) is exact:

* general integer arc flows ``x_a >= 0`` (an arc may be used several times), with
  ``x_a <= |M| + 1``: some optimal walk is the concatenation of ``|M| + 1``
  shortest paths (start -> m_1 -> ... -> dest), each simple, so it uses an arc at
  most ``|M| + 1`` times; the bound keeps an optimum and tightens the LP;
* conservation ``out(v) - in(v) = [v = start] - [v = dest]`` and ``in(m) >= 1``;
* connectivity by a single-commodity flow: ``start`` emits one unit per mandatory
  node, each mandatory node absorbs one, and ``f_a <= |M| x_a``, so every
  mandatory node is reachable from ``start`` along used arcs.

The walk is read back by Hierholzer's algorithm over the multigraph of used
arcs.  Balanced components not reachable from ``start`` hold no mandatory node
(the commodity flow reaches them all from ``start``) and, at an optimum, cost 0
(dropping them would be cheaper otherwise): they are dropped.

Guidance (thesis §3.2.4, ``flow-gcn``): an ``incumbent`` walk (from a heuristic
order, or from a probe) is passed with its cost as the MILP's ``cutoff``: the
backend prunes every branch that cannot beat it, and when it proves that nothing
does (status ``objective_bound``/``infeasible``), the incumbent itself is the proven
optimum.  ``forced_first`` is the thesis' probe: the arc ``start -> forced_first``
must be used (lower bound 1 on its flow), a restriction whose optimum is only an
upper bound of the mission's.

The model is built on whatever MILP backend the stack names (an object of the
:class:`~maneuver.plugins.backends.milp.MilpBackend` interface: HiGHS, cvxpy, a
third party's); every backend receives the same arrays, so all must agree on the
optimum.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from scipy.sparse import coo_matrix, csr_matrix, hstack, vstack

from maneuver.budget import Deadline
from maneuver.plugins.backends.milp import MilpBackend, MilpSolution, MilpStatus

__all__ = ["FlowOutcome", "solve_flow_model"]


@dataclass
class FlowOutcome:
    """A walk ``start .. dest`` (``None`` when none was read back) and what is proven."""

    path: list[int] | None
    cost: float
    proven_optimal: bool
    bound: float
    stats: dict[str, Any] = field(default_factory=dict)


@dataclass
class _LinearModel:
    """``min c x`` s.t. ``row_lower <= A x <= row_upper``, bounds, integrality."""

    cost: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    integer: np.ndarray
    matrix: csr_matrix
    row_lower: np.ndarray
    row_upper: np.ndarray


def _incidence(n: int, tails: np.ndarray, heads: np.ndarray) -> csr_matrix:
    """Node-arc matrix: +1 where the arc leaves the node, -1 where it enters."""
    arcs = np.arange(tails.size)
    data = np.concatenate([np.ones(tails.size), -np.ones(tails.size)])
    rows = np.concatenate([tails, heads])
    return coo_matrix((data, (rows, np.concatenate([arcs, arcs]))), shape=(n, tails.size)).tocsr()


def _connected_model(n: int, tails: np.ndarray, heads: np.ndarray, weights: np.ndarray,
                     start: int, dest: int, mandatory: np.ndarray) -> _LinearModel:
    """The exact model: integer flows x (first m columns), commodity flows f (next m)."""
    m, k = tails.size, mandatory.size
    supply = np.zeros(n)
    supply[start] += 1.0
    supply[dest] -= 1.0
    incidence = _incidence(n, tails, heads)
    zeros = csr_matrix((n, m))
    conservation = _hstack(incidence, zeros)
    entering = coo_matrix((np.ones(m), (heads, np.arange(m))), shape=(n, m)).tocsr()[mandatory]
    visit = _hstack(entering, csr_matrix((k, m)))
    commodity_supply = np.zeros(n)
    commodity_supply[start] = k
    commodity_supply[mandatory] -= 1.0
    commodity = _hstack(csr_matrix((n, m)), incidence)
    eye = csr_matrix((np.ones(m), (np.arange(m), np.arange(m))), shape=(m, m))
    linking = _hstack(-float(k) * eye, eye)  # f_a - k x_a <= 0
    matrix = vstack([conservation, visit, commodity, linking]).tocsr()
    row_lower = np.concatenate([supply, np.ones(k), commodity_supply, np.full(m, -np.inf)])
    row_upper = np.concatenate([supply, np.full(k, np.inf), commodity_supply, np.zeros(m)])
    return _LinearModel(
        cost=np.concatenate([weights, np.zeros(m)]),
        lower=np.zeros(2 * m),
        upper=np.concatenate([np.full(m, k + 1.0), np.full(m, float(k))]),
        integer=np.concatenate([np.ones(m, bool), np.zeros(m, bool)]),
        matrix=matrix, row_lower=row_lower, row_upper=row_upper,
    )


def _hstack(left: csr_matrix, right: csr_matrix) -> csr_matrix:
    return hstack([left, right]).tocsr()


def _undirected_pairs(
    tails: np.ndarray, heads: np.ndarray, weights: np.ndarray
) -> np.ndarray | None:
    """``partner[a]`` = the reverse arc of ``a`` with the same weight, or None if absent."""
    lookup = {(int(t), int(h)): a for a, (t, h) in enumerate(zip(tails, heads, strict=True))}
    partner = np.empty(tails.size, dtype=np.int64)
    for a, (t, h) in enumerate(zip(tails, heads, strict=True)):
        b = lookup.get((int(h), int(t)))
        if b is None or b == a or weights[b] != weights[a]:
            return None
        partner[a] = b
    return partner


def _thesis_model(n: int, tails: np.ndarray, heads: np.ndarray, weights: np.ndarray,
                  start: int, dest: int, mandatory: np.ndarray,
                  undirected: bool | None) -> _LinearModel:
    """Eq. 3.3-3.6 as written: binary flows, conservation, Eq. 3.4 ends, Eq. 3.5 visits.

    For an undirected graph (every arc has a reverse of equal weight) each edge
    carries one binary ``φ_e`` as in the thesis: its two arc directions share it,
    ``φ_uv + φ_vu <= 1``.  Eq. 3.3 holds at every node other than start and dest
    (``N = +inf``); with ``start == dest`` it holds there too.
    """
    m = tails.size
    partner = _undirected_pairs(tails, heads, weights) if undirected is not False else None
    incidence = _incidence(n, tails, heads)
    inner = np.array([v for v in range(n) if v not in (start, dest) or start == dest])
    rows = [incidence[inner]]
    lower = [np.zeros(inner.size)]
    upper = [np.zeros(inner.size)]
    leaving = coo_matrix((np.ones(m), (tails, np.arange(m))), shape=(n, m)).tocsr()
    entering = coo_matrix((np.ones(m), (heads, np.arange(m))), shape=(n, m)).tocsr()
    rows += [leaving[[start]], entering[[dest]], leaving[mandatory]]
    lower += [np.ones(1), np.ones(1), np.ones(mandatory.size)]
    upper += [np.ones(1), np.ones(1), np.full(mandatory.size, np.inf)]
    if partner is not None:
        first = np.flatnonzero(np.arange(m) < partner)
        pair = coo_matrix((np.ones(2 * first.size),
                           (np.concatenate([np.arange(first.size)] * 2),
                            np.concatenate([first, partner[first]]))),
                          shape=(first.size, m)).tocsr()
        rows.append(pair)
        lower.append(np.zeros(first.size))
        upper.append(np.ones(first.size))
    return _LinearModel(
        cost=weights.astype(float), lower=np.zeros(m), upper=np.ones(m),
        integer=np.ones(m, bool), matrix=vstack(rows).tocsr(),
        row_lower=np.concatenate(lower), row_upper=np.concatenate(upper),
    )


def objective_scale(cost: np.ndarray) -> float:
    """The factor that brings the largest objective coefficient to 1.

    Why: MILP codes stop at an *absolute* gap too (HiGHS' ``mip_abs_gap`` is 1e-6),
    so on costs around 1e-8 every walk would be "optimal", and on costs around 1e9
    the tolerances would be lost in the magnitudes.  The model is solved on the
    scaled objective and its objective and bound are scaled back."""
    largest = float(np.max(np.abs(cost), initial=0.0))
    return 1.0 / largest if 0.0 < largest < math.inf else 1.0


def _solve(model: _LinearModel, backend: MilpBackend, deadline: Deadline,
           cutoff: float | None = None) -> MilpSolution:
    """Hand the arrays to a fresh model of ``backend`` and solve it under ``deadline``
    (on the objective scaled by :func:`objective_scale`, its figures scaled back)."""
    scale = objective_scale(model.cost)
    milp = backend.new_model()
    milp.add_variables(model.cost.size, cost=model.cost * scale, lower=model.lower,
                       upper=model.upper, integer=model.integer)
    matrix = model.matrix
    milp.add_rows(model.row_lower, model.row_upper, matrix.indptr[:-1], matrix.indices,
                  matrix.data)
    solved = (milp.solve(deadline) if cutoff is None
              else milp.solve(deadline, cutoff=cutoff * scale))
    if scale == 1.0:
        return solved
    return dataclasses.replace(solved, objective=solved.objective / scale,
                               bound=solved.bound / scale,
                               reduced_costs=None if solved.reduced_costs is None
                               else solved.reduced_costs / scale,
                               row_duals=None if solved.row_duals is None
                               else solved.row_duals / scale)


def _force_first_arc(model: _LinearModel, tails: np.ndarray, heads: np.ndarray,
                     weights: np.ndarray, start: int, first: int) -> None:
    """Require the cheapest arc ``start -> first`` to carry flow (the §3.2.4 probe)."""
    arcs = np.flatnonzero((tails == start) & (heads == first))
    if not arcs.size:
        raise ValueError(f"no arc from node {start} to node {first} to force")
    model.lower[arcs[np.argmin(weights[arcs])]] = 1.0


def _add_arc_rows(model: _LinearModel, arcs: int,
                  rows: Sequence[tuple[np.ndarray, float, float]]) -> None:
    """Append ``lower <= c . x <= upper`` rows over the arc counts (the first ``arcs``
    columns; the commodity columns get zeros)."""
    width = model.cost.size
    dense = np.zeros((len(rows), width))
    for i, (coefficients, _, _) in enumerate(rows):
        dense[i, :arcs] = np.asarray(coefficients, dtype=np.float64)
    model.matrix = vstack([model.matrix, csr_matrix(dense)]).tocsr()
    model.row_lower = np.concatenate([model.row_lower, [float(r[1]) for r in rows]])
    model.row_upper = np.concatenate([model.row_upper, [float(r[2]) for r in rows]])


def _limit_crossings(model: _LinearModel, edge_of_arc: np.ndarray,
                     edge_limits: np.ndarray) -> None:
    """Crossing limits (thesis §7.2, future work 1): ``sum of x_a over the arcs of edge e
    <= limit_e``.  An edge with one arc (a directed graph) tightens that arc's upper
    bound; an undirected edge (two arcs) gets a row, both directions counting."""
    edge_of_arc = np.asarray(edge_of_arc, dtype=np.int64)
    limits = np.asarray(edge_limits, dtype=np.float64)
    if edge_of_arc.size != model.cost.size // 2:
        raise ValueError("edge_of_arc needs one edge index per arc")
    limited = np.isfinite(limits[edge_of_arc])
    arcs_per_edge = np.bincount(edge_of_arc, minlength=limits.size)
    single = limited & (arcs_per_edge[edge_of_arc] == 1)
    upper = model.upper[: edge_of_arc.size]
    upper[single] = np.minimum(upper[single], limits[edge_of_arc[single]])
    shared = np.flatnonzero(limited & (arcs_per_edge[edge_of_arc] > 1))
    if not shared.size:
        return
    edges, rows = np.unique(edge_of_arc[shared], return_inverse=True)
    block = coo_matrix((np.ones(shared.size), (rows, shared)),
                       shape=(edges.size, model.cost.size)).tocsr()
    model.matrix = vstack([model.matrix, block]).tocsr()
    model.row_lower = np.concatenate([model.row_lower, np.full(edges.size, -np.inf)])
    model.row_upper = np.concatenate([model.row_upper, limits[edges]])


def _euler_walk(n: int, tails: np.ndarray, heads: np.ndarray, counts: np.ndarray,
                start: int) -> list[int]:
    """Hierholzer's algorithm from ``start`` over arcs used ``counts`` times."""
    adjacency: list[list[int]] = [[] for _ in range(n)]
    for arc in np.flatnonzero(counts > 0):
        adjacency[int(tails[arc])].extend([int(heads[arc])] * int(counts[arc]))
    stack, walk = [start], []
    while stack:
        node = stack[-1]
        if adjacency[node]:
            stack.append(adjacency[node].pop())
        else:
            walk.append(stack.pop())
    return walk[::-1]


def _read_walk(n: int, tails: np.ndarray, heads: np.ndarray, weights: np.ndarray,
               values: np.ndarray, start: int, dest: int,
               mandatory: np.ndarray) -> tuple[list[int], float] | None:
    """The walk of the used arcs reachable from ``start``, if it is a valid itinerary."""
    counts = np.rint(values[: tails.size]).astype(np.int64)
    walk = _euler_walk(n, tails, heads, counts, start)
    if walk[-1] != dest or not set(mandatory.tolist()) <= set(walk):
        return None
    steps = list(itertools.pairwise(walk))
    used = sum(int(counts[a]) for a in np.flatnonzero(counts > 0))
    if len(steps) > used:
        return None
    # price each step at the cheapest used arc between its ends (parallel arcs).
    best: dict[tuple[int, int], float] = {}
    for arc in np.flatnonzero(counts > 0):
        key = (int(tails[arc]), int(heads[arc]))
        best[key] = min(best.get(key, math.inf), float(weights[arc]))
    return walk, float(sum(best[step] for step in steps))


def _check_options(formulation: str, incumbent: tuple[list[int], float] | None,
                   forced_first: int | None, arc_costs: np.ndarray | None,
                   extra_rows: Sequence[tuple[np.ndarray, float, float]],
                   crossing_limits: tuple[np.ndarray, np.ndarray] | None) -> None:
    """Refuse the options of the exact model (incumbent, probe, ε-constraint, crossing
    limits) on the thesis' literal model, which proves nothing (module docstring)."""
    if formulation != "connected" and (incumbent is not None or forced_first is not None
                                       or arc_costs is not None or extra_rows
                                       or crossing_limits is not None):
        raise ValueError("an incumbent, a forced first arc, arc costs, extra rows or "
                         "crossing limits need formulation='connected'")


def _build_model(n: int, tails: np.ndarray, heads: np.ndarray, weights: np.ndarray,
                 start: int, dest: int, required: np.ndarray, formulation: str,
                 undirected: bool | None, forced_first: int | None,
                 arc_costs: np.ndarray | None,
                 extra_rows: Sequence[tuple[np.ndarray, float, float]],
                 crossing_limits: tuple[np.ndarray, np.ndarray] | None) -> _LinearModel:
    """The model of ``formulation`` with the options of :func:`solve_flow_model` applied:
    the probe's forced arc (§3.2.4), the objective and rows of the ε-constraint (§5.2.3),
    the crossing limits (§7.2)."""
    if formulation == "connected":
        model = _connected_model(n, tails, heads, weights, start, dest, required)
        if forced_first is not None:
            _force_first_arc(model, tails, heads, weights, start, forced_first)
        if arc_costs is not None:
            model.cost[: tails.size] = np.asarray(arc_costs, dtype=np.float64)
        if extra_rows:
            _add_arc_rows(model, tails.size, extra_rows)
        if crossing_limits is not None:
            _limit_crossings(model, *crossing_limits)
        return model
    if formulation == "thesis":
        return _thesis_model(n, tails, heads, weights, start, dest, required, undirected)
    raise ValueError(f"unknown formulation {formulation!r}: use 'connected' or 'thesis'")


def _solve_stats(model: _LinearModel, solved: MilpSolution, formulation: str,
                 backend: MilpBackend) -> dict[str, Any]:
    """The size of the model, the backend's status and its search counters."""
    stats: dict[str, Any] = {
        "variables": int(model.cost.size),
        "constraints": int(model.matrix.shape[0]),
        "status": solved.status.value,
        "formulation": formulation,
        "backend": backend.name,
    }
    for counter in ("mip_nodes", "simplex_iterations"):
        if counter in solved.stats:
            stats[counter] = solved.stats[counter]
    return stats


def _solution_walk(n: int, tails: np.ndarray, heads: np.ndarray, weights: np.ndarray,
                   solved: MilpSolution, start: int, dest: int,
                   required: np.ndarray) -> tuple[list[int] | None, float]:
    """The walk read back from the MILP's values and its cost; ``(None, inf)`` when the
    backend gave no values or they are no valid itinerary."""
    if solved.values is not None:
        walk = _read_walk(n, tails, heads, weights, solved.values, start, dest, required)
        if walk is not None:
            return walk
    return None, math.inf


def solve_flow_model(
    n: int,
    arc_tails: np.ndarray,
    arc_heads: np.ndarray,
    arc_weights: np.ndarray,
    start: int,
    dest: int,
    mandatory: np.ndarray,
    deadline: Deadline,
    backend: MilpBackend,
    formulation: Literal["connected", "thesis"] = "connected",
    undirected: bool | None = None,
    *,
    incumbent: tuple[list[int], float] | None = None,
    forced_first: int | None = None,
    arc_costs: np.ndarray | None = None,
    extra_rows: Sequence[tuple[np.ndarray, float, float]] = (),
    crossing_limits: tuple[np.ndarray, np.ndarray] | None = None,
) -> FlowOutcome:
    """Solve the itinerary ``start -> M -> dest`` with a flow MILP on the graph itself.

    Arcs are given as arrays (an undirected graph passes both directions).
    ``mandatory`` lists node indices other than start and dest.  ``backend`` is the
    MILP backend the model is built on (capability ``milp``).  ``undirected``
    only matters for ``formulation="thesis"`` (``None``: detected from the arcs).
    On a time-out the incumbent walk (if any) is returned, not proven.

    ``incumbent`` (``(walk, cost)``, a valid walk of the mission) makes ``cost`` the
    cutoff; ``forced_first`` forces the arc from ``start`` to that node (see the
    module docstring).  Both need ``formulation="connected"``.

    ``arc_costs`` (one per arc, >= 0) replaces the MILP's objective (default: the
    weights) and ``extra_rows`` adds linear rows ``lower <= coefficients . x <= upper``
    over the arc counts: the multi-criteria problem (thesis §5.2.3) minimises expected
    interventions and bounds the distance this way (ε-constraint).  The ``x_a <= |M|+1``
    bound still keeps an optimum: every Pareto-optimal walk is |M|+1 segments that can
    be made simple without raising any non-negative criterion.  With ``arc_costs``,
    ``cost`` is still the walk's weight (distance) and ``bound`` / ``proven_optimal``
    refer to the MILP objective (``stats["objective"]``).  Both need
    ``formulation="connected"``.

    ``crossing_limits`` (``(edge_of_arc, edge_limits)``: the edge of each arc, and one
    limit per edge, ``inf`` for none) bounds how often each edge is crossed, both
    directions of an undirected edge counting together (thesis §7.2, future work 1).
    The ``x_a <= |M|+1`` bound stays valid: cutting a cycle out of a segment only lowers
    counts.  An ``incumbent`` must respect the limits (the caller checks).  Needs
    ``formulation="connected"``.
    """
    started = time.perf_counter()
    tails = np.asarray(arc_tails, dtype=np.int64)
    heads = np.asarray(arc_heads, dtype=np.int64)
    weights = np.asarray(arc_weights, dtype=np.float64)
    required = np.unique(np.asarray(mandatory, dtype=np.int64))
    required = required[(required != start) & (required != dest)]
    _check_options(formulation, incumbent, forced_first, arc_costs, extra_rows, crossing_limits)
    model = _build_model(n, tails, heads, weights, start, dest, required, formulation,
                         undirected, forced_first, arc_costs, extra_rows, crossing_limits)
    cutoff = incumbent[1] if incumbent is not None else None
    solved = _solve(model, backend, deadline, cutoff)
    stats = _solve_stats(model, solved, formulation, backend)
    path, cost = _solution_walk(n, tails, heads, weights, solved, start, dest, required)
    stats["seconds"] = time.perf_counter() - started
    if incumbent is not None:
        stats["cutoff"] = cutoff
        return _with_incumbent(solved, path, cost, incumbent, stats)
    return _outcome(solved, path, cost, formulation, arc_costs is not None, stats)


def _outcome(solved: MilpSolution, path: list[int] | None, cost: float, formulation: str,
             own_objective: bool, stats: dict[str, Any]) -> FlowOutcome:
    """What a solve without incumbent proves: nothing for the thesis model; with
    ``own_objective`` (``arc_costs``), the bound of the MILP objective; else of the walk."""
    if formulation == "thesis":
        # not a valid model of the mission: its optimum proves nothing (see module doc).
        stats["model_objective"] = solved.objective
        return FlowOutcome(path, cost, False, -math.inf, stats)
    optimal = solved.status == MilpStatus.OPTIMAL and path is not None
    if own_objective:
        stats["objective"] = solved.objective
        return FlowOutcome(path, cost, optimal,
                           solved.objective if optimal else solved.bound, stats)
    bound = cost if optimal else solved.bound
    return FlowOutcome(path, cost, optimal, bound, stats)


def _with_incumbent(solved: MilpSolution, path: list[int] | None, cost: float,
                    incumbent: tuple[list[int], float], stats: dict[str, Any]) -> FlowOutcome:
    """The outcome of a solve cut off at the incumbent's cost.

    ``objective_bound`` or ``infeasible``: nothing beats the incumbent, which is then
    optimal.  Otherwise the better of the MILP's walk and the incumbent, optimal when
    the MILP proved its own optimum (the incumbent was beaten) or its bound reaches
    the incumbent's cost.
    """
    walk, walk_cost = list(incumbent[0]), float(incumbent[1])
    if solved.status in (MilpStatus.OBJECTIVE_BOUND, MilpStatus.INFEASIBLE):
        stats["incumbent_proven"] = True
        return FlowOutcome(walk, walk_cost, True, walk_cost, stats)
    if path is not None and cost < walk_cost:
        optimal = solved.status == MilpStatus.OPTIMAL
        return FlowOutcome(path, cost, optimal, cost if optimal else solved.bound, stats)
    bound = solved.bound if not math.isnan(solved.bound) else -math.inf
    optimal = bound >= walk_cost - 1e-7 * abs(walk_cost)  # relative: costs may be tiny
    return FlowOutcome(walk, walk_cost, optimal, walk_cost if optimal else bound, stats)
