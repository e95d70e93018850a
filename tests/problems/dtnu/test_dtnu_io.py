"""DTNU files: our JSON, the thesis benchmark format (§6.2.6), the Cimatti et al. format."""

from __future__ import annotations

import json
import time
from fractions import Fraction
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuver.errors import InputError
from maneuver.plugins.backends.temporal.time_values import INF, NEG_INF
from maneuver.problems.dtnu.formats.io import (
    EXAMPLES,
    detect_format,
    read_dtnu,
    read_dtnus,
    write_dtnus,
)
from maneuver.problems.dtnu.generators import generate_dtnu
from maneuver.problems.dtnu.instance_checks import build_dtnu
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

F = Fraction


def _benchmark_folder() -> Path | None:
    """The thesis benchmark files, found as ``maneuver bench dtnu`` finds them
    (``$MANEUVER_DATA``..., else ``../shared`` relative to the repository root);
    ``None`` only when nothing is configured and the default folder is absent."""
    from maneuver.problems.dtnu.experiments.benchmark_data import find_benchmark_directory

    return find_benchmark_directory()


BENCHMARKS = _benchmark_folder()

FIGURE_6_2_JSON = EXAMPLES / "cimatti-figure-6-2.json"

FIGURE_6_2_THESIS = """\
Set of controllables = [0, 1, 2]
Set of uncontrollables = [3]
Set of free constraints = [[[1,0,1,6]], [[2,0,7,10]], [[3,1,0,2],[3,2,0,10]]]
Set of contingency links = {0: [3, [[5,20]]]}
"""

FIGURE_6_2_CIMATTI = """\
# Cimatti, Micheli and Roveri (AAAI-16): the example of thesis Figure 6.2
4 4
a1 c
a2 c
a3 c
u1 u   # the partner's move
1 f a1 a2 1 6
1 f a1 a3 7 10

2 f a2 u1 0 2 a3 u1 0 10
1 c a1 u1 5 20
"""

RENAME = {"0": "a1", "1": "a2", "2": "a3", "3": "u1"}


def renamed(dtnu: DTNU, names: dict[str, str]) -> DTNU:
    """The same DTNU with timepoints renamed and labels dropped."""
    def conj(c: Conjunct) -> Conjunct:
        return Conjunct(names[c.later], None if c.earlier is None else names[c.earlier],
                        c.lower, c.upper)
    return DTNU(tuple(names[n] for n in dtnu.controllables),
                tuple(names[n] for n in dtnu.uncontrollables),
                tuple(Constraint(tuple(conj(c) for c in k.conjuncts)) for k in dtnu.constraints),
                tuple(ContingencyLink(names[lk.activator], lk.intervals, names[lk.uncontrollable])
                      for lk in dtnu.links))


def unlabelled(dtnu: DTNU) -> DTNU:
    return renamed(dtnu, {n: n for n in dtnu.timepoints})


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def refusal(path: Path, **options: Any) -> InputError:
    """The InputError that reading ``path`` raises."""
    with pytest.raises(InputError) as caught:
        read_dtnus(path, **options)
    return caught.value


def replaced(text: str, line: int, replacement: str) -> str:
    """``text`` with its line ``line`` (from 1) replaced, without a final newline."""
    lines = text.splitlines()
    lines[line - 1] = replacement
    return "\n".join(lines)


def awkward_dtnu() -> DTNU:
    return build_dtnu(
        ["a1", "a2"], ["u1"],
        [Constraint((Conjunct("a2", "a1", NEG_INF, F(7, 3)), Conjunct("u1", None, F(0), INF)),
                    label="ratio"),
         [("a2", None, "-1/3", "1e-3")]],
        [ContingencyLink("a1", ((F(0), F(1, 7)), (F(1, 7), F(5))), "u1", label="move")],
        name="awkward ü")


# ---------------------------------------------------------------- our JSON


