"""``maneuver solve`` of one instance: the time limit counts from the command's start, so
reading the files comes out of it (docs/cli.md, "maneuver solve"); a command whose
reading took the whole limit still keeps half of it."""

from __future__ import annotations

import argparse
import json
import time
from types import SimpleNamespace

from maneuver.budget import Budget
from maneuver.cli.main import LEAST_SOLVE_SHARE, _budget_left, main
from maneuver.problems.itinerary.cli import example_mission_path
from maneuver.stack import Stack


def stack_with(budget: Budget) -> SimpleNamespace:
    """What :func:`_budget_left` reads of a stack: its configured budget."""
    return SimpleNamespace(config=SimpleNamespace(budget=budget))


def started(seconds_ago: float) -> argparse.Namespace:
    return argparse.Namespace(command_started=time.perf_counter() - seconds_ago)


def test_the_seconds_already_spent_come_out_of_the_given_limit():
    left = _budget_left(Budget(time_limit=10, node_limit=7), stack_with(Budget()),
                        started(4))
    assert 10 * LEAST_SOLVE_SHARE <= left.time_limit <= 6
    assert left.node_limit == 7


def test_the_stack_s_own_limit_counts_from_the_start_too():
    left = _budget_left(Budget(), stack_with(Budget(time_limit=10, node_limit=3)),
                        started(4))
    assert left.time_limit <= 6
    assert left.node_limit is None  # the stack's own node limit still applies (merged)


def test_a_limit_spent_on_reading_leaves_the_least_share():
    left = _budget_left(Budget(time_limit=1), stack_with(Budget()), started(5))
    assert left.time_limit == LEAST_SOLVE_SHARE


def test_without_a_time_limit_the_budget_is_left_as_given():
    given = Budget(node_limit=5)
    assert _budget_left(given, stack_with(Budget()), started(5)) is given


def test_a_handler_called_without_main_s_clock_keeps_the_whole_limit():
    given = Budget(time_limit=3)
    assert _budget_left(given, stack_with(Budget()), argparse.Namespace()) is given


def test_the_command_hands_the_solver_what_is_left(monkeypatch, capsys):
    seen: list[Budget] = []
    solve = Stack.solve

    def spy(self, instance, budget=None):
        seen.append(budget)
        return solve(self, instance, budget)

    monkeypatch.setattr(Stack, "solve", spy)
    assert main(["solve", str(example_mission_path()), "--time-limit", "30", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["status"] == "optimal"
    (budget,) = seen
    assert 30 * LEAST_SOLVE_SHARE <= budget.time_limit < 30
