"""Validation of DTNUs against Definition 1 (thesis §6.2.1)."""

from __future__ import annotations

import math
from fractions import Fraction

import pytest

from maneuver.errors import InputError
from maneuver.plugins.backends.temporal.time_values import INF, NEG_INF
from maneuver.problems.dtnu.instance_checks import build_dtnu, describe_dtnu, validate
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

F = Fraction


def figure_6_2(**changes: object) -> DTNU:
    """The Cimatti et al. DTNU of thesis Figure 6.2, with fields replaced."""
    fields: dict[str, object] = dict(
        controllables=("a1", "a2", "a3"), uncontrollables=("u1",),
        constraints=(
            Constraint((Conjunct("a2", "a1", F(1), F(6)),), label="first"),
            Constraint((Conjunct("a3", "a1", F(7), F(10)),)),
            Constraint((Conjunct("u1", "a2", F(0), F(2)), Conjunct("u1", "a3", F(0), F(10)))),
        ),
        links=(ContingencyLink("a1", ((F(5), F(20)),), "u1", label="move"),),
        name="fig",
    )
    fields.update(changes)
    return DTNU(**fields)  # type: ignore[arg-type]


def link(*intervals: tuple[object, object], activator: str = "a1",
         uncontrollable: str = "u1", label: str = "") -> ContingencyLink:
    return ContingencyLink(activator, tuple(intervals), uncontrollable, label=label)  # type: ignore[arg-type]


def conjunct_constraint(*conjuncts: Conjunct, label: str = "") -> tuple[Constraint, ...]:
    return (Constraint(tuple(conjuncts), label=label),)


def test_valid_dtnu_is_returned_unchanged() -> None:
    dtnu = figure_6_2()
    assert validate(dtnu) is dtnu


def test_infinite_conjunct_bounds_touching_intervals_and_self_differences_are_allowed() -> None:
    dtnu = figure_6_2(
        constraints=conjunct_constraint(Conjunct("a2", None, NEG_INF, F(3)),
                                        Conjunct("a3", "a2", F(1, 2), INF),
                                        Conjunct("a2", "a2", F(0), F(0))),
        links=(link((F(0), F(2)), (F(2), F(5)), (F(7), F(7))),))
    assert validate(dtnu) is dtnu


def test_a_dtn_needs_no_links() -> None:
    dtnu = figure_6_2(uncontrollables=(), links=(),
                      constraints=conjunct_constraint(Conjunct("a2", "a1", F(0), F(1))))
    assert validate(dtnu).is_dtn


