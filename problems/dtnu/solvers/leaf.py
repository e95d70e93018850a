"""DTN leaves of the R-TDC tree search (thesis §6.2.2.1, second leaf type).

Once every uncontrollable has occurred, the node is the DTN ``{A', ∅, C', ∅}`` over
the controllables ``A'`` still unscheduled, plus ``a' >= t`` for each.  Cheap cases
are solved here exactly: a DTN without disjunctions is an STN (Bellman-Ford over
integers), and a DTN with few disjunct combinations is enumerated.  Otherwise the
DTN is converted to the temporal backend's ``DTN`` (variable 0 is the zero
reference) and handed to the leaf solver.

Whatever the backend answers, a leaf is true only on a schedule checked here in
exact arithmetic: the conjunct the backend's schedule satisfies best is picked in
each disjunction and that STN is re-solved exactly, so a floating-point schedule can
never make a strategy unsound.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from maneuver.budget import Deadline
from maneuver.plugins.backends.temporal.model import DTN, Difference
from maneuver.plugins.backends.temporal.time_values import to_time
from maneuver.problems.dtnu.solvers.state import UNARY, Bound, CompiledDtnu, DtnuState

#: ``x_later - x_earlier ∈ [lower, upper]`` over leaf variables (0 = zero reference).
Edge = tuple[int, int, Bound, Bound]

INF = float("inf")


#: ``leaf_solver(dtn, deadline) -> DTNSolution``: the backend's ``solve_dtn`` with its
#: method bound (``functools.partial(solve_dtn, method="auto")``).
LeafSolver = Callable[[DTN, Deadline], Any]


def stn_schedule(n_variables: int, edges: Sequence[Edge]) -> list[Bound] | None:
    """Exact Bellman-Ford: values with ``x_0 = 0`` satisfying every edge, or ``None``."""
    arcs: list[tuple[int, int, Bound]] = []
    for later, earlier, lower, upper in edges:
        if upper != INF:
            arcs.append((earlier, later, upper))      # x_l - x_e <= upper
        if lower != -INF:
            arcs.append((later, earlier, -lower))     # x_e - x_l <= -lower
    dist: list[Bound] = [0] * n_variables
    for _ in range(n_variables + 1):
        changed = False
        for source, target, weight in arcs:
            candidate = dist[source] + weight
            if candidate < dist[target]:
                dist[target] = candidate
                changed = True
        if not changed:
            zero = dist[0]
            return [value - zero for value in dist]
    return None


def _holds(edge: Edge, values: Sequence[Bound]) -> bool:
    later, earlier, lower, upper = edge
    difference = values[later] - values[earlier]
    return lower <= difference <= upper


def _violation(edge: Edge, values: Sequence[Any]) -> Any:
    later, earlier, lower, upper = edge
    difference = values[later] - values[earlier]
    return max(lower - difference, difference - upper, 0)


@dataclass
class LeafProblem:
    """The DTN of a leaf, in internal units: variable ``i`` is ``controllables[i-1]``."""

    controllables: tuple[int, ...]
    disjunctions: tuple[tuple[Edge, ...], ...]

    @property
    def n_variables(self) -> int:
        return len(self.controllables) + 1

    def check(self, values: Sequence[Bound]) -> bool:
        """Exact check of every disjunction."""
        return all(any(_holds(e, values) for e in d) for d in self.disjunctions)

    def schedule(self, values: Sequence[Bound]) -> dict[int, Bound]:
        return {a: values[i + 1] for i, a in enumerate(self.controllables)}


def leaf_problem(state: DtnuState) -> LeafProblem:
    """``{A', ∅, C', ∅}`` plus ``a' >= t`` (§6.2.2.1)."""
    assert state.constraints is not None
    controllables = tuple(sorted(state.unscheduled))
    variable = {a: i + 1 for i, a in enumerate(controllables)}
    disjunctions: list[tuple[Edge, ...]] = [((variable[a], 0, state.time, INF),)
                                            for a in controllables]
    for constraint in sorted(state.constraints, key=sorted):
        disjunctions.append(tuple(
            (variable[later], 0 if earlier == UNARY else variable[earlier], lower, upper)
            for later, earlier, lower, upper in sorted(constraint)))
    return LeafProblem(controllables, tuple(disjunctions))


