"""The random DTNU generator of thesis §6.2.5."""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maneuver.problems.dtnu.formats.io import read_dtnus, write_dtnus
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnu, generate_dtnus
from maneuver.problems.dtnu.instance_checks import validate


def test_same_seed_same_dtnu_and_different_seeds_differ() -> None:
    assert generate_dtnu(11) == generate_dtnu(11)
    assert generate_dtnus(5, 3) == generate_dtnus(5, 3)
    assert len({generate_dtnu(seed) for seed in range(10)}) == 10


def test_a_generator_object_is_accepted_and_advanced() -> None:
    rng = np.random.default_rng(7)
    first, second = generate_dtnu(rng), generate_dtnu(rng)
    assert first != second
    assert generate_dtnus(2, np.random.default_rng(7), name_prefix="x")[0] == first


def test_defaults_are_the_thesis_ranges() -> None:
    config = GeneratorConfig()
    assert config.controllables == (10, 20) and config.uncontrollables == (1, 3)
    assert config.disjuncts == (1, 5) and config.bounds == (0, 100)
    assert config.bounded_probability == 0.5 and config.extra_constraint_probability == 0.2


def test_names_and_json_round_trip(tmp_path: Path) -> None:
    dtnus = generate_dtnus(4, 1, name_prefix="train")
    assert [d.name for d in dtnus] == ["train-0", "train-1", "train-2", "train-3"]
    assert read_dtnus(write_dtnus(dtnus, tmp_path / "g.json")) == dtnus


@st.composite
def configs(draw: st.DrawFn) -> GeneratorConfig:
    low_c = draw(st.integers(1, 12))
    high_c = draw(st.integers(low_c, low_c + 8))
    high_u = draw(st.integers(0, low_c))
    low_u = draw(st.integers(0, high_u))
    low_d = draw(st.integers(1, 4))
    low_i = draw(st.integers(1, 3))
    low_b = draw(st.integers(0, 50))
    return GeneratorConfig(
        controllables=(low_c, high_c), uncontrollables=(low_u, high_u),
        disjuncts=(low_d, draw(st.integers(low_d, 6))),
        link_intervals=(low_i, draw(st.integers(low_i, 5))),
        bounds=(low_b, draw(st.integers(low_b, 200))),
        bounded_probability=draw(st.floats(0, 1)),
        extra_constraint_probability=draw(st.floats(0, 1)))


@settings(max_examples=60, deadline=None)
@given(configs(), st.integers(0, 2**32 - 1))
def test_generated_dtnus_keep_the_invariants(config: GeneratorConfig, seed: int) -> None:
    dtnu = generate_dtnu(seed, config)
    assert validate(dtnu) is dtnu
    assert config.controllables[0] <= len(dtnu.controllables) <= config.controllables[1]
    assert config.uncontrollables[0] <= len(dtnu.uncontrollables) <= config.uncontrollables[1]
    activators = [link.activator for link in dtnu.links]
    assert len(set(activators)) == len(activators) == len(dtnu.uncontrollables)
    low, high = config.bounds
    for link in dtnu.links:
        assert config.link_intervals[0] <= len(link.intervals) <= config.link_intervals[1]
        for x, y in link.intervals:
            assert low <= x <= y <= high
    mentioned = {v for c in dtnu.constraints for v in c.timepoints()}
    mentioned |= {v for link in dtnu.links for v in (link.activator, link.uncontrollable)}
    assert mentioned == set(dtnu.timepoints)
    assert len(dtnu.constraints) <= len(dtnu.timepoints)
    for constraint in dtnu.constraints:
        assert config.disjuncts[0] <= len(constraint.conjuncts) <= config.disjuncts[1]
        for conjunct in constraint.conjuncts:
            assert conjunct.earlier != conjunct.later
            for value in (conjunct.lower, conjunct.upper):
                assert isinstance(value, Fraction) and value.denominator == 1
                assert low <= value <= high


def test_constraints_start_with_the_timepoint_they_cover() -> None:
    config = GeneratorConfig(uncontrollables=(0, 0), extra_constraint_probability=0.0)
    dtnu = generate_dtnu(5, config)
    subjects = [c.conjuncts[0].later for c in dtnu.constraints]
    assert subjects == sorted(subjects, key=dtnu.timepoints.index)
    assert set(subjects) <= set(dtnu.controllables)


def test_bounded_probability_extremes() -> None:
    all_bounded = generate_dtnu(2, GeneratorConfig(bounded_probability=1.0, disjuncts=(1, 1)))
    assert all(c.conjuncts[0].is_unary for c in all_bounded.constraints)
    all_distance = generate_dtnu(2, GeneratorConfig(bounded_probability=0.0))
    assert not any(k.is_unary for c in all_distance.constraints for k in c.conjuncts)


@pytest.mark.parametrize("changes", [
    {"controllables": (5, 4)}, {"controllables": (0, 3)}, {"disjuncts": (0, 2)},
    {"uncontrollables": (1, 11)}, {"bounds": (-1, 10)}, {"link_intervals": (0, 1)},
    {"bounded_probability": 1.5}, {"uncontrollables": (-1, 1)},
])
def test_bad_configuration_is_refused(changes: dict) -> None:
    with pytest.raises(ValueError):
        GeneratorConfig(**changes)


def test_negative_count_is_refused() -> None:
    with pytest.raises(ValueError):
        generate_dtnus(-1, 0)
