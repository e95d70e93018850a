"""What a verdict rests on: ``stats.proof``, and the unit-wait widening behind a
``not_controllable``."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import maneuver
import maneuver.problems.dtnu as dtnu_package
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.formats.io import read_dtnus
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink
from maneuver.problems.dtnu.strategies.tree import StrategyNode

F = Fraction


def follow(lower: int, upper: int) -> DTNU:
    """``c = 0`` activates ``u`` within ``[0, 10]``; ``a`` must follow ``u`` by
    ``[lower, upper]``."""
    return DTNU(("c", "a"), ("u",),
                (Constraint((Conjunct("c", None, F(0), F(0)),)),
                 Constraint((Conjunct("a", "u", F(lower), F(upper)),))),
                (ContingencyLink("c", ((F(0), F(10)),), "u"),))


def solve(dtnu: DTNU, stack: str) -> maneuver.Result:
    return maneuver.load_stack(stack).solve(dtnu, maneuver.Budget(time_limit=30))


def test_widening_finds_what_the_wait_rules_miss() -> None:
    """The rules wait for the whole window of ``u`` and then cannot place ``a``
    within one unit of it; waits of one unit can."""
    dtnu = follow(1, 2)
    plain = solve(dtnu, "dtnu/ts-plain")
    assert plain.status == "not_controllable"
    assert "the period of the wait rules" in plain.stats["proof"]
    assert "not dynamically controllable" in plain.stats["proof"]
    widened = solve(dtnu, "dtnu/ts")
    assert widened.status == "controllable"
    assert widened.stats["widened_search"]["truth"] == "true"
    strategy = StrategyNode.from_json_dag(widened.solution["strategy"])
    assert validate_strategy(dtnu, strategy, samples=200).ok


def test_a_negative_verdict_names_the_larger_class_when_widening_finished() -> None:
    """``a - u ∈ [2, 2]``: no R-TDC strategy (Figure 6.1's ``γ'``), not even with
    unit waits; the proof says so, and that it is no proof of non-DC."""
    result = solve(follow(2, 2), "dtnu/ts")
    assert result.status == "not_controllable"
    assert result.stats["widened_search"] == {"unit": 1, "nodes": result.stats["nodes"],
                                              "complete": True, "truth": "false"}
    assert "at most one time unit (1)" in result.stats["proof"]
    assert "not strongly controllable either" in result.stats["proof"]


def test_no_widening_after_a_strategy_is_found() -> None:
    examples = Path(dtnu_package.__file__).parent / "examples"
    dtnu = read_dtnus(examples / "cimatti-figure-6-2.json")[0]
    result = solve(dtnu, "dtnu/ts")
    assert result.status == "controllable"
    assert "widened_search" not in result.stats
    assert result.stats["strong_controllability"] == "not_strong"
    assert result.stats["proof"] == "R-TDC strategy found by the tree search"


def test_unknown_says_why() -> None:
    dtnu = follow(1, 2)
    result = maneuver.load_stack("dtnu/ts-plain").solve(dtnu, maneuver.Budget(node_limit=2))
    assert result.status == "unknown"
    assert result.stats["proof"].startswith("undecided")


def test_text_output_says_what_a_negative_verdict_proves() -> None:
    from maneuver.problems.dtnu.cli import format_result

    dtnu = follow(1, 2)
    text = format_result(dtnu, solve(dtnu, "dtnu/ts-plain"))
    assert text.splitlines()[0] == "DTNU: not_controllable"
    assert "does not prove that the DTNU is not dynamically controllable" in text
