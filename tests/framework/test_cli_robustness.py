"""The CLI's usage errors, help, version and listings."""

from __future__ import annotations

import argparse

import pytest

from maneuver import Result, Status
from maneuver.cli.main import build_parser, main, version
from maneuver.plugin_host import build_plugin_host


@pytest.fixture(autouse=True)
def _no_autoload(monkeypatch):
    monkeypatch.setenv("MANEUVER_DISABLE_PLUGIN_AUTOLOAD", "1")


@pytest.mark.parametrize("argv", [
    ["solve", "x.json", "--time-limit", "-1"],
    ["solve", "x.json", "--time-limit", "0"],
    ["solve", "x.json", "--node-limit", "abc"],
    ["no-such-command"],
    ["stacks", "--bogus"],
    ["generate", "itinerary", "graph", "--nodes", "many"],
])
def test_every_usage_error_is_one_line_with_exit_code_2(argv, capsys):
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("maneuver: error: ")
    assert "usage:" not in captured.err
    assert captured.out == ""


def test_the_time_limit_error_names_the_option_and_the_value(capsys):
    with pytest.raises(SystemExit):
        main(["solve", "x.json", "--time-limit", "-1"])
    err = capsys.readouterr().err
    assert "--time-limit" in err and "'-1'" in err


def test_version(capsys):
    assert main(["--version"]) == 0
    out = capsys.readouterr().out.strip()
    assert out == f"maneuver {version()}"
    assert version()[0].isdigit()


def test_version_through_the_parser(capsys):
    with pytest.raises(SystemExit) as info:
        build_parser(build_plugin_host()).parse_args(["--version"])
    assert info.value.code == 0
    assert capsys.readouterr().out.startswith("maneuver ")


def _parsers(parser: argparse.ArgumentParser, path: str = "maneuver"):
    parser.populate()  # a subcommand's options are added when it is first parsed
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, f"{path} {name}")


def test_framework_options_all_have_help_and_show_defaults():
    parser = build_parser(build_plugin_host())
    framework_commands = {"maneuver", "maneuver solve", "maneuver plugins",
                          "maneuver stacks", "maneuver demo", "maneuver generate",
                          "maneuver bench"}
    for path, sub in _parsers(parser):
        assert sub.formatter_class.__name__ == "_HelpFormatter", path
        if path not in framework_commands:
            continue
        for action in sub._actions:
            if isinstance(action, argparse._SubParsersAction):
                continue
            assert action.help, (path, action.option_strings or action.dest)


def test_every_shipped_option_has_a_help_text():
    """Not only ``(default: ...)``: a line that says what the option does."""
    missing = []
    for path, sub in _parsers(build_parser(build_plugin_host())):
        for action in sub._actions:
            if isinstance(action, argparse._SubParsersAction) or action.help == argparse.SUPPRESS:
                continue
            text = (action.help or "").strip()
            if not text or text.startswith("(default"):
                missing.append(f"{path} {'/'.join(action.option_strings) or action.dest}")
    assert missing == []


def test_help_shows_defaults(capsys):
    parser = build_parser(build_plugin_host())
    sub = dict(_parsers(parser))["maneuver solve"]
    text = sub.format_help()
    assert "default: the stack's budget.time_limit" in " ".join(text.split())
    # a plugin option with a non-None default shows it without saying so itself
    probe = type(sub)()
    probe.add_argument("--count", type=int, default=7, help="how many")
    probe.add_argument("--bare", default="x")
    text = probe.format_help()
    assert "how many (default: 7)" in text and "(default: x)" in text


def test_stacks_marks_aliases(capsys):
    assert main(["stacks"]) == 0
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert "(alias of itinerary/default)" in lines["itinerary"]
    assert "(alias of dtnu/ts)" in lines["dtnu"]
    assert "alias" not in lines["itinerary/dp"]


def test_plugins_columns_stay_aligned_with_unavailable_rows(monkeypatch, capsys, needy_host):
    from maneuver.cli import main as cli

    monkeypatch.setattr(cli, "build_plugin_host", lambda: needy_host)
    assert main(["plugins"]) == 0
    rows = [line for line in capsys.readouterr().out.splitlines()
            if line.startswith("  ") and " from " in line]
    columns = {line.index(" from ") for line in rows}
    assert len(columns) == 1, rows
    assert any("unavailable: needs definitely_not_a_module_xyz" in row for row in rows)


def test_every_result_prints_readably():
    result = Result(Status.FEASIBLE, {"choice": [1, 2]}, 5.0, 4.0, solver="third",
                    message="time limit reached", stats={"total_seconds": 0.5})
    text = str(result)
    assert "Result(" not in text
    assert text == result.to_text()
    for piece in ("status: feasible", "objective: 5", "bound: 4 (gap 20.00%)",
                  "message: time limit reached", "solver: third", "choice: [1, 2]"):
        assert piece in text, piece
    assert str(Result("unknown")) == "status: unknown"


def test_a_third_party_result_is_printed_as_text(monkeypatch, tmp_path, capsys):
    import json
    import sys

    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    import toy_plugin

    host = build_plugin_host(autoload=False, extra_plugins=[("toy", toy_plugin)])
    from maneuver.cli import main as cli

    monkeypatch.setattr(cli, "build_plugin_host", lambda: host)
    stack = tmp_path / "toy.toml"
    stack.write_text('problem = "toy"\n[solver]\nname = "toy_exhaustive"\n')
    instance = tmp_path / "toy.json"
    instance.write_text(json.dumps({"groups": [[3, 1], [5, 4]]}))
    assert main(["solve", str(instance), "--stack", str(stack)]) == 0
    out = capsys.readouterr().out
    assert "Result(" not in out and "status: optimal" in out and "objective: 5" in out
