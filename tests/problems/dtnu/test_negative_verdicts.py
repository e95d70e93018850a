"""Every ``not_controllable`` is a proof: cross-checked by methods written here.

1. On 500 small random DTNUs (3-8 controllables, 1-2 uncontrollables, integer
   bounds 0-50: the campaign that found fixed-schedule DTNUs called
   ``not_controllable``), every ``not_controllable`` of the default search, and of
   the search without its strong-controllability check (the unit-wait widening
   alone must then find the fixed schedule), is checked against an independent
   strong-controllability MILP (HiGHS, big-M, one disjunct per constraint holding
   at every interval end), whose schedule is re-checked exactly here.
2. On tiny DTNUs, every ``not_controllable`` of the default search is checked
   against a brute-force game search over reactive strategies on the integer grid:
   execute controllables at integer times, wait one unit at a time, react to an
   uncontrollable through a conjunct whose interval holds 0, and satisfy each
   constraint by one conjunct for every realization consistent with what was seen
   (the class of docs/problems/dtnu.md, on unit waits).

None of this code is shared with the search.
"""

from __future__ import annotations

import functools
import itertools
import random
from fractions import Fraction
from typing import Any

import highspy
import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc

F = Fraction
INF = float("inf")


# -- random DTNUs -----------------------------------------------------------------------

