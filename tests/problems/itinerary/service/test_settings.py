"""Settings of ``maneuver serve``: flags over environment over defaults; one line, exit 2."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import pytest

from maneuver.errors import ConfigError
from maneuver.problems.itinerary.service import cli
from maneuver.problems.itinerary.service.settings import Settings, settings_from_args


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    cli.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_defaults(graph_file: Path) -> None:
    settings = settings_from_args(_args("--graph", str(graph_file)), environ={})
    assert settings.host == "127.0.0.1"
    assert settings.port == 8000
    assert settings.stacks == ("itinerary/default",)
    assert settings.capacity == settings.workers + settings.max_queue


def test_environment_then_flags(graph_file: Path, tmp_path: Path) -> None:
    other = tmp_path / "other.json"
    other.write_text(graph_file.read_text())
    environ = {"MANEUVER_SERVE_GRAPHS": os.pathsep.join([str(graph_file), str(other)]),
               "MANEUVER_SERVE_PORT": "9001", "MANEUVER_SERVE_HOST": "0.0.0.0",
               "MANEUVER_SERVE_MAX_TIME_LIMIT": "2.5", "MANEUVER_SERVE_POOL": "thread",
               "MANEUVER_SERVE_STACKS": "itinerary/dp, itinerary/bnb"}
    from_env = settings_from_args(_args(), environ)
    assert from_env.graphs == (graph_file, other)
    assert (from_env.port, from_env.host, from_env.max_time_limit, from_env.pool) == (
        9001, "0.0.0.0", 2.5, "thread")
    assert from_env.stacks == ("itinerary/dp", "itinerary/bnb")
    flags = settings_from_args(_args("--port", "9002", "--graph", str(other),
                                     "--stack", "itinerary/astar"), environ)
    assert (flags.port, flags.graphs, flags.stacks) == (9002, (other,), ("itinerary/astar",))


@pytest.mark.parametrize(("argv", "environ", "named"), [
    ((), {}, "--graph"),
    (("--graph", "no/such/file.json"), {}, "--graph"),
    (("--port", "70000"), {}, "--port"),
    (("--workers", "0"), {}, "--workers"),
    (("--max-queue", "-1"), {}, "--max-queue"),
    (("--max-time-limit", "0"), {}, "--max-time-limit"),
    (("--max-time-limit", "inf"), {}, "--max-time-limit"),
    ((), {"MANEUVER_SERVE_PORT": "eighty"}, "MANEUVER_SERVE_PORT"),
    ((), {"MANEUVER_SERVE_POOL": "fibers"}, "MANEUVER_SERVE_POOL"),
])
def test_bad_settings_name_the_flag_and_value(graph_file: Path, argv: tuple[str, ...],
                                              environ: dict[str, str], named: str) -> None:
    if argv != () and argv[0] != "--graph":
        argv = ("--graph", str(graph_file), *argv)
    elif not argv and environ:
        argv = ("--graph", str(graph_file))
    with pytest.raises(ConfigError) as error:
        settings_from_args(_args(*argv), environ)
    assert named in str(error.value)
    assert "\n" not in str(error.value)


def test_settings_refuse_wrong_types(graph_file: Path) -> None:
    with pytest.raises(ConfigError, match="--workers"):
        Settings(graphs=(graph_file,), workers=True)


def test_cli_bad_setting_is_one_line_and_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["--graph", "no/such/file.json"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no/such/file.json" in err
    assert "Traceback" not in err


def test_cli_unknown_stack_is_one_line_and_exit_2(graph_file: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("fastapi")
    assert cli.main(["--graph", str(graph_file), "--stack", "itinerary/nope"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "itinerary/nope" in err


def test_cli_bad_graph_file_is_one_line_and_exit_2(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    pytest.importorskip("fastapi")
    bad = tmp_path / "broken.json"
    bad.write_text('{"nodes": [{"id": 0}], "links": [{"source": 0, "target": 7}]}')
    assert cli.main(["--graph", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "broken.json" in err


def test_two_graphs_of_one_stem_are_refused(graph_file: Path, tmp_path: Path) -> None:
    pytest.importorskip("fastapi")
    from maneuver.problems.itinerary.service.graphs import load_graphs

    twin = tmp_path / "terrain.json"
    twin.write_text(graph_file.read_text())
    with pytest.raises(ConfigError, match="two graph files named 'terrain'"):
        load_graphs((graph_file, twin), None)


def test_without_the_serve_extra_the_error_names_it(graph_file: Path,
                                                    monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]
                                                    ) -> None:
    import sys

    monkeypatch.setitem(sys.modules, "uvicorn", None)  # as if not installed
    assert cli.main(["--graph", str(graph_file)]) == 2
    err = capsys.readouterr().err
    assert "uvicorn" in err and "maneuver[serve]" in err and err.count("\n") == 1


def test_the_command_and_benchmark_run_through_the_maneuver_cli(
        graph_file: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Registered as plugin.py will register them (under probe names here, so that
    the real registration does not collide): a bad setting is one line, exit 2."""
    import types

    import maneuver
    from maneuver.cli.main import main
    from maneuver.problems.itinerary.experiments import load_bench
    from maneuver.specs import BenchmarkSpec, CommandSpec
    from maneuver.testing import fake_entry_points

    module = types.ModuleType("serve_probe")
    module.maneuver_register_commands = maneuver.hookimpl(
        lambda: [CommandSpec(name="serve-probe", add_arguments=cli.add_arguments,
                             run=cli.run)], specname="maneuver_register_commands")
    module.maneuver_register_benchmarks = maneuver.hookimpl(
        lambda: [BenchmarkSpec(name="serve-probe", add_arguments=load_bench.add_arguments,
                               run=load_bench.run)], specname="maneuver_register_benchmarks")
    fake_entry_points(monkeypatch, {"serve_probe": module})
    monkeypatch.delenv("MANEUVER_DISABLE_PLUGIN_AUTOLOAD", raising=False)
    assert main(["serve-probe", "--graph", str(graph_file), "--workers", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--workers / MANEUVER_SERVE_WORKERS" in err
    assert main(["bench", "serve-probe", "--clients", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--clients" in err