def test_json_round_trip_is_exact_for_fractions_and_infinities(tmp_path: Path) -> None:
    dtnu = awkward_dtnu()
    back = read_dtnu(write_dtnus(dtnu, tmp_path / "one.json"))
    assert back == dtnu and back.name == dtnu.name
    assert [c.label for c in back.constraints] == ["ratio", ""]
    assert back.links[0].label == "move"
    lower = back.constraints[0].conjuncts[0].lower
    assert lower == NEG_INF and isinstance(lower, float)
    assert isinstance(back.constraints[1].conjuncts[0].upper, Fraction)
    assert back.constraints[1].conjuncts[0].upper == F(1, 1000)


def test_json_collection_round_trip(tmp_path: Path) -> None:
    dtnus = [awkward_dtnu(), generate_dtnu(3, name="g")]
    path = write_dtnus(dtnus, tmp_path / "many.json")
    assert json.loads(path.read_text())["dtnus"][1]["name"] == "g"
    assert read_dtnus(path) == dtnus
    assert [d.name for d in read_dtnus(path)] == ["awkward ü", "g"]
    assert read_dtnus(write_dtnus([], tmp_path / "none.json")) == []


bound = st.one_of(st.fractions(min_value=-10**30, max_value=10**30, max_denominator=50)
                  .map(lambda f: f.limit_denominator(50)),
                  st.integers(-10**30, 10**30).map(Fraction))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(bound, bound, st.booleans()), min_size=1, max_size=6),
       st.lists(bound.filter(lambda b: b >= 0), min_size=2, max_size=6, unique=True))
