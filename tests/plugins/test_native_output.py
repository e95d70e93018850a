"""Native solvers never write to stdout or stderr, and ``--json`` is JSON only.

Two checks.  The file-descriptor silencer itself: bytes written straight to
descriptors 1 and 2 (as C and C++ code does, past Python's ``sys.stdout``) inside
:func:`native_output_silenced` never reach the process' streams, and what is written
before and after does, in order.  And every shipped stack of every problem, run by
``maneuver solve --json`` in a subprocess: stdout parses as one JSON document and
stderr holds no solver banner.  The itinerary stacks have the same check in
``tests/problems/itinerary/test_cli.py``; this one covers the DTNU and multi-criteria
stacks.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from maneuver.testing import plugin_host_for_tests, shipped_stacks, stack_or_skip

HOST = plugin_host_for_tests()
BANNER_WORDS = ("HiGHS", "Copyright", "Running", "CaDiCaL", "glucose")

SILENCER_SCRIPT = r"""
import ctypes, os, sys
from maneuver.plugins.backends.quiet import native_output_silenced
libc = ctypes.CDLL(None)
os.write(1, b"before-out\n"); os.write(2, b"before-err\n")
with native_output_silenced():
    os.write(1, b"hidden-fd-out\n"); os.write(2, b"hidden-fd-err\n")
    libc.printf(b"hidden-printf\n")  # buffered by the C library: flushed inside
    with native_output_silenced():  # nested: still silenced, restored once
        os.write(1, b"hidden-nested\n")
    os.write(1, b"hidden-after-nested\n")
os.write(1, b"after-out\n"); os.write(2, b"after-err\n")
print("python-after", flush=True)
"""


def test_the_silencer_hides_descriptor_writes_and_restores_the_streams() -> None:
    done = subprocess.run([sys.executable, "-c", SILENCER_SCRIPT], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["before-out", "after-out", "python-after"]
    assert done.stderr.split() == ["before-err", "after-err"]


def _solve_json(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "maneuver.cli.main", "solve", *args,
                           "--json"], capture_output=True, text=True, timeout=300)


def _check_clean(done: subprocess.CompletedProcess[str], stack: str) -> dict:
    assert done.returncode == 0, (stack, done.stderr)
    document = json.loads(done.stdout)  # exactly one JSON document, nothing around it
    for word in BANNER_WORDS:
        assert word not in done.stderr, (stack, done.stderr)
    return document


@pytest.mark.parametrize("stack", shipped_stacks(HOST, "dtnu"))
def test_every_dtnu_stack_prints_json_only(pm, stack: str) -> None:
    stack_or_skip(stack, pm)
    done = _solve_json("--example", "dtnu/cimatti-figure-6-2.json", "--stack", stack,
                       "--time-limit", "60")
    assert _check_clean(done, stack)["status"] == "controllable"


@pytest.fixture(scope="module")
def multicriteria_mission(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("multicriteria")
    done = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "generate",
                           "multicriteria", "--nodes", "15", "--count", "1", "--mandatory",
                           "2", "--seed", "3", "-o", str(folder)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return next(folder.glob("*.json"))


@pytest.mark.parametrize("stack", shipped_stacks(HOST, "multicriteria"))
def test_every_multicriteria_stack_prints_json_only(pm, multicriteria_mission: Path,
                                                    stack: str) -> None:
    stack_or_skip(stack, pm)
    done = _solve_json(str(multicriteria_mission), "--stack", stack, "--time-limit", "60")
    document = _check_clean(done, stack)
    assert document["status"] == "optimal"
    assert set(document["objectives"]) == {"distance", "expected_interventions"}
