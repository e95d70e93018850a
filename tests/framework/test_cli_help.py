"""Every option of every ``maneuver`` command, plugins' included, states its default
in its help line (docs/cli.md says so): walked over the whole parser tree."""

from __future__ import annotations

import argparse
import functools

import pytest

from maneuver.cli.main import ManeuverArgumentParser, build_parser
from maneuver.plugin_host import build_plugin_host


def _walk(parser: argparse.ArgumentParser, prog: str):
    if isinstance(parser, ManeuverArgumentParser):
        parser.populate()
    yield prog, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, f"{prog} {name}")


@functools.cache
def _parsers():
    return tuple(_walk(build_parser(build_plugin_host()), "maneuver"))


def _help_lines(parser: argparse.ArgumentParser):
    formatter = parser._get_formatter()
    for action in parser._actions:
        if not action.option_strings or action.help is argparse.SUPPRESS:
            continue
        if isinstance(action, argparse._HelpAction | argparse._VersionAction):
            continue
        text = formatter._expand_help(action) if action.help else ""
        yield "/".join(action.option_strings), " ".join(text.split())


def test_the_walk_reaches_every_command_and_their_options():
    progs = {prog for prog, _ in _parsers()}
    for expected in ("maneuver solve", "maneuver generate itinerary instances",
                     "maneuver train itinerary", "maneuver bench dtnu", "maneuver serve",
                     "maneuver examples", "maneuver perroquet"):
        assert expected in progs
    options = [name for _, parser in _parsers() for name, _ in _help_lines(parser)]
    assert "--json" in options and "--executor-option" in options
    assert len(options) > 150


@pytest.mark.parametrize("prog", sorted({prog for prog, _ in _parsers()}))
def test_every_option_states_its_default(prog):
    parser = dict(_parsers())[prog]
    missing = [f"{name}: {text!r}" for name, text in _help_lines(parser)
               if "default" not in text.lower()]
    assert not missing, f"{prog}: options whose help does not state a default: {missing}"


def test_flags_and_unset_options_say_so():
    solve = dict(_parsers())["maneuver solve"]
    lines = dict(_help_lines(solve))
    assert lines["--json"].endswith("(default: off)")
    assert lines["--plot"].endswith("(default: none)")
