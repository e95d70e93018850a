"""One rule for a time limit: ``Budget(...)``, a stack file's ``[budget] time_limit``
and ``maneuver solve --time-limit`` refuse the same values in the same words, each
naming where the value came from and showing it."""

from __future__ import annotations

import math

import pytest

from maneuver.budget import TIME_LIMIT_RULE, Budget, check_time_limit
from maneuver.cli.main import build_parser, main
from maneuver.config import parse_stack_text
from maneuver.errors import BudgetError, ConfigError
from maneuver.plugin_host import build_plugin_host

#: ``(Python value, TOML text, command-line text, how the value is shown)``.
BAD_TIME_LIMITS = [
    (0, "0", "0", "0"),
    (-1, "-1", "-1", "-1"),
    (-0.5, "-0.5", "-0.5", "-0.5"),
    (math.nan, "nan", "nan", "nan"),
    (math.inf, "inf", "inf", "inf"),
    (-math.inf, "-inf", "-inf", "-inf"),
    ("abc", '"abc"', "abc", "'abc'"),
]


@pytest.fixture(autouse=True)
def _no_autoload(monkeypatch):
    monkeypatch.setenv("MANEUVER_DISABLE_PLUGIN_AUTOLOAD", "1")


def _stack_text(time_limit: str) -> str:
    return f'problem = "p"\n[solver]\nname = "s"\n[budget]\ntime_limit = {time_limit}\n'


@pytest.mark.parametrize(("value", "toml", "typed", "shown"), BAD_TIME_LIMITS)
def test_budget_refuses(value, toml, typed, shown):
    with pytest.raises(BudgetError) as info:
        Budget(time_limit=value)
    assert isinstance(info.value, ValueError)
    assert str(info.value) == f"Budget: field 'time_limit': {TIME_LIMIT_RULE} (got {shown})"


@pytest.mark.parametrize(("value", "toml", "typed", "shown"), BAD_TIME_LIMITS)
def test_a_stack_file_refuses(value, toml, typed, shown):
    with pytest.raises(ConfigError) as info:
        parse_stack_text(_stack_text(toml), "s.toml")
    assert str(info.value) == (f"s.toml: field 'budget.time_limit': {TIME_LIMIT_RULE} "
                               f"(got {shown})")


@pytest.mark.parametrize(("value", "toml", "typed", "shown"), BAD_TIME_LIMITS)
def test_the_command_line_refuses(value, toml, typed, shown, capsys):
    with pytest.raises(SystemExit) as info:
        # the joined form: argparse would read a separate "-inf" as an option
        main(["solve", "x.json", f"--time-limit={typed}"])
    assert info.value.code == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0] == ("maneuver: error: solve: argument --time-limit: "
                        f"{TIME_LIMIT_RULE} (got '{typed}') (see 'maneuver solve --help')")


def test_a_boolean_is_no_number_of_seconds():
    with pytest.raises(BudgetError, match=TIME_LIMIT_RULE):
        Budget(time_limit=True)
    with pytest.raises(ConfigError, match=TIME_LIMIT_RULE):
        parse_stack_text(_stack_text("true"), "s.toml")


def test_an_integer_too_large_for_a_float_is_refused_in_the_same_words():
    with pytest.raises(BudgetError, match=TIME_LIMIT_RULE):
        Budget(time_limit=10 ** 400)


def test_the_entry_points_accept_the_same_values():
    parser = build_parser(build_plugin_host())
    for good in (1, 0.001, 2.5, 86_400):
        check_time_limit(good)
        assert Budget(time_limit=good).time_limit == good
        assert parse_stack_text(_stack_text(str(good)), "s.toml").budget.time_limit == good
        args = parser.parse_args(["solve", "x.json", "--time-limit", str(good)])
        assert args.time_limit == good
