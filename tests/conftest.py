"""Shared fixtures: a plugin host with entry-point autoload off; one torch thread for
the modules that train tiny networks; the check of a one-line command error; Python run
in a fresh interpreter; random text mutations for the fuzz tests."""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Callable, Sequence

import pytest
from hypothesis import strategies as st

from maneuver.plugin_host import PluginHost
from maneuver.testing import plugin_host_for_tests


@pytest.fixture(scope="session")
def pm() -> PluginHost:
    """Built-in plugins only; third-party entry points are not loaded."""
    return plugin_host_for_tests()


@pytest.fixture
def one_torch_thread():
    """Tiny networks: intra-op threads only contend (on a shared 2-core machine a
    training step took 100x longer with 2 threads than with 1).  Modules that train
    use it with ``pytestmark = pytest.mark.usefixtures("one_torch_thread")``."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)


@pytest.fixture
def one_line_error(capsys: pytest.CaptureFixture[str]) -> Callable[..., str]:
    """``one_line_error(*fragments)``: what was written on stderr since the last read is
    one line ``maneuver: error: ...`` holding every fragment; returns that line."""
    def check(*fragments: str) -> str:
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("maneuver: error: "), err
        for fragment in fragments:
            assert fragment in err[0], (fragment, err[0])
        return err[0]

    return check


def _python_output(code: str) -> str:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    return done.stdout.strip()


@pytest.fixture(scope="session")
def python_output() -> Callable[[str], str]:
    """``python_output(code)``: what ``python -c code`` prints (stripped), run in a fresh
    interpreter (nothing imported yet); a failing run raises."""
    return _python_output


#: A number of a JSON, Python or TOML text.
NUMBER = re.compile(r"-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


def _mutated_text(draw: st.DrawFn, text: str, alphabet: st.SearchStrategy[str], *,
                  insert: int = 8, delete: int = 20, duplicate: int = 80,
                  extremes: Sequence[str] = ()) -> str:
    kinds = ["flip", "insert", "delete", "dup"]
    if extremes:
        kinds += ["number", "number"]
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(kinds))
        position = draw(st.integers(0, max(len(text) - 1, 0)))
        if kind == "flip" and text:
            text = text[:position] + draw(alphabet) + text[position + 1:]
        elif kind == "insert":
            text = text[:position] + draw(st.text(alphabet, max_size=insert)) + text[position:]
        elif kind == "delete":
            text = text[:position] + text[position + draw(st.integers(1, delete)):]
        elif kind == "number":
            numbers = list(NUMBER.finditer(text))
            if numbers:
                match = numbers[draw(st.integers(0, len(numbers) - 1))]
                text = text[:match.start()] + draw(st.sampled_from(extremes)) \
                    + text[match.end():]
        else:  # duplicate a slice: duplicate keys, repeated lines, nodes or edges
            size = draw(st.integers(1, duplicate))
            text = text[:position] + text[position:position + size] + text[position:]
    return text


@pytest.fixture(scope="session")
def mutate_text() -> Callable[..., str]:
    """``mutate_text(draw, text, alphabet, insert=8, delete=20, duplicate=80,
    extremes=())``, in a Hypothesis composite: ``text`` after one to four random
    mutations: a character of ``alphabet`` put in place of another, up to ``insert`` of
    them inserted, up to ``delete`` characters deleted, up to ``duplicate`` repeated
    and, where ``extremes`` are given, a number swapped for one of them."""
    return _mutated_text
