"""DTNU input limits: huge numbers, duplicate keys, deep nesting, option
bounds.  Each case has its regression test;
every refusal is a one-line :class:`~maneuver.errors.InputError` naming the place."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from decimal import Decimal
from fractions import Fraction
from pathlib import Path

import pytest

from maneuver.budget import Budget
from maneuver.errors import ConfigError, InputError
from maneuver.plugins.backends.temporal.time_values import (
    MAX_EXPONENT,
    MAX_SIGNIFICANT_DIGITS,
    to_time,
)
from maneuver.problems.dtnu.components.solver import MAX_VALIDATION_SAMPLES, TreeSearchOptions
from maneuver.problems.dtnu.formats.io import EXAMPLES, read_dtnu, read_dtnus
from maneuver.problems.dtnu.instance_checks import build_dtnu
from maneuver.problems.dtnu.scenarios.perroquet import perroquet
from maneuver.stack import load_stack

HUGE = "1e999999999"
"""20 bytes that used to make ``Fraction`` build ``10**999999999`` (minutes, then memory)."""

THESIS = ("Set of controllables = [0, 1, 2]\n"
          "Set of uncontrollables = [3]\n"
          "Set of free constraints = [[[1, 0, Decimal('1'), Decimal('6')]], "
          "[[2, Decimal('7'), 9]]]\n"
          "Set of contingency links = {0: [3, [[Decimal('5'), Decimal('20')]]]}\n")

CIMATTI = ("4 3\na0 c\na1 c\na2 c\nu3 u\n1 f a0 a1 1 6\n2 f a1 u3 0 2 a2 u3 0 10\n"
           "1 c a0 u3 5 20\n")


def _json_dtnu(lower: object) -> dict[str, object]:
    return {"controllables": ["a", "b"],
            "constraints": [{"disjuncts": [{"later": "b", "earlier": "a", "lower": lower,
                                            "upper": "inf"}]}]}


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _refused(path: Path, *needles: str) -> str:
    """Read ``path`` within a second; it must raise a one-line InputError."""
    started = time.perf_counter()
    with pytest.raises(InputError) as caught:
        read_dtnus(path)
    assert time.perf_counter() - started < 1.0
    message = str(caught.value)
    assert "\n" not in message and str(path) in message
    for needle in needles:
        assert needle in message
    return message


# -- to_time: the one converter ---------------------------------------------------------


@pytest.mark.parametrize("value", [HUGE, "-1e999999999", "1e-999999999", Decimal(HUGE),
                                   "1e400", Decimal("1e400"), "1" + "0" * 400,
                                   "1" * (MAX_SIGNIFICANT_DIGITS + 1), "1e31", 1e300,
                                   5e-324, "0e" + "9" * 20, "1/" + "3" * 400])
def test_to_time_refuses_beyond_the_limits_at_once(value: object) -> None:
    started = time.perf_counter()
    with pytest.raises(ValueError, match="time value"):
        to_time(value)
    assert time.perf_counter() - started < 0.1


@pytest.mark.parametrize(("value", "expected"), [
    ("1e30", Fraction(10) ** 30), ("9.99e30", Fraction(999, 100) * Fraction(10) ** 30),
    ("1e-30", Fraction(1, 10 ** 30)),
    ("1" * 10 + "." + "1" * 30, Fraction(int("1" * 40), 10 ** 30)),
    ("1.5e3", Fraction(1500)), ("0e999", Fraction(0)), (".5", Fraction(1, 2)),
    ("1_000.5", Fraction(2001, 2)), ("-0.000100", Fraction(-1, 10_000)),
    ("12/30", Fraction(2, 5)), (Decimal("2.50E+2"), Fraction(250)), (1e30, Fraction(10) ** 30),
])
def test_to_time_reads_what_is_within_the_limits_exactly(value: object,
                                                         expected: Fraction) -> None:
    assert to_time(value) == expected
    assert MAX_EXPONENT == 30


def test_to_time_as_a_bound_holds_ints_and_fractions_to_the_magnitude_limit() -> None:
    """Exact ints and fractions pass ``to_time`` unchanged (the search's integer units
    may be large); as a file's bound (``bound=True``) they must be below 1e31."""
    assert to_time(10 ** 400) == 10 ** 400
    for value in (10 ** 31, -(10 ** 31), Fraction(10 ** 40, 3), "7" * 32 + "/1"):
        with pytest.raises(ValueError, match="out of range"):
            to_time(value, bound=True)
    assert to_time(10 ** 31 - 1, bound=True) == 10 ** 31 - 1
    assert to_time("inf", bound=True) == float("inf")


# -- 1. a 20-byte number hangs no format ----------------------------------------------------


