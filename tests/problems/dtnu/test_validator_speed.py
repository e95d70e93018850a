"""The fast strategy validation is as strong as the executor replaying every realization.

:func:`validate_strategy` replays realizations with the forkable replay of
:mod:`maneuver.problems.dtnu.execution.replay` (integer times, the game tree shared
between its leaves); ``reference=True`` replays each one with
:func:`~maneuver.problems.dtnu.execution.controller.simulate` from scratch, as the
validator did before.  These tests check that both give the same report (the same
realizations, the same failures with the same sentences) on valid and on mutated
strategies, of the perroquet (thesis §6.3) and of generated DTNUs (§6.2.5), that
every failure replays through ``execute``, and that no fewer realizations are
checked than before.
"""

from __future__ import annotations

import json
import random
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest

from maneuver.budget import Budget
from maneuver.problems.dtnu.execution import strategy_validator
from maneuver.problems.dtnu.execution.controller import execute
from maneuver.problems.dtnu.execution.replay import Replay, supported
from maneuver.problems.dtnu.execution.strategy_validator import (
    ValidationReport,
    validate_strategy,
)
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnu
from maneuver.problems.dtnu.model import DTNU, ContingencyLink
from maneuver.problems.dtnu.scenarios.perroquet import perroquet
from maneuver.problems.dtnu.strategies.tree import StrategyNode
from maneuver.stack import load_stack

EPSILON = Fraction(1, 1000)

REALIZATIONS_BEFORE = {3: 543, 10: 5574, 20: 4636, 30: 4706}
"""Distinct realizations the validator checked, with its default options, on the
strategy ``dtnu/ts`` answers for the thesis' perroquet with that many pairs, measured
on the validator that replayed each realization from scratch: a floor."""

GENERATED = GeneratorConfig(controllables=(3, 6), uncontrollables=(1, 3), disjuncts=(1, 2),
                            link_intervals=(1, 2), bounds=(0, 30))
CONTROLLABLE_SEEDS = (0, 3, 5, 7, 9, 10, 14, 17, 26, 27)
"""Seeds of :data:`GENERATED` that the search answers ``controllable`` in well under a
second (checked by :func:`solved`)."""


@pytest.fixture(scope="module")
def reactive_stack(tmp_path_factory: pytest.TempPathFactory, pm: Any) -> Any:
    """The R-TDC search without the strong-controllability shortcut: reactive trees."""
    path = Path(tmp_path_factory.mktemp("stack")) / "reactive.toml"
    path.write_text('problem = "dtnu"\n[solver]\nname = "rtdc"\nstrong_check = false\n'
                    '[backend]\nname = "dtn_auto"\n', encoding="utf-8")
    return load_stack(path, host=pm)


def solved(stack: Any, dtnu: DTNU) -> StrategyNode:
    result = stack.solve(dtnu, Budget(time_limit=20))
    assert str(result.status) == "controllable", result.message
    return StrategyNode.from_json_dag(result.solution["strategy"])


def same_report(fast: ValidationReport, slow: ValidationReport) -> None:
    assert (fast.checked, fast.exhaustive, fast.stopped_by_deadline) == \
        (slow.checked, slow.exhaustive, slow.stopped_by_deadline)
    assert fast.failures == slow.failures


def both(dtnu: DTNU, strategy: StrategyNode, **options: Any) -> ValidationReport:
    """The fast report, after checking it is the reference one; failures replay."""
    fast = validate_strategy(dtnu, strategy, **options)
    same_report(fast, validate_strategy(dtnu, strategy, reference=True, **options))
    for durations, violations in fast.failures:
        assert execute(dtnu, strategy, durations).violations == violations
    return fast


# -- mutations of a valid strategy -------------------------------------------------------


def _rows(strategy: StrategyNode) -> list[dict[str, Any]]:
    return json.loads(json.dumps(strategy.to_json_dag()))["nodes"]


def _build(rows: list[dict[str, Any]]) -> StrategyNode:
    return StrategyNode.from_json_dag({"root": 0, "nodes": rows})


def _as_fraction(value: Any) -> Fraction:
    return Fraction(value)


