"""Listing commands import no solver: registration goes through lazy references.

``maneuver --help``, ``maneuver stacks`` and ``maneuver plugins`` load every plugin's
specs; with :class:`maneuver.specs.Lazy` factories and deferred subcommand options
they must not import numpy, scipy, networkx, highspy, cvxpy or torch (those cost
most of a second before anything is printed).  Counted in a fresh interpreter.
"""

from __future__ import annotations

import json
import subprocess
import sys
from dataclasses import dataclass

import pytest

from maneuver.options import build_options
from maneuver.specs import Lazy, lazy, resolve

HEAVY = ("numpy", "scipy", "networkx", "highspy", "cvxpy", "torch", "pysat", "distributed")

PROBE = """
import json, sys
from contextlib import redirect_stdout
from io import StringIO
from maneuver.cli.main import main
with redirect_stdout(StringIO()):
    try:
        code = main(sys.argv[1:])
    except SystemExit as done:
        code = done.code
heavy = sorted({m.split('.')[0] for m in sys.modules} & set(HEAVY_MODULES))
print(json.dumps({"code": code, "heavy": heavy}))
""".replace("HEAVY_MODULES", repr(HEAVY))


@pytest.mark.parametrize("arguments", [
    ["--help"], ["stacks"], ["plugins"], ["bench", "--help"], ["generate", "--help"],
])
def test_listing_commands_import_no_solver(arguments: list[str]) -> None:
    done = subprocess.run([sys.executable, "-c", PROBE, *arguments], capture_output=True,
                          text=True, timeout=120, check=True)
    report = json.loads(done.stdout.strip().splitlines()[-1])
    assert report["code"] in (0, None), done.stderr
    assert report["heavy"] == [], f"'maneuver {' '.join(arguments)}' imported {report['heavy']}"


def test_a_subcommand_help_still_lists_its_options() -> None:
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "bench", "itinerary",
                           "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert "--time-limit" in done.stdout and "--resume" in done.stdout


@dataclass(frozen=True)
class _Options:
    depth: int = 3


def test_lazy_reference_resolves_and_calls() -> None:
    reference = lazy(f"{__name__}:_Options")
    assert resolve(reference) is _Options
    assert reference(depth=4) == _Options(depth=4)
    assert resolve(_Options) is _Options
    assert build_options(reference, {"depth": 5}, source="s.toml", table="solver") == _Options(5)
    assert "Lazy(" in repr(reference)


def test_lazy_reference_is_checked() -> None:
    with pytest.raises(ValueError, match=r"package\.module:name"):
        Lazy("no_colon_here")
    with pytest.raises(AttributeError):
        lazy(f"{__name__}:missing_name").resolve()