def random_dtnu(rng: random.Random, controllables: tuple[int, int],
                uncontrollables: tuple[int, int], bound: int,
                disjuncts: tuple[int, int] = (1, 2), constraints: tuple[int, int] = (2, 6)
                ) -> DTNU:
    n_c = rng.randint(*controllables)
    n_u = rng.randint(*uncontrollables)
    cs = tuple(f"a{i}" for i in range(n_c))
    us = tuple(f"u{i}" for i in range(n_u))
    activators = rng.sample(cs, n_u) if n_u <= n_c else [rng.choice(cs) for _ in us]
    links = []
    for u, a in zip(us, activators, strict=True):
        low = rng.randint(0, bound // 2)
        links.append(ContingencyLink(a, ((F(low), F(low + rng.randint(0, bound // 2))),), u))
    everything = cs + us
    made = []
    for _ in range(rng.randint(*constraints)):
        conjuncts = []
        for _ in range(rng.randint(*disjuncts)):
            later = rng.choice(everything)
            low = rng.randint(0, bound)
            high = low + rng.randint(0, bound // 2)
            if rng.random() < 0.4:
                conjuncts.append(Conjunct(later, None, F(low), F(high)))
            else:
                earlier = rng.choice([v for v in everything if v != later])
                if rng.random() < 0.3:
                    low, high = -high, -low
                conjuncts.append(Conjunct(later, earlier, F(low), F(high)))
        made.append(Constraint(tuple(conjuncts)))
    return DTNU(cs, us, tuple(made), tuple(links))


def interval_ends(dtnu: DTNU) -> list[dict[str, Fraction]]:
    per_link = [[(link.uncontrollable, v) for piece in link.intervals for v in piece]
                for link in dtnu.links]
    return [dict(c) for c in itertools.product(*per_link)]


# -- 1. an independent strong-controllability MILP -------------------------------------

def sc_milp_schedule(dtnu: DTNU) -> dict[str, Fraction] | None:
    """A schedule (times >= 0) and one conjunct per constraint holding at every
    interval end of the links, by big-M on HiGHS; re-solved and checked exactly."""
    index = {a: i for i, a in enumerate(dtnu.controllables)}
    link = {lk.uncontrollable: lk for lk in dtnu.links}
    ends = interval_ends(dtnu)
    big = 10_000.0
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    for _ in dtnu.controllables:
        h.addVar(0.0, 5_000.0)
    rows: list[tuple[int, list[tuple[int, int, float, float]]]] = []  # (z var, STN arcs)
    column = len(dtnu.controllables)
    choices: list[list[tuple[int, list[tuple[int, int, float, float]]]]] = []
    for constraint in dtnu.constraints:
        options = []
        for conjunct in constraint.conjuncts:
            arcs = _robust_arcs(conjunct, index, link, ends)
            if arcs is None:
                continue
            h.addVar(0.0, 1.0)
            h.changeColIntegrality(column, highspy.HighsVarType.kInteger)
            options.append((column, arcs))
            column += 1
        if not options:
            return None
        h.addRow(1.0, INF, len(options), [z for z, _ in options], [1.0] * len(options))
        choices.append(options)
    for options in choices:
        for z, arcs in options:
            for later, earlier, low, high in arcs:  # x_l - x_e ∈ [low, high] when z = 1
                cols = [c for c in (later, earlier) if c >= 0]
                coef = [1.0 if c == later else -1.0 for c in cols]
                if low != -INF:
                    h.addRow(low - big, INF, len(cols) + 1, [*cols, z], [*coef, -big])
                if high != INF:
                    h.addRow(-INF, high + big, len(cols) + 1, [*cols, z], [*coef, big])
            rows.append((z, arcs))
    h.run()
    if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
        return None
    values = h.getSolution().col_value
    chosen = []
    for options in choices:
        z, arcs = max(options, key=lambda option: values[option[0]])
        chosen += arcs
    exact = _exact_stn(len(dtnu.controllables), chosen)
    assert exact is not None, "HiGHS's disjunct choice must be consistent"
    schedule = {a: exact[i] for a, i in index.items()}
    assert _holds_at_every_end(dtnu, schedule, ends)
    return schedule


def _robust_arcs(conjunct: Conjunct, index: dict[str, int], link: dict[str, ContingencyLink],
                 ends: list[dict[str, Fraction]]) -> list[tuple[int, int, float, float]] | None:
    """The conjunct at every interval end, as ``x_l - x_e ∈ [low, high]`` arcs over
    controllable columns (-1: time zero); ``None`` when it fails at some end whatever
    the schedule."""
    def side(v: str | None, durations: dict[str, Fraction]) -> tuple[int, Fraction]:
        if v is None:
            return -1, F(0)
        if v in index:
            return index[v], F(0)
        return index[link[v].activator], durations[v]

    arcs = []
    for durations in ends:
        (cl, dl), (ce, de) = side(conjunct.later, durations), side(conjunct.earlier, durations)
        low, high = conjunct.lower - dl + de, conjunct.upper - dl + de
        if cl == ce:
            if not low <= 0 <= high:
                return None
            continue
        arcs.append((cl, ce, float(low), float(high)))
    return arcs


def _exact_stn(n: int, arcs: list[tuple[int, int, float, float]]) -> list[Fraction] | None:
    """Floyd-Warshall over ``n`` columns plus zero (index n); times >= 0."""
    size = n + 1
    zero = n
    dist: list[list[Any]] = [[F(0) if i == j else INF for j in range(size)] for i in range(size)]
    for i in range(n):
        dist[i][zero] = min(dist[i][zero], F(0))  # zero - x_i <= 0
    for later, earlier, low, high in arcs:
        lt, et = (zero if later < 0 else later), (zero if earlier < 0 else earlier)
        if high != INF:
            dist[et][lt] = min(dist[et][lt], F(high))
        if low != -INF:
            dist[lt][et] = min(dist[lt][et], F(-low))
    for k in range(size):
        for i in range(size):
            for j in range(size):
                if dist[i][k] + dist[k][j] < dist[i][j]:
                    dist[i][j] = dist[i][k] + dist[k][j]
    if any(dist[i][i] < 0 for i in range(size)):
        return None
    return [-dist[i][zero] for i in range(n)]  # the earliest times


def _holds_at_every_end(dtnu: DTNU, schedule: dict[str, Fraction],
                        ends: list[dict[str, Fraction]]) -> bool:
    activator = {lk.uncontrollable: lk.activator for lk in dtnu.links}
    for durations in ends:
        times = dict(schedule)
        for u, a in activator.items():
            times[u] = schedule[a] + durations[u]
        for constraint in dtnu.constraints:
            if not any(c.lower <= times[c.later] - (0 if c.earlier is None else times[c.earlier])
                       <= c.upper for c in constraint.conjuncts):
                return False
    return True


def _solve(dtnu: DTNU, **options: Any) -> Any:
    return solve_rtdc(dtnu, Budget(node_limit=3_000).start(),
                      leaf_solver=lambda dtn, d: solve_dtn(dtn, d, "auto"), **options)


@pytest.mark.parametrize("chunk", range(5))
def test_no_not_controllable_has_a_fixed_schedule(chunk: int) -> None:
    rng = random.Random(7000 + chunk)
    verdicts = {"controllable": 0, "not_controllable": 0, "unknown": 0}
    for _ in range(60):
        dtnu = random_dtnu(rng, (3, 8), (1, 2), 50)
        for options in ({}, {"strong_check": False}):
            outcome = _solve(dtnu, **options)
            verdicts[outcome.status] += 1
            if outcome.status == "not_controllable":
                assert sc_milp_schedule(dtnu) is None, (dtnu, options)
    # The campaign must exercise both answers.
    assert verdicts["not_controllable"] >= 6 and verdicts["controllable"] >= 6, verdicts


# -- 2. brute force over reactive unit-wait strategies on tiny DTNUs ------------------

class UnitWaitGame:
    """Does a reactive strategy on the integer grid exist (see the module docstring)?

    A state: the time ``t``; each controllable's time (an integer) or the
    uncontrollable it reacted to; each uncontrollable's activation time, or the
    closed interval it was seen to occur in.  The controller wins when every
    timepoint is placed and each constraint has a conjunct true for every time the
    uncontrollables may have taken.
    """

    def __init__(self, dtnu: DTNU, horizon: int) -> None:
        self.dtnu = dtnu
        self.horizon = horizon
        self.link = {lk.uncontrollable: lk for lk in dtnu.links}
        # tiny DTNUs: a reaction never activates a link (each activator is scheduled
        # at an integer time), as R-TDC's reactions within a wait never do either
        self.activates = {a: [lk.uncontrollable for lk in dtnu.links if lk.activator == a]
                          for a in dtnu.controllables}
        self.win = functools.lru_cache(maxsize=None)(self._win)

    def window(self, u: str, activation: int) -> tuple[Fraction, Fraction]:
        (low, _), (_, high) = self.link[u].intervals[0], self.link[u].intervals[-1]
        return activation + low, activation + high

    def _win(self, t: int, placed: frozenset, seen: frozenset, active: frozenset) -> bool:
        placed_d, seen_d, active_d = dict(placed), dict(seen), dict(active)
        todo = [a for a in self.dtnu.controllables if a not in placed_d]
        if t > self.horizon:
            return False
        for size in range(len(todo) + 1):
            for now in itertools.combinations(todo, size):
                p = {**placed_d, **{a: t for a in now}}
                act = dict(active_d)
                for a in now:
                    for u in self.activates[a]:
                        act[u] = t
                if self._continue(t, p, seen_d, act):
                    return True
        return False

    def _continue(self, t: int, placed: dict, seen: dict, active: dict) -> bool:
        left = [a for a in self.dtnu.controllables if a not in placed]
        pending = [u for u in active if u not in seen]
        if not left:
            # nothing left to decide: every pending uncontrollable occurs where it may
            rest = dict(seen)
            for u in pending:
                low, high = self.window(u, active[u])
                rest[u] = (max(low, t), high)
            return self.satisfied(placed, rest)
        # wait [t, t + 1): reactions, then every outcome
        reactive = self.reaction_options(left, pending, placed)
        for reactions in reactive:
            if all(self.win(t + 1, *self.after(t, placed, seen, active, reactions, occurred))
                   for occurred in self.outcomes(t, pending, active)):
                return True
        return False

    def reaction_options(self, left: list[str], pending: list[str],
                         placed: dict) -> list[dict[str, str]]:
        per = []
        for phi in left:
            targets = [None]
            for u in pending:
                if any({c.later, c.earlier} == {phi, u} and c.lower <= 0 <= c.upper
                       for constraint in self.dtnu.constraints for c in constraint.conjuncts):
                    targets.append(u)
            per.append([(phi, u) for u in targets])
        return [{phi: u for phi, u in choice if u is not None}
                for choice in itertools.product(*per)]

    def outcomes(self, t: int, pending: list[str], active: dict) -> list[frozenset[str]]:
        must, may = [], []
        for u in pending:
            low, high = self.window(u, active[u])
            assert high >= t, "a pending uncontrollable past its window"
            if low < t + 1:
                (must if high < t + 1 else may).append(u)
        return [frozenset(must) | frozenset(s) for k in range(len(may) + 1)
                for s in itertools.combinations(may, k)]

    def after(self, t: int, placed: dict, seen: dict, active: dict, reactions: dict,
              occurred: frozenset[str]) -> tuple[frozenset, frozenset, frozenset]:
        placed = dict(placed)
        seen = dict(seen)
        active = dict(active)
        for u in occurred:
            low, high = self.window(u, active[u])
            seen[u] = (max(low, F(t)), min(high, F(t + 1)))
        for phi, u in reactions.items():
            if u in occurred:
                placed[phi] = ("at", u)
        return frozenset(placed.items()), frozenset(seen.items()), frozenset(active.items())

    def satisfied(self, placed: dict, seen: dict) -> bool:
        """Each constraint: one conjunct true for every occurrence time in the boxes."""
        for constraint in self.dtnu.constraints:
            if not any(self.conjunct_always(c, placed, seen) for c in constraint.conjuncts):
                return False
        return True

    def conjunct_always(self, c: Conjunct, placed: dict, seen: dict) -> bool:
        def term(v: str | None) -> tuple[str | None, Fraction, Fraction]:
            """(the uncontrollable it moves with, lowest, highest)."""
            if v is None:
                return None, F(0), F(0)
            if v in seen:
                low, high = seen[v]
                return v, low, high
            value = placed[v]
            if isinstance(value, tuple):
                low, high = seen[value[1]]
                return value[1], low, high
            return None, F(value), F(value)

        (ul, ll, hl), (ue, le, he) = term(c.later), term(c.earlier)
        if ul is not None and ul == ue:
            return c.lower <= 0 <= c.upper
        return c.lower <= ll - he and hl - le <= c.upper

    def solvable(self) -> bool:
        return self.win(0, frozenset(), frozenset(), frozenset())


def test_unit_wait_game_on_known_answers() -> None:
    follow = DTNU(("c", "a"), ("u",),
                  (Constraint((Conjunct("c", None, F(0), F(0)),)),
                   Constraint((Conjunct("a", "u", F(1), F(2)),))),
                  (ContingencyLink("c", ((F(0), F(4)),), "u"),))
    assert UnitWaitGame(follow, 12).solvable()
    exact = DTNU(("c", "a"), ("u",),
                 (Constraint((Conjunct("c", None, F(0), F(0)),)),
                  Constraint((Conjunct("a", "u", F(2), F(2)),))),
                 (ContingencyLink("c", ((F(0), F(4)),), "u"),))
    assert not UnitWaitGame(exact, 12).solvable()
    # the search agrees on both
    assert _solve(follow).status == "controllable"
    assert _solve(exact).status == "not_controllable"


@pytest.mark.parametrize("chunk", range(3))
def test_no_not_controllable_has_a_unit_wait_strategy(chunk: int) -> None:
    rng = random.Random(9100 + chunk)
    checked = 0
    for _ in range(40):
        dtnu = random_dtnu(rng, (2, 3), (1, 1), 8, constraints=(2, 4))
        outcome = _solve(dtnu)
        if outcome.status != "not_controllable":
            continue
        checked += 1
        assert not UnitWaitGame(dtnu, horizon=20).solvable(), dtnu
    assert checked >= 3