def test_json_round_trip_property(tmp_path_factory: pytest.TempPathFactory,
                                  bounds: list[tuple[Fraction, Fraction, bool]],
                                  points: list[Fraction]) -> None:
    points = sorted(points)[: len(points) // 2 * 2]
    conjuncts = tuple(Conjunct("a2", None if unary else "a1", min(x, y), max(x, y))
                      for x, y, unary in bounds)
    dtnu = DTNU(("a1", "a2"), ("u1",), (Constraint(conjuncts), Constraint(
        (Conjunct("a1", "u1", NEG_INF, INF),))),
        (ContingencyLink("a1", tuple(zip(points[::2], points[1::2], strict=True)), "u1"),))
    path = tmp_path_factory.mktemp("rt") / "x.json"
    assert read_dtnu(write_dtnus(dtnu, path)) == dtnu


def test_json_decimals_are_exact_and_defaults_apply(tmp_path: Path) -> None:
    path = write(tmp_path, "d.json", json.dumps(
        {"controllables": ["a"], "constraints": [
            {"disjuncts": [{"later": "a", "lower": 0.1, "upper": 2.5e1}]}]}))
    dtnu = read_dtnu(path)
    assert dtnu.constraints[0].conjuncts[0] == Conjunct("a", None, F(1, 10), F(25))
    assert dtnu.name == "" and dtnu.links == () and dtnu.uncontrollables == ()


def _json_case(mutate: object) -> dict:
    data = json.loads(FIGURE_6_2_JSON.read_text())
    mutate(data)  # type: ignore[operator]
    return data


JSON_BAD = {
    "unknown top key": (lambda d: d.update(nmae="x"), "nmae", "unknown key"),
    "unknown constraint key": (lambda d: d["constraints"][1].update(lable="x"),
                               "constraints[1].lable", "unknown key"),
    "unknown disjunct key": (lambda d: d["constraints"][2]["disjuncts"][1].update(low=1),
                             "constraints[2].disjuncts[1].low", "unknown key"),
    "unknown link key": (lambda d: d["links"][0].update(interval=[]), "links[0].interval",
                         "unknown key"),
    "missing controllables": (lambda d: d.pop("controllables"), "", "lacks key"),
    "missing upper": (lambda d: d["constraints"][0]["disjuncts"][0].pop("upper"),
                      "constraints[0].disjuncts[0]", "lacks key 'upper'"),
    "bad bound text": (lambda d: d["constraints"][0]["disjuncts"][0].update(lower="soon"),
                       "constraints[0].disjuncts[0].lower", "not a time value"),
    "boolean bound": (lambda d: d["links"][0]["intervals"][0].__setitem__(1, True),
                      "links[0].intervals[0][1]", "not a time value"),
    "no disjuncts": (lambda d: d["constraints"][0].update(disjuncts=[]),
                     "constraints[0].disjuncts", "non-empty"),
    "name not text": (lambda d: d["controllables"].append(3), "controllables[3]", "string"),
    "interval not pair": (lambda d: d["links"][0].update(intervals=[[1, 2, 3]]),
                          "links[0].intervals[0]", "pair"),
    "lower above upper": (lambda d: d["constraints"][1]["disjuncts"][0].update(lower=11),
                          "constraints[1].conjuncts[0]", "exceeds"),
    "unknown timepoint": (lambda d: d["constraints"][1]["disjuncts"][0].update(later="zz"),
                          "constraints[1].conjuncts[0].later", "unknown timepoint"),
    "overlapping link": (lambda d: d["links"][0].update(intervals=[[5, 9], [8, 20]]),
                         "links[0].intervals[1]", "overlap"),
}


@pytest.mark.parametrize("case", sorted(JSON_BAD))
def test_bad_json_names_file_field_and_dtnu(tmp_path: Path, case: str) -> None:
    mutate, field, words = JSON_BAD[case]
    path = write(tmp_path, "bad.json", json.dumps({"dtnus": [
        json.loads(FIGURE_6_2_JSON.read_text()), _json_case(mutate)]}))
    error = refusal(path)
    text = str(error)
    assert error.source == str(path)
    assert (error.field or "").endswith(field)
    assert "DTNU #1" in text and words in text


@pytest.mark.parametrize(("text", "words"), [
    ("{", "not valid JSON"),
    ('{"dtnus": [], "extra": 1}', "only the key 'dtnus'"),
    ('{"dtnus": {}}', "must be a list"),
    ("[1]", "must be a JSON object"),
    ('{"controllables": [], "constraints": [{"disjuncts": [{"later": "a", "lower": NaN, '
     '"upper": 1}]}]}', "not a JSON number"),
])
def test_malformed_json_files(tmp_path: Path, text: str, words: str) -> None:
    path = write(tmp_path, "m.json", text)
    with pytest.raises(InputError, match=words) as caught:
        read_dtnus(path)
    assert str(path) in str(caught.value)


# ---------------------------------------------------------------- shipped examples


def test_shipped_figure_6_2_example_matches_the_benchmark_readme(tmp_path: Path) -> None:
    shipped = read_dtnu(FIGURE_6_2_JSON)
    assert shipped.controllables == ("a1", "a2", "a3") and shipped.uncontrollables == ("u1",)
    assert [len(c.conjuncts) for c in shipped.constraints] == [1, 1, 2]
    assert shipped.links == (ContingencyLink("a1", ((F(5), F(20)),), "u1"),)
    from_readme = read_dtnu(write(tmp_path, "fig.txt", FIGURE_6_2_THESIS))
    assert renamed(from_readme, RENAME) == unlabelled(shipped)


def test_shipped_figure_6_5_example() -> None:
    gamma = read_dtnu(EXAMPLES / "thesis-figure-6-5-gamma.json")
    assert gamma.constraints[1].conjuncts[1] == Conjunct("a2", None, F(3, 2), F(3))
    assert gamma.links[0].intervals == ((F(0), F(2)),)


# ---------------------------------------------------------------- thesis benchmark format

EXPECTED = {"10-20.txt": (500, (10, 20)), "20-25.txt": (500, (20, 25)),
            "25-30.txt": (500, (25, 30))}


@pytest.mark.skipif(BENCHMARKS is None, reason="thesis benchmark files not present")
def test_all_1500_thesis_benchmark_instances_parse() -> None:
    started = time.perf_counter()
    total = 0
    for name, (count, (low, high)) in EXPECTED.items():
        dtnus = read_dtnus(BENCHMARKS / name)
        assert len(dtnus) == count, name
        assert all(low <= len(d.controllables) <= high for d in dtnus), name
        assert all(1 <= len(d.uncontrollables) <= 3 for d in dtnus), name
        assert dtnus[7].name == f"{Path(name).stem}#7"
        total += len(dtnus)
    assert total == 1500
    assert time.perf_counter() - started < 10


@pytest.mark.skipif(BENCHMARKS is None, reason="thesis benchmark files not present")
def test_first_benchmark_instance_content() -> None:
    first = read_dtnus(BENCHMARKS / "10-20.txt")[0]
    assert first.controllables == tuple(str(i) for i in range(16))
    assert first.uncontrollables == ("16", "17", "18")
    assert first.constraints[0].conjuncts == (Conjunct("0", None, F(79), F(83)),
                                              Conjunct("17", None, F(11), F(22)))
    assert first.constraints[1].conjuncts[0] == Conjunct("1", "0", F(87), F(90))
    assert first.links[1] == ContingencyLink(
        "5", ((F(20), F(58)), (F(86), F(88)), (F(97), F(98))), "17")


THESIS_BAD = {
    "code instead of data": ("Set of free constraints = [__import__('os').getcwd()]", 3,
                             "not a literal"),
    "call other than Decimal": ("Set of free constraints = [[[1, 0, float('1'), 2]]]", 3,
                                "not a literal"),
    "wrong header": ("Set of constraints = []", 3, "expected a line"),
    "conjunct arity": ("Set of free constraints = [[[1, 0, 1, 2, 3]]]", 3, "a conjunct is"),
    "bad decimal": ("Set of free constraints = [[[1, Decimal('x'), 2]]]", 3,
                    "not a time value"),
    "syntax": ("Set of free constraints = [[[1, 0, 1, 2]]", 3, "not a Python literal"),
    "unknown timepoint": ("Set of free constraints = [[[9, 0, 1, 2]]]", 3, "unknown timepoint"),
}


@pytest.mark.parametrize("case", sorted(THESIS_BAD))
def test_bad_thesis_format_names_file_line_and_dtnu(tmp_path: Path, case: str) -> None:
    replacement, line, words = THESIS_BAD[case]
    text = FIGURE_6_2_THESIS + "\n\n" + replaced(FIGURE_6_2_THESIS, line, replacement) + "\n"
    path = write(tmp_path, "bench.txt", text)
    message = str(refusal(path))
    assert str(path) in message and words in message
    assert "DTNU #1" in message
    assert f"line {line + 6}" in message or f"lines {7}-{10}" in message


def test_thesis_block_with_missing_line(tmp_path: Path) -> None:
    path = write(tmp_path, "short.txt", "\n".join(FIGURE_6_2_THESIS.splitlines()[:3]))
    with pytest.raises(InputError, match="a DTNU is 4 lines"):
        read_dtnus(path)


# ---------------------------------------------------------------- Cimatti et al. format


def test_cimatti_example_parses_to_the_expected_dtnu(tmp_path: Path) -> None:
    dtnu = read_dtnu(write(tmp_path, "figure.dtnu", FIGURE_6_2_CIMATTI))
    assert dtnu.name == "figure"
    assert dtnu.controllables == ("a1", "a2", "a3") and dtnu.uncontrollables == ("u1",)
    assert dtnu.constraints[2].conjuncts == (Conjunct("u1", "a2", F(0), F(2)),
                                             Conjunct("u1", "a3", F(0), F(10)))
    assert unlabelled(dtnu) == unlabelled(read_dtnu(FIGURE_6_2_JSON))


def test_cimatti_disjunctive_link_intervals_are_sorted(tmp_path: Path) -> None:
    text = "2 1\na c\nu u\n2 c a u 8 9 a u 1 2.5\n"
    dtnu = read_dtnu(write(tmp_path, "l.txt", text))
    assert dtnu.links[0].intervals == ((F(1), F(5, 2)), (F(8), F(9)))


CIMATTI_BAD = {
    "header": ("4 x", 2, "expected 'N M'"),
    "timepoint kind": ("a1 x", 3, "expected 'name c' or 'name u'"),
    "constraint type": ("1 z a1 a2 1 6", 7, "expected 'k c|f"),
    "token count": ("2 f a1 a2 1 6", 7, "exactly 8 tokens"),
    "unknown timepoint": ("1 f a1 zz 1 6", 7, "unknown timepoint"),
    "bad bound": ("1 f a1 a2 1 six", 7, "not a time value"),
    "reversed bounds": ("1 f a1 a2 6 1", 7, "exceeds"),
    "link pairs differ": ("2 c a1 u1 5 20 a2 u1 30 40", 11, "same activator"),
    "link from uncontrollable": ("1 c u1 a1 5 20", 11, "activator"),
    "overlapping link": ("2 c a1 u1 5 20 a1 u1 10 30", 11, "overlap"),
    "infinite link": ("1 c a1 u1 5 inf", 11, "finite"),
}


@pytest.mark.parametrize("case", sorted(CIMATTI_BAD))
def test_bad_cimatti_format_names_file_and_line(tmp_path: Path, case: str) -> None:
    replacement, line, words = CIMATTI_BAD[case]
    path = write(tmp_path, "bad.dtnu", replaced(FIGURE_6_2_CIMATTI, line, replacement) + "\n")
    message = str(refusal(path, format="cimatti"))
    assert f"{path}, line {line}" in message and words in message


def test_cimatti_line_count_must_match_header(tmp_path: Path) -> None:
    path = write(tmp_path, "c.dtnu", FIGURE_6_2_CIMATTI + "1 f a1 a2 0 1\n")
    with pytest.raises(InputError, match="announces 4 timepoints and 4 constraints"):
        read_dtnus(path)


def test_cimatti_missing_link_is_caught_by_validation(tmp_path: Path) -> None:
    text = FIGURE_6_2_CIMATTI.replace("4 4", "4 3").replace("1 c a1 u1 5 20\n", "")
    with pytest.raises(InputError, match="no contingency link"):
        read_dtnus(write(tmp_path, "c.dtnu", text))


# ---------------------------------------------------------------- detection and errors


@pytest.mark.parametrize(("name", "text", "expected"), [
    ("x.json", "anything", "json"),
    ("x.txt", FIGURE_6_2_THESIS, "thesis"),
    ("x.dtnu", "\n" + FIGURE_6_2_THESIS, "thesis"),
    ("x.txt", FIGURE_6_2_CIMATTI, "cimatti"),
    ("x", FIGURE_6_2_CIMATTI, "cimatti"),
    ("x.txt", ' {"dtnus": []}', "json"),
])
def test_format_detection(name: str, text: str, expected: str) -> None:
    assert detect_format(name, text) == expected


def test_unrecognised_format_and_unknown_format_name(tmp_path: Path) -> None:
    path = write(tmp_path, "x.txt", "hello world\n")
    with pytest.raises(InputError, match="unrecognised DTNU file"):
        read_dtnus(path)
    with pytest.raises(InputError, match="unknown DTNU format") as caught:
        read_dtnus(path, format="xml")
    assert caught.value.field == "format"


def test_format_override_and_missing_file(tmp_path: Path) -> None:
    path = write(tmp_path, "fig.data", FIGURE_6_2_CIMATTI)
    assert read_dtnus(path, format="cimatti")[0].controllables == ("a1", "a2", "a3")
    with pytest.raises(InputError, match="cannot read the file"):
        read_dtnus(tmp_path / "absent.json")


def test_read_dtnu_wants_exactly_one(tmp_path: Path) -> None:
    path = write_dtnus([awkward_dtnu(), awkward_dtnu()], tmp_path / "two.json")
    with pytest.raises(InputError, match="exactly one DTNU"):
        read_dtnu(path)
