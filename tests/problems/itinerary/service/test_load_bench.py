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
from maneuver.problems.itinerary.service import load_bench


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
