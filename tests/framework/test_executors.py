"""Choosing an executor: registry lookup, options in TOML, the CLI options and errors."""

from __future__ import annotations

import argparse

import pytest

from maneuver.cli.main import main
from maneuver.errors import ConfigError, UnknownComponentError
from maneuver.executors import (
    add_executor_arguments,
    build_executor,
    executor_from_args,
    parse_option,
    parse_options,
)
from maneuver.plugin_host import build_plugin_host


@pytest.fixture(scope="module")
def host():
    return build_plugin_host(autoload=False)


def parse(*argv: str, default_workers: int | None = 1) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_executor_arguments(parser, default_workers=default_workers)
    return parser.parse_args(list(argv))


@pytest.mark.parametrize(("text", "expected"), [
    ("workers=4", ("workers", 4)),
    ("progress=false", ("progress", False)),
    ('address="tcp://10.0.0.1:8786"', ("address", "tcp://10.0.0.1:8786")),
    ("address=tcp://h:8786", ("address", "tcp://h:8786")),
    (" retries = 2 ", ("retries", 2)),
    ("ratio=0.5", ("ratio", 0.5)),
])
def test_option_values_are_toml_or_bare_strings(text, expected):
    assert parse_option(text) == expected


@pytest.mark.parametrize("text", ["workers", "=4", "workers=", 'address="tcp://', "a b=1",
                                  "sizes=[1, 2"])
def test_malformed_options_name_the_option_and_value(text):
    with pytest.raises(ConfigError, match="--executor-option") as caught:
        parse_option(text)
    assert "\n" not in str(caught.value)


def test_an_option_given_twice_is_refused():
    with pytest.raises(ConfigError, match="given twice"):
        parse_options(["workers=1", "workers=2"])


def test_build_executor_checks_options_against_the_config(host):
    executor = build_executor(host, "local", {"workers": 3}, source="test")
    assert executor.config.workers == 3
    with pytest.raises(ConfigError, match=r"executor\.wrokers.*did you mean 'workers'"):
        build_executor(host, "local", {"wrokers": 3}, source="test")
    with pytest.raises(ConfigError, match="expected int"):
        build_executor(host, "local", {"workers": "many"}, source="test")
    with pytest.raises(UnknownComponentError, match="known: dask, local"):
        build_executor(host, "nope", {}, source="test")


def test_defaults_apply_only_to_fields_the_executor_has(host):
    executor = build_executor(host, "local", {"progress": True}, source="test",
                              defaults={"progress": False, "workers": 2, "colour": "red"})
    assert executor.config.progress is True and executor.config.workers == 2


def test_workers_shortcut_and_default(host):
    assert executor_from_args(parse(), host).config.workers == 1
    assert executor_from_args(parse(default_workers=None), host).config.workers == 0
    assert executor_from_args(parse("--workers", "3"), host).config.workers == 3
    assert executor_from_args(parse("--executor-option", "workers=2"), host).config.workers == 2
    assert executor_from_args(parse("--workers", "2", "--executor-option", "workers=2"),
                              host).config.workers == 2
    with pytest.raises(ConfigError, match="disagree"):
        executor_from_args(parse("--workers", "3", "--executor-option", "workers=2"), host)


def test_dask_is_chosen_by_name(host):
    pytest.importorskip("distributed",
                        reason="needs the 'dist' extra: pip install 'maneuver[dist]'")
    executor = executor_from_args(parse("--executor", "dask", "--workers", "2",
                                        "--executor-option", "address=tcp://h:8786"), host)
    assert type(executor).__name__ == "DaskExecutor"
    assert (executor.config.workers, executor.config.address) == (2, "tcp://h:8786")


@pytest.mark.parametrize(("argv", "message"), [
    (["--executor-option", "workers"], "--executor-option: expected KEY=VALUE"),
    (["--executor-option", "wrokers=2"], "did you mean 'workers'"),
    (["--executor-option", "workers=lots"], "expected int (got 'lots')"),
    (["--executor", "nope"], "unknown executor 'nope'"),
])
@pytest.mark.parametrize("bench_name", ["itinerary", "dtnu"])
def test_bad_executor_options_are_one_line_cli_errors(bench_name, argv, message, tmp_path,
                                                      capsys):
    code = main(["bench", bench_name, "--out", str(tmp_path / "out"), *argv])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2
    assert len(err) == 1 and err[0].startswith("maneuver: error: ") and message in err[0]
    assert not (tmp_path / "out").exists()  # refused before any work