#: ``LeafAnswer.method`` of a leaf left undecided because the deadline passed.
TIME_LIMIT = "time limit"


def _enumerate(problem: LeafProblem, limit: int,
               deadline: Deadline | None = None) -> tuple[list[Bound] | None, bool]:
    """Depth-first over disjunct choices with an STN check per step.

    Returns ``(values or None, finished)``; ``finished`` is false when ``limit``
    STN checks did not suffice or ``deadline`` passed (checked between two STN
    checks: on a large DTNU each takes a noticeable time).
    """
    single = [d[0] for d in problem.disjunctions if len(d) == 1]
    multiple = sorted((d for d in problem.disjunctions if len(d) > 1), key=len)
    calls = 0

    def search(depth: int, chosen: list[Edge]) -> list[Bound] | None:
        nonlocal calls
        calls += 1
        if calls > limit:
            return None
        if deadline is not None and calls > 1 and deadline.expired():
            calls = limit + 1  # unfinished: no verdict
            return None
        values = stn_schedule(problem.n_variables, chosen)
        if values is None:
            return None
        if depth == len(multiple):
            return values
        for edge in multiple[depth]:
            if (found := search(depth + 1, [*chosen, edge])) is not None:
                return found
            if calls > limit:
                return None
        return None

    found = search(0, single)
    return found, calls <= limit


def _read_values(problem: LeafProblem, compiled: CompiledDtnu, schedule: Any) -> list[Any]:
    """The backend schedule, in internal units, indexed by leaf variable."""
    def value(i: int) -> Any:
        raw = schedule.get(i, 0 if i == 0 else None) if isinstance(schedule, Mapping) \
            else schedule[i]
        return to_time(raw) * compiled.scale
    values = [value(i) for i in range(problem.n_variables)]
    return [v - values[0] for v in values]


@dataclass
class LeafAnswer:
    """Truth of a leaf (``None``: undecided) and its schedule in internal units."""

    value: bool | None
    schedule: dict[int, Bound] | None
    method: str


def solve_leaf(problem: LeafProblem, compiled: CompiledDtnu, leaf_solver: LeafSolver,
               deadline: Deadline, enumeration_limit: int = 64) -> LeafAnswer:
    """Solve a leaf DTN: exactly when cheap, else through ``leaf_solver``."""
    if all(len(d) == 1 for d in problem.disjunctions):
        values = stn_schedule(problem.n_variables, [d[0] for d in problem.disjunctions])
        return LeafAnswer(values is not None,
                          problem.schedule(values) if values else None, "stn")
    values, finished = _enumerate(problem, enumeration_limit, deadline)
    if values is not None:
        return LeafAnswer(True, problem.schedule(values), "enumeration")
    if finished:
        return LeafAnswer(False, None, "enumeration")
    if deadline.expired():
        return LeafAnswer(None, None, TIME_LIMIT)
    to_time_ = compiled.to_time
    dtn = DTN(problem.n_variables, tuple(
        tuple(Difference(later, earlier, to_time_(lower), to_time_(upper))
              for later, earlier, lower, upper in d) for d in problem.disjunctions))
    solution = leaf_solver(dtn, deadline)
    feasible = getattr(solution, "feasible", None)
    if feasible is False:
        return LeafAnswer(False, None, "backend")
    if feasible is not True or getattr(solution, "schedule", None) is None:
        return LeafAnswer(None, None, "backend")
    approximate = _read_values(problem, compiled, solution.schedule)
    chosen = [min(d, key=lambda e: _violation(e, approximate)) for d in problem.disjunctions]
    exact = stn_schedule(problem.n_variables, chosen)
    if exact is None or not problem.check(exact):
        return LeafAnswer(None, None, "backend-unverified")
    return LeafAnswer(True, problem.schedule(exact), "backend")