def _json_time(value: Fraction) -> Any:
    return value.numerator if value.denominator == 1 else str(value)


def mutations(strategy: StrategyNode, rng: random.Random) -> dict[str, StrategyNode]:
    """Small wrong turns a search could take: each kind where the strategy allows it."""
    found: dict[str, StrategyNode] = {}
    rows = _rows(strategy)
    parents: dict[int, int] = {}
    for row in rows:
        for item in row.get("children", []):
            parents[item["node"]] = parents.get(item["node"], 0) + 1
    order = list(range(len(rows)))
    rng.shuffle(order)

    def mutate(kind: str, change: Any) -> None:
        for index in order:
            copy = _rows(strategy)
            if change(copy, index):
                found[kind] = _build(copy)
                return

    def shift_leaf(sign: int) -> Any:
        def change(copy: list[dict[str, Any]], index: int) -> bool:
            leaf = copy[index].get("leaf_schedule") or {}
            if not leaf:
                return False
            name = sorted(leaf)[0]
            leaf[name] = _json_time(_as_fraction(leaf[name]) + sign * EPSILON)
            return True
        return change

    def shift_wait(sign: int) -> Any:
        def change(copy: list[dict[str, Any]], index: int) -> bool:
            row = copy[index]
            children = [item["node"] for item in row.get("children", [])]
            if not children or any(parents.get(c, 0) != 1 for c in children):
                return False
            end = _as_fraction(row["end"]) + sign * EPSILON
            if end < _as_fraction(row["start"]):
                return False
            row["end"] = _json_time(end)
            for child in children:
                copy[child]["start"] = row["end"]
            return True
        return change

    def drop_child(copy: list[dict[str, Any]], index: int) -> bool:
        children = copy[index].get("children", [])
        if len(children) < 2:
            return False
        children.pop(rng.randrange(len(children)))
        return True

    def swap_children(copy: list[dict[str, Any]], index: int) -> bool:
        children = copy[index].get("children", [])
        if len(children) < 2 or children[0]["node"] == children[1]["node"]:
            return False
        children[0]["node"], children[1]["node"] = children[1]["node"], children[0]["node"]
        return True

    def drop_reaction(copy: list[dict[str, Any]], index: int) -> bool:
        reactions = copy[index].get("reactions") or {}
        if not reactions:
            return False
        del reactions[sorted(reactions)[0]]
        return True

    def delay_execution(copy: list[dict[str, Any]], index: int) -> bool:
        row = copy[index]
        children = row.get("children", [])
        if not row["schedule"] or not children:
            return False
        name = row["schedule"].pop()
        for item in children:
            copy[item["node"]]["schedule"].append(name)
        return True

    mutate("leaf later", shift_leaf(1))
    mutate("leaf earlier", shift_leaf(-1))
    mutate("wait longer", shift_wait(1))
    mutate("wait shorter", shift_wait(-1))
    mutate("drop a child", drop_child)
    mutate("swap children", swap_children)
    mutate("drop a reaction", drop_reaction)
    mutate("delay an execution", delay_execution)
    return found


# -- the tests ---------------------------------------------------------------------------


@pytest.mark.parametrize("pairs", [3, 5])
def test_reactive_perroquet_strategies_and_their_mutations(reactive_stack: Any, pairs: int):
    dtnu = perroquet(pairs, 10, 25, 65, 40, 40)
    strategy = solved(reactive_stack, dtnu)
    assert both(dtnu, strategy).ok
    mutated = mutations(strategy, random.Random(pairs))
    assert {"wait longer", "wait shorter", "drop a child", "swap children",
            "delay an execution"} <= set(mutated)
    caught = {kind for kind, wrong in mutated.items() if not both(dtnu, wrong).ok}
    assert {"drop a child", "swap children", "delay an execution"} <= caught
    if pairs == 5:
        # a wait 1/1000 longer breaks this strategy on a handful of realizations only
        assert "wait longer" in caught


