"""The option helpers every batch command shares (maneuver.batch): list values are
parsed one way, and a bad one is refused naming the flag and the value."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from maneuver.batch import (
    RESUME_HELP,
    add_batch_arguments,
    comma_names,
    distinct_integers,
    integer_range,
)
from maneuver.errors import ConfigError


def test_comma_names_drop_blanks_and_spaces():
    assert comma_names(" a, b ,,c ") == ["a", "b", "c"]
    assert comma_names("") == []


@pytest.mark.parametrize(("text", "expected"), [("5", (5, 5)), ("5-12", (5, 12)),
                                                ("0-3", None), ("7-5", None), ("x", None),
                                                ("5-", None)])
def test_integer_range(text, expected):
    if expected is None:
        with pytest.raises(ConfigError) as raised:
            integer_range(text, "--counts", example="5-12")
        assert "--counts" in str(raised.value) and text in str(raised.value)
    else:
        assert integer_range(text, "--counts") == expected


def test_integer_range_with_zero_allowed():
    assert integer_range("0-2", "--uncontrollables", low=0) == (0, 2)


@pytest.mark.parametrize("text", ["", "1,1", "0,2", "3,x", "5,20"])
def test_distinct_integers_refuse(text):
    with pytest.raises(ConfigError, match=r"distinct integers in 1\.\.10"):
        distinct_integers(text, "--depths", high=10, example="1,5")


def test_distinct_integers_keep_the_order_given():
    assert distinct_integers("700,300,500", "--sizes", example="300,500") == [700, 300, 500]
    with pytest.raises(ConfigError, match=">= 1"):
        distinct_integers("0", "--sizes", example="300")


def test_batch_arguments_end_every_batch_command():
    parser = argparse.ArgumentParser()
    add_batch_arguments(parser, out=Path("bench-out/x"), out_help="where the files go")
    args = parser.parse_args([])
    assert args.out == Path("bench-out/x") and args.resume is False
    assert parser.parse_args(["--resume", "--out", "o"]).out == Path("o")
    helps = {action.dest: action.help for action in parser._actions}
    assert helps["resume"] == RESUME_HELP and helps["out"] == "where the files go"
    assert "executor" in helps and "workers" in helps