@pytest.mark.parametrize("lower", [HUGE, "json-number"])
def test_json_huge_exponent_is_refused(tmp_path: Path, lower: str) -> None:
    text = json.dumps(_json_dtnu(HUGE))
    if lower == "json-number":
        text = text.replace(f'"{HUGE}"', HUGE)
    path = _write(tmp_path, "huge.json", text)
    _refused(path, "constraints[0].disjuncts[0].lower", "out of range")


def test_thesis_huge_exponent_is_refused(tmp_path: Path) -> None:
    for literal in (f"Decimal('{HUGE}')", HUGE, f"-{HUGE}"):
        path = _write(tmp_path, "huge.txt", THESIS.replace("Decimal('7')", literal))
        _refused(path, "line 3", "out of range")


def test_cimatti_huge_exponent_is_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, "huge.dtnu", CIMATTI.replace("a0 a1 1 6", f"a0 a1 {HUGE} 6"))
    _refused(path, "line 6", "disjunct[0].lb", "out of range")


def test_perroquet_refuses_a_huge_dmax_at_once() -> None:
    started = time.perf_counter()
    with pytest.raises(ValueError, match=r"dmax.*out of range"):
        perroquet(3, 10, 25, 65, HUGE, 40)
    assert time.perf_counter() - started < 0.1


# -- 2. bounds beyond float range are refused at parse time -----------------------------------


@pytest.mark.parametrize("number", ["1e400", "1" + "0" * 400, '"1e400"', '"' + "7" * 400 + '"',
                                    '"' + "1" + "0" * 400 + '/3"', "1" + "0" * 31])
def test_json_bounds_beyond_the_magnitude_limit_are_refused(tmp_path: Path,
                                                            number: str) -> None:
    text = json.dumps(_json_dtnu(0)).replace('"lower": 0', f'"lower": {number}')
    path = _write(tmp_path, "big.json", text)
    _refused(path, "constraints[0].disjuncts[0].lower")


def test_thesis_and_cimatti_bounds_beyond_the_limit_are_refused(tmp_path: Path) -> None:
    path = _write(tmp_path, "big.txt", THESIS.replace("9]]]", "1" + "0" * 400 + "]]]"))
    _refused(path, "out of range")
    path = _write(tmp_path, "big.txt", THESIS.replace("Decimal('7')", "1e400"))
    _refused(path, "out of range")
    path = _write(tmp_path, "big.dtnu", CIMATTI.replace("a0 a1 1 6", "a0 a1 1 " + "9" * 400))
    _refused(path, "line 6")


def test_bounds_at_the_limit_are_read_and_solved(tmp_path: Path) -> None:
    """The largest accepted bounds give a verdict, no OverflowError (the old crash was in
    propagation's ``_binary_status``)."""
    data = _json_dtnu("9.99e30")
    data["constraints"].append({"disjuncts": [{"later": "a", "lower": 0, "upper": "1e30"}]})
    path = _write(tmp_path, "edge.json", json.dumps(data))
    dtnu = read_dtnu(path)
    result = load_stack("dtnu/ts").solve(dtnu, Budget(time_limit=10))
    assert str(result.status) in ("controllable", "not_controllable")


def test_a_common_denominator_beyond_the_limit_is_refused() -> None:
    """Fractions whose least common multiple of denominators is astronomically large would
    make the search's integer units overflow float range: refused when the DTNU is built."""
    primes = [2 ** 127 - 1, 2 ** 521 - 1, 2 ** 607 - 1]  # about 1e38, 1e156, 1e182
    constraints = [[("b", "a", Fraction(1, p), "inf")] for p in primes]
    build_dtnu(["a", "b"], [], constraints[:2], [])  # 1e195 in all: fine
    with pytest.raises(InputError, match="common unit"):
        build_dtnu(["a", "b"], [], constraints, [])
    with pytest.raises(InputError, match="out of range"):
        build_dtnu(["a", "b"], [], [[("b", "a", Fraction(10 ** 5000), "inf")]], [])


# -- 3. duplicate keys ---------------------------------------------------------------------


@pytest.mark.parametrize("text", [
    '{"controllables": ["a"], "controllables": ["a", "b"], "constraints": []}',
    '{"controllables": ["a", "b"], "constraints": [{"disjuncts": [{"later": "b", '
    '"earlier": "a", "lower": 0, "lower": 5, "upper": 9}]}]}',
    '{"dtnus": [], "dtnus": []}',
])
def test_json_duplicate_keys_are_refused(tmp_path: Path, text: str) -> None:
    _refused(_write(tmp_path, "dup.json", text), "duplicate key")


def test_thesis_duplicate_link_keys_are_refused(tmp_path: Path) -> None:
    text = THESIS.replace("Set of uncontrollables = [3]", "Set of uncontrollables = [3, 4]")
    text = text.replace("{0: [3, [[Decimal('5'), Decimal('20')]]]}",
                        "{0: [3, [[5, 20]]], 0: [4, [[1, 2]]]}")
    _refused(_write(tmp_path, "dup.txt", text), "line 4", "duplicate key 0")


