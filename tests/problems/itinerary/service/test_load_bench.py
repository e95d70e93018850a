"""A smoke run of ``maneuver bench serve`` at tiny sizes (not a timed test)."""

from __future__ import annotations

import argparse
import csv
import importlib.util
import json
from pathlib import Path

import pytest

pytest.importorskip("fastapi", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")
pytest.importorskip("uvicorn", reason="the serve extra is not installed: pip install "
                                      "'maneuver[serve]'")

from maneuver.errors import ConfigError
from maneuver.problems.itinerary.experiments import load_bench


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    load_bench.add_arguments(parser)
    return parser.parse_args(list(argv))


def test_tiny_load_run_writes_every_row_without_errors(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    args = _args("--clients", "3", "--requests", "24", "--nodes", "60", "--mandatory", "4",
                 "--missions", "8", "--warmup", "3", "--think", "0", "--workers", "1",
                 "--out", str(tmp_path))
    assert load_bench.run(args) == 0
    with (tmp_path / "serve.csv").open(encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 24
    assert sorted(int(r["request"]) for r in rows) == list(range(24))
    assert {r["http_status"] for r in rows} == {"200"}
    assert {r["equal"] for r in rows} == {"True"}
    assert {r["client"] for r in rows} == {"0", "1", "2"}
    summary = json.loads((tmp_path / "serve.json").read_text())
    assert summary["errors"] == 0 and summary["equal"] == 24
    if importlib.util.find_spec("matplotlib") is not None:
        assert (tmp_path / "serve.png").stat().st_size > 0
    out = capsys.readouterr().out
    assert "p50" in out and "p99" in out and "target" in out


@pytest.mark.parametrize(("argv", "field"), [(("--clients", "0"), "--clients"),
                                             (("--nodes", "5", "--mandatory", "12"),
                                              "--mandatory"),
                                             (("--think", "-1"), "--think")])
def test_bad_options_are_refused(tmp_path: Path, argv: tuple[str, ...], field: str) -> None:
    with pytest.raises(ConfigError, match=field):
        load_bench.run(_args(*argv, "--out", str(tmp_path)))


def _main_error(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    """Run ``maneuver bench serve ARGV`` through the CLI; the one line it printed to
    stderr (asserted: exit code 2, one line, nothing run)."""
    from maneuver.cli.main import main

    code = main(["bench", "serve", "--nodes", "20", "--mandatory", "2", "--requests", "2",
                 *argv])
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if not line.startswith("maneuver: warning")]
    assert code == 2, err
    assert len(lines) == 1, err
    assert lines[0].startswith("maneuver: error: ")
    return lines[0]


@pytest.mark.parametrize(("argv", "expected"), [
    (("--workers", "0"), ("--workers", "(got 0)")),
    (("--workers", "65"), ("--workers", "(got 65)")),
    (("--seed", "-1"), ("--seed", ">= 0", "(got -1)")),
    (("--stack", "itinerary/zzz"), ("--stack", "unknown stack", "'itinerary/zzz'")),
    (("--stack", "itinerary/defualt"), ("--stack", "did you mean 'itinerary/default'",)),
    (("--stack", "dtnu/ts"), ("--stack", "not an itinerary stack", "'dtnu/ts'")),
])
def test_bad_options_through_the_cli_are_one_line_and_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: tuple[str, ...],
        expected: tuple[str, ...]) -> None:
    line = _main_error(capsys, *argv, "--out", str(tmp_path / "out"))
    for text in expected:
        assert text in line
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_out_that_is_a_file_is_refused_before_any_work(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    existing = tmp_path / "serve-results"
    existing.write_text("keep me\n")
    line = _main_error(capsys, "--out", str(existing))
    assert "--out" in line and "is a file, not a folder" in line and str(existing) in line
    assert existing.read_text() == "keep me\n"
    inside = tmp_path / "folder"
    (inside / "serve.csv").mkdir(parents=True)
    line = _main_error(capsys, "--out", str(inside))
    assert "--out" in line and "serve.csv is a folder, not a file" in line


def test_a_server_refusing_to_start_is_reported_on_one_line(tmp_path: Path) -> None:
    log = tmp_path / "server.log"
    log.write_text("graph loaded\nmaneuver: error: maneuver serve: field '--stack': "
                   "needs torch\n\n")
    assert load_bench._last_line(log) == "maneuver serve: field '--stack': needs torch"