def a2_earlier(strategy: StrategyNode) -> StrategyNode:
    """The strong perroquet schedule with ``a2`` executed ``EPSILON`` earlier."""
    rows = _rows(strategy)
    index = next(i for i, row in enumerate(rows) if row["schedule"] == ["a2"])
    parent = next(row for row in rows
                  if any(item["node"] == index for item in row.get("children", [])))
    parent["end"] = rows[index]["start"] = _json_time(_as_fraction(parent["end"]) - EPSILON)
    return _build(rows)


def test_strong_perroquet_strategy_with_a_shifted_execution_is_caught(pm: Any):
    """The strong schedule runs ``a2`` at 65, the start of ``a2 in [65, inf]``: 65 - eps
    breaks it, for every realization."""
    dtnu = perroquet(20, 10, 25, 65, 40, 40)
    wrong = a2_earlier(solved(load_stack("dtnu/ts", host=pm), dtnu))
    report = validate_strategy(dtnu, wrong)
    assert not report.ok
    durations, violations = report.failures[0]
    assert execute(dtnu, wrong, durations).violations == violations
    assert any("a2 in [65, inf]" in v for v in violations)


@pytest.mark.parametrize("seed", CONTROLLABLE_SEEDS)
def test_generated_strategies_and_their_mutations(reactive_stack: Any, seed: int):
    dtnu = generate_dtnu(seed, GENERATED)
    strategy = solved(reactive_stack, dtnu)
    assert both(dtnu, strategy, samples=50).ok
    for wrong in mutations(strategy, random.Random(seed)).values():
        both(dtnu, wrong, samples=50)


def test_mutations_of_generated_strategies_are_caught(reactive_stack: Any):
    """Across the generated corpus, most mutations break something and are caught."""
    caught = total = 0
    for seed in CONTROLLABLE_SEEDS:
        dtnu = generate_dtnu(seed, GENERATED)
        for wrong in mutations(solved(reactive_stack, dtnu), random.Random(seed)).values():
            total += 1
            caught += not validate_strategy(dtnu, wrong, samples=50).ok
    assert total >= 3 * len(CONTROLLABLE_SEEDS) and caught >= total // 3


@pytest.mark.parametrize("pairs", sorted(REALIZATIONS_BEFORE))
def test_no_fewer_realizations_than_before(pm: Any, pairs: int):
    dtnu = perroquet(pairs, 10, 25, 65, 40, 40)
    result = load_stack("dtnu/ts", host=pm).solve(dtnu, Budget(time_limit=60))
    assert result.stats["validation_stopped_by_deadline"] is False
    assert result.stats["validated_realizations"] >= REALIZATIONS_BEFORE[pairs]
    if pairs <= 10:
        strategy = StrategyNode.from_json_dag(result.solution["strategy"])
        assert both(dtnu, strategy).checked == result.stats["validated_realizations"]


def test_times_off_the_common_scale_fall_back_to_fractions(monkeypatch, reactive_stack: Any):
    """A scale of 1 makes ``epsilon`` inexact: the same validation then runs on fractions
    (the subtle failure of a wait 1/1000 longer is still found)."""
    dtnu = perroquet(5, 10, 25, 65, 40, 40)
    wrong = mutations(solved(reactive_stack, dtnu), random.Random(5))["wait longer"]
    expected = validate_strategy(dtnu, wrong, reference=True)
    assert not expected.ok
    scales: list[int | None] = []
    run_phases = strategy_validator._validate

    def spy(*arguments: Any) -> ValidationReport:
        compiled = arguments[-1].compiled
        scales.append(None if compiled is None else compiled.scale)
        return run_phases(*arguments)

    monkeypatch.setattr(strategy_validator, "_validate", spy)
    monkeypatch.setattr(strategy_validator, "common_scale", lambda _dtnu, _critical: 1)
    same_report(validate_strategy(dtnu, wrong), expected)
    assert scales == [1, None]