# -- 4. deep nesting -----------------------------------------------------------------------------


def test_json_nested_100k_deep_is_one_line(tmp_path: Path) -> None:
    text = '{"controllables": ' + "[" * 100_000 + "]" * 100_000 + ', "constraints": []}'
    _refused(_write(tmp_path, "deep.json", text), "nested too deeply")


@pytest.mark.parametrize("signs", [100_000, 5_000])
def test_thesis_many_unary_minus_signs_are_one_line(tmp_path: Path, signs: int) -> None:
    text = THESIS.replace("Decimal('7')", "-" * signs + "7")
    _refused(_write(tmp_path, "signs.txt", text), "line 3")


def test_thesis_deep_brackets_are_one_line(tmp_path: Path) -> None:
    text = THESIS.replace("[[2, Decimal('7'), 9]]", "[" * 100_000 + "]" * 100_000)
    _refused(_write(tmp_path, "deep.txt", text), "line 3")


def test_cimatti_unicode_digits_and_huge_counts_are_one_line(tmp_path: Path) -> None:
    _refused(_write(tmp_path, "c.dtnu", CIMATTI.replace("4 3", "4 ³")))
    _refused(_write(tmp_path, "c.dtnu", CIMATTI.replace("4 3", "4 " + "9" * 5000)), "header")


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("literal", ["1if", "'\\d'"])
def test_thesis_literals_python_warns_about_are_refused_silently(tmp_path: Path,
                                                                 literal: str) -> None:
    _refused(_write(tmp_path, "warn.txt", THESIS.replace("9]]]", literal + "]]]")),
             "not a Python literal")


def test_a_thesis_float_literal_is_read_exactly(tmp_path: Path) -> None:
    """``0.1`` in the thesis format is 1/10 and a 30-digit literal is not rounded."""
    path = _write(tmp_path, "exact.txt",
                  THESIS.replace("Decimal('7')", "0.1").replace(
                      "9]]]", "0.123456789012345678901234567891]]]"))
    dtnu = read_dtnu(path)
    conjunct = dtnu.constraints[1].conjuncts[0]
    assert conjunct.lower == Fraction(1, 10)
    assert conjunct.upper == Fraction("0.123456789012345678901234567891")


# -- 5. R-TDC options ----------------------------------------------------------------------------


@pytest.mark.parametrize("options", [
    {"validation_grace": float("inf")}, {"validation_grace": float("nan")},
    {"validation_grace": 0.0}, {"validation_samples": 10 ** 9},
    {"validation_samples": MAX_VALIDATION_SAMPLES + 1}, {"validation_samples": -1},
    {"minimum_realizations": 10 ** 9}, {"validation_samples": 1e9},
])
def test_tree_search_options_refuse_absurd_values(options: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        TreeSearchOptions(**options)  # type: ignore[arg-type]


def _stack_file(tmp_path: Path, line: str) -> Path:
    return _write(tmp_path, "stack.toml", f'problem = "dtnu"\n[solver]\nname = "rtdc"\n{line}\n'
                  '[backend]\nname = "dtn_auto"\n')


@pytest.mark.parametrize("line", ["validation_grace = inf", "validation_samples = 1000000000"])
def test_stack_files_with_absurd_validation_options_are_refused(tmp_path: Path,
                                                                line: str) -> None:
    with pytest.raises(ConfigError, match="validation_"):
        load_stack(_stack_file(tmp_path, line))


def test_the_most_validation_samples_keep_the_time_limit(tmp_path: Path) -> None:
    """At the cap, a small DTNU (few distinct realizations: most replays repeat one) is
    answered within its 2 s limit plus the grace; 10^9 used to run for hours."""
    stack = load_stack(_stack_file(tmp_path, f"validation_samples = {MAX_VALIDATION_SAMPLES}"))
    dtnu = read_dtnu(EXAMPLES / "cimatti-figure-6-2.json")
    started = time.perf_counter()
    result = stack.solve(dtnu, Budget(time_limit=2))
    assert time.perf_counter() - started < 2 + 1.5
    assert str(result.status) == "controllable"


# -- 6. maneuver perroquet ----------------------------------------------------------------------


@pytest.mark.parametrize(("arguments", "needle"), [
    (["--dmax", HUGE], "out of range"), (["--time-limit", "inf"], "--time-limit"),
    (["--time-limit", "nan"], "--time-limit"), (["--time-limit", "-1"], "--time-limit"),
    (["--pairs", "1000000000"], "pairs"), (["--delta", "nan"], "delta"),
    (["--hmax", "1e400"], "out of range"), (["--delta1", "inf"], "finite"),
])
def test_perroquet_refuses_absurd_options_in_one_line(arguments: list[str],
                                                      needle: str) -> None:
    run = subprocess.run([sys.executable, "-m", "maneuver.cli.main", "perroquet", *arguments],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stderr
    lines = [line for line in run.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and needle in lines[0], run.stderr
