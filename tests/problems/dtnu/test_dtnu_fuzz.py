"""Fuzzing the DTNU readers: random mutations of valid files either read
back as DTNUs or raise a :class:`~maneuver.errors.ManeuverError`, never another
exception (no ``RecursionError``, ``MemoryError``, ``OverflowError``, ``TypeError``...)
and never a hang."""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from maneuver.errors import ManeuverError
from maneuver.problems.dtnu.formats.io import EXAMPLES, read_dtnus
from maneuver.problems.dtnu.model import DTNU

THESIS = ("Set of controllables = [0, 1, 2]\n"
          "Set of uncontrollables = [3]\n"
          "Set of free constraints = [[[1, 0, Decimal('1'), Decimal('6')]], "
          "[[2, Decimal('7'), 9]], [[2, 0, 0.5, 8], [1, -3, Decimal('inf')]]]\n"
          "Set of contingency links = {0: [3, [[Decimal('5'), Decimal('20')]]]}\n"
          "\n"
          "Set of controllables = [0]\n"
          "Set of uncontrollables = []\n"
          "Set of free constraints = [[[0, 1, 2]]]\n"
          "Set of contingency links = {}\n")

CIMATTI = ("# N M\n4 3\na0 c\na1 c\na2 c\nu3 u\n1 f a0 a1 1 6\n2 f a1 u3 0 2 a2 u3 0 10\n"
           "1 c a0 u3 5 20\n")

SOURCES = [(path.name, path.read_text(encoding="utf-8"))
           for path in sorted(EXAMPLES.glob("*.json"))]
SOURCES += [("thesis.txt", THESIS), ("cimatti.dtnu", CIMATTI)]
assert len(SOURCES) >= 4

EXTREMES = ["1e999999999", "-1e999999999", "1e-999999999", "1e400", "-1e400", '"1e400"',
            "1" + "0" * 400, "9" * 5000, "1e30", "9.99e30", "1e31", "0.1", "-0", "0",
            "NaN", "Infinity", '"inf"', '"-inf"', "inf", '"1/0"', "1/3", '"p/q"',
            "Decimal('1e999999999')", "Decimal('nan')", "Decimal(1e400)", "True", "None",
            "null", "[]", "{}", '""', "-" * 3000 + "1", "[" * 3000 + "]" * 3000,
            "1" * 41, "0." + "0" * 60 + "1", "²", "1_0", "1e", ".", "'a'",
            "1/" + "7" * 400]
ALPHABET = st.sampled_from([*"0123456789-+.eE/[]{}(),:\"' \n#acfuDecimalinf", "\x00"])


@st.composite
def mutated(draw: st.DrawFn, mutate_text: Callable[..., str]) -> tuple[str, str]:
    """A source file (its name keeps the format detection honest, or is changed to make
    the reader guess) and its text after a few random mutations."""
    name, text = draw(st.sampled_from(SOURCES))
    text = mutate_text(draw, text, ALPHABET, duplicate=60, extremes=EXTREMES)
    suffix = draw(st.sampled_from([Path(name).suffix, Path(name).suffix, ".txt", ""]))
    return f"fuzz{suffix}", text


@pytest.mark.filterwarnings("error")  # a warning (SyntaxWarning of ast...) is a failure too
@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.data())
def test_mutated_dtnu_files_read_or_raise_a_maneuver_error(mutate_text: Callable[..., str],
                                                           data: st.DataObject) -> None:
    name, text = data.draw(mutated(mutate_text))
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / name
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        started = time.perf_counter()
        try:
            dtnus = read_dtnus(path)
        except ManeuverError as error:
            assert str(error)
        else:
            assert isinstance(dtnus, list) and all(isinstance(d, DTNU) for d in dtnus)
        assert time.perf_counter() - started < 5.0


def test_the_sources_read_unchanged() -> None:
    """The fuzz test starts from valid files."""
    with tempfile.TemporaryDirectory() as folder:
        for name, text in SOURCES:
            path = Path(folder) / name
            path.write_text(text, encoding="utf-8")
            assert read_dtnus(path)