BAD = {
    "uncontrollable without link": (
        dict(uncontrollables=("u1", "u2")), "uncontrollables", "u2", "no contingency link"),
    "uncontrollable in two links": (
        dict(links=(link((F(1), F(2))), link((F(3), F(4)), activator="a2"))),
        "links[1].uncontrollable", "u1", "link #1"),
    "activator is uncontrollable": (
        dict(uncontrollables=("u1", "u2"),
             links=(link((F(1), F(2))), link((F(1), F(2)), activator="u1", uncontrollable="u2"))),
        "links[1].activator", "u1", "must be controllable"),
    "activator unknown": (
        dict(links=(link((F(1), F(2)), activator="zz", label="move"),)),
        "links[0].activator", "zz", "link #0 'move'"),
    "link to a controllable": (
        dict(links=(link((F(1), F(2)), uncontrollable="a3"),)),
        "links[0].uncontrollable", "a3", "controllable"),
    "duplicate name": (
        dict(controllables=("a1", "a2", "a3", "a2")), "controllables[3]", "a2", "twice"),
    "controllable and uncontrollable": (
        dict(controllables=("a1", "a2", "a3", "u1")), "uncontrollables[0]", "u1",
        "both controllable and uncontrollable"),
    "empty name": (dict(controllables=("a1", "a2", "a3", "")), "controllables[3]", "", "name"),
    "unknown later": (
        dict(constraints=conjunct_constraint(Conjunct("zz", "a1", F(0), F(1)), label="c")),
        "constraints[0].conjuncts[0].later", "zz", "constraint #0 'c'"),
    "unknown earlier": (
        dict(constraints=conjunct_constraint(Conjunct("a1", "zz", F(0), F(1)))),
        "constraints[0].conjuncts[0].earlier", "zz", "constraint #0: conjunct #0"),
    "lower above upper": (
        dict(constraints=conjunct_constraint(Conjunct("a1", None, F(3), F(5, 2)))),
        "constraints[0].conjuncts[0]", [3, "5/2"], "lower bound exceeds upper"),
    "empty infinite interval": (
        dict(constraints=conjunct_constraint(Conjunct("a1", None, INF, INF))),
        "constraints[0].conjuncts[0]", ["inf", "inf"], "no real time"),
    "NaN bound": (
        dict(constraints=conjunct_constraint(Conjunct("a1", None, F(0), math.nan))),
        "constraints[0].conjuncts[0].upper", math.nan, "not an exact time"),
    "binary float bound": (
        dict(constraints=conjunct_constraint(Conjunct("a1", None, 0.5, F(1)))),
        "constraints[0].conjuncts[0].lower", 0.5, "not an exact time"),
    "int bound": (
        dict(constraints=conjunct_constraint(Conjunct("a1", None, 0, F(1)))),
        "constraints[0].conjuncts[0].lower", 0, "not an exact time"),
    "constraint without conjuncts": (
        dict(constraints=(Constraint((), label="empty"),)), "constraints[0].conjuncts", (),
        "at least one conjunct"),
    "overlapping link intervals": (
        dict(links=(link((F(1), F(5)), (F(4), F(8)), label="move"),)),
        "links[0].intervals[1]", [4, 8], "must not overlap"),
    "unordered link intervals": (
        dict(links=(link((F(6), F(8)), (F(1), F(2))),)), "links[0].intervals[1]", [1, 2],
        "ordered"),
    "negative link bound": (
        dict(links=(link((F(-1), F(2))),)), "links[0].intervals[0]", [-1, 2], ">= 0"),
    "infinite link bound": (
        dict(links=(link((F(1), INF)),)), "links[0].intervals[0]", [1, "inf"], "finite"),
    "reversed link interval": (
        dict(links=(link((F(3), F(2))),)), "links[0].intervals[0]", [3, 2], "exceeds"),
    "link without intervals": (
        dict(links=(link(),)), "links[0].intervals", (), "at least one interval"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_dtnu_raises_input_error_naming_dtnu_item_and_value(case: str) -> None:
    changes, field, value, words = BAD[case]
    with pytest.raises(InputError) as caught:
        validate(figure_6_2(**changes), "file.json", index=4)
    error = caught.value
    text = str(error)
    assert error.source == "file.json"
    assert error.field == field
    if isinstance(value, float) and math.isnan(value):
        assert math.isnan(error.value)
    else:
        assert error.value == value
    assert "DTNU #4 'fig'" in text
    assert words in text
    assert text.startswith("file.json")


def test_describe_dtnu_forms() -> None:
    assert describe_dtnu(index=2) == "DTNU #2"
    assert describe_dtnu(name="x") == "DTNU 'x'"
    assert describe_dtnu() == "DTNU (unnamed)"


def test_not_a_dtnu() -> None:
    with pytest.raises(InputError, match="not a DTNU"):
        validate("nope")  # type: ignore[arg-type]


def test_build_dtnu_converts_raw_numbers_exactly() -> None:
    dtnu = build_dtnu(["a1", "a2"], ["u1"],
                      [[("a2", "a1", 0.1, "3/2")], [("a2", "-inf", 7), ("a1", None, 0, "inf")]],
                      [("a1", [(5, 20.5)], "u1")], name="raw")
    first, second = dtnu.constraints
    assert first.conjuncts[0] == Conjunct("a2", "a1", F(1, 10), F(3, 2))
    assert second.conjuncts == (Conjunct("a2", None, NEG_INF, F(7)),
                                Conjunct("a1", None, F(0), INF))
    assert dtnu.links[0].intervals == ((F(5), F(41, 2)),)
    assert dtnu.name == "raw"


def test_build_dtnu_accepts_model_objects() -> None:
    reference = figure_6_2()
    rebuilt = build_dtnu(reference.controllables, reference.uncontrollables,
                         reference.constraints, reference.links, name="fig")
    assert rebuilt == reference
    assert rebuilt.constraints[0].label == "first"
    assert rebuilt.links[0].label == "move"


@pytest.mark.parametrize(("constraints", "links", "field", "value"), [
    ([[("a1", None, "nan", 1)]], [], "constraints[0].conjuncts[0].lower", "nan"),
    ([[("a1", None, True, 1)]], [], "constraints[0].conjuncts[0].lower", True),
    ([[("a1", 1)]], [], "constraints[0].conjuncts[0]", ("a1", 1)),
    (["a1"], [], "constraints[0]", "a1"),
    ([], [("a1", [(1, "x")], "u1")], "links[0].intervals[0]", "x"),
    ([], [("a1", [(1,)], "u1")], "links[0].intervals[0]", (1,)),
    ([], [("a1", "u1")], "links[0]", ("a1", "u1")),
])
def test_build_dtnu_rejects_bad_raw_data(constraints: list, links: list, field: str,
                                         value: object) -> None:
    with pytest.raises(InputError) as caught:
        build_dtnu(["a1"], ["u1"] if links else [], constraints, links, name="raw",
                   source="mem")
    assert caught.value.field == field
    assert caught.value.value == value
    assert "DTNU 'raw'" in str(caught.value)
    assert caught.value.source == "mem"


def test_build_dtnu_validates() -> None:
    with pytest.raises(InputError, match="no contingency link"):
        build_dtnu(["a1"], ["u1"], [], [])