def test_the_executor_overrules_a_replay_that_passes_a_failure(monkeypatch, pm: Any):
    """The executor replays the first realizations again (and every failure): a replay
    that wrongly passed every constraint would still see the strategy rejected."""
    dtnu = perroquet(3, 10, 25, 65, 40, 40)
    wrong = a2_earlier(solved(load_stack("dtnu/ts", host=pm), dtnu))
    monkeypatch.setattr(Replay, "_holds", lambda self, index: True)
    report = validate_strategy(dtnu, wrong)
    assert not report.ok and report.executor_replays >= len(report.failures) >= 1
    for durations, violations in report.failures:
        assert execute(dtnu, wrong, durations).violations == violations
    monkeypatch.undo()
    assert len(validate_strategy(dtnu, wrong).failures) > len(report.failures)


def random_strategy(dtnu: DTNU, rng: random.Random, start: Fraction, depth: int,
                    done: frozenset[str] = frozenset()) -> StrategyNode:
    """A strategy built at random, sound or not: reactions, cascades, missing outcomes,
    double or missing executions, waits that do not chain, leaves in the past."""
    names = [*dtnu.controllables, *rng.sample(dtnu.uncontrollables,
                                              min(1, len(dtnu.uncontrollables)))]
    todo = [a for a in dtnu.controllables if a not in done]

    def time_near(t: Fraction) -> Fraction:
        return t + Fraction(rng.randint(-2, 40), rng.choice((1, 2, 3)))

    schedule = tuple(rng.sample(todo, rng.randint(0, min(2, len(todo)))))
    if rng.random() < 0.05:
        schedule += (rng.choice(names),)
    done |= set(schedule)
    if depth == 0 or rng.random() < 0.2:
        leaf = {a: time_near(start) for a in dtnu.controllables
                if a not in done or rng.random() < 0.03}
        return StrategyNode(start=start, schedule=schedule, leaf_schedule=leaf)
    end = time_near(start) if rng.random() < 0.1 else start + rng.randint(1, 30)
    reactions = {u: tuple(rng.sample(todo, rng.randint(1, min(2, len(todo)))))
                 for u in dtnu.uncontrollables if todo and rng.random() < 0.3}
    outcomes = [frozenset(), *(frozenset({u}) for u in dtnu.uncontrollables)]
    if len(dtnu.uncontrollables) > 1:
        outcomes.append(frozenset(dtnu.uncontrollables[:2]))
    children = {}
    for outcome in outcomes:
        if rng.random() < 0.9:
            child_start = end if rng.random() < 0.95 else time_near(end)
            answered = done | {a for u in outcome for a in reactions.get(u, ())}
            children[outcome] = random_strategy(dtnu, rng, child_start, depth - 1, answered)
    return StrategyNode(start=start, schedule=schedule, end=end, reactions=reactions,
                        children=children)


@pytest.mark.parametrize("seed", range(6))
def test_random_strategies_get_the_reference_report(seed: int):
    """Strategies nobody searched for, mostly wrong in every possible way: the fast
    validation and the executor from scratch agree on every realization of every one."""
    rng = random.Random(seed)
    config = GeneratorConfig(controllables=(2, 4), uncontrollables=(1, 2), disjuncts=(1, 2),
                             link_intervals=(1, 2), bounds=(0, 20))
    verdicts = set()
    for case in range(25):
        dtnu = generate_dtnu(1000 * seed + case, config)
        strategy = random_strategy(dtnu, rng, Fraction(rng.randint(0, 5)), rng.randint(1, 4))
        report = both(dtnu, strategy, samples=8, exhaustive_limit=128, max_failures=10**6)
        verdicts.add(report.ok)
    assert False in verdicts


def test_irregular_dtnus_are_replayed_by_the_executor_alone():
    """An uncontrollable activating a link is outside what the fast replay mirrors: the
    validator then replays every realization with the executor, as before."""
    links = (ContingencyLink("a", ((Fraction(1), Fraction(3)),), "u"),
             ContingencyLink("u", ((Fraction(1), Fraction(2)),), "v"))
    dtnu = DTNU(("a",), ("u", "v"), (), links)
    assert not supported(dtnu)
    strategy = StrategyNode(start=Fraction(0), schedule=("a",), leaf_schedule={})
    report = both(dtnu, strategy)
    assert not report.ok and report.executor_replays == 0
    assert supported(generate_dtnu(0, GENERATED))
