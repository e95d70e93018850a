"""Weathers and their classes (thesis §5.2.1, §5.2.4): one definition, checked values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maneuver.errors import InputError, ManeuverError
from maneuver.problems.multicriteria.weather import (
    CLASSES,
    Weather,
    random_weather,
    sample_weather,
    weather_class,
)


@pytest.mark.parametrize(("values", "expected"), [
    ((0, 0, 0), "fine"), ((3, 3, 3), "fine"), ((3.5, 0, 0), "moderate"),
    ((0, 4, 1), "moderate"), ((6, 6, 6), "moderate"), ((0, 0, 7), "difficult"),
    ((10, 10, 10), "difficult"), ((6.99, 2, 2), "moderate"),
])
def test_the_class_is_set_by_the_strongest_intensity(values, expected):
    weather = Weather(*values)
    assert weather_class(weather) == expected == weather.category


def test_every_integer_weather_has_the_class_its_range_says():
    for rain in range(11):
        for fog in range(11):
            for wind in range(11):
                name = weather_class(Weather(rain, fog, wind))
                low, high = CLASSES[name]
                assert low <= max(rain, fog, wind) <= high


@pytest.mark.parametrize(("field", "value"), [
    ("rain", -1), ("fog", 10.5), ("wind", math.nan), ("rain", "7"), ("fog", True),
    ("wind", None), ("rain", math.inf),
])
def test_a_bad_intensity_is_one_line_naming_field_and_value(field, value):
    values = {"rain": 1, "fog": 2, "wind": 3, field: value}
    with pytest.raises(InputError) as caught:
        Weather(**values)
    text = str(caught.value)
    assert f"field '{field}'" in text and repr(value) in text and "\n" not in text
    assert isinstance(caught.value, ManeuverError)


def test_a_weather_table_is_checked_with_its_source():
    assert Weather.from_mapping({"rain": 2, "fog": 0, "wind": 9}) == Weather(2, 0, 9)
    with pytest.raises(InputError, match=r"w\.json: field 'weather\.fog': expected a number"):
        Weather.from_mapping({"rain": 2, "fog": "thick", "wind": 9}, source="w.json")
    with pytest.raises(InputError, match=r"weather\.wind': missing"):
        Weather.from_mapping({"rain": 2, "fog": 1})
    with pytest.raises(InputError, match="unknown weather fields"):
        Weather.from_mapping({"rain": 2, "fog": 1, "wind": 0, "snow": 4})


@pytest.mark.parametrize("name", list(CLASSES))
def test_sampling_a_class_gives_weathers_of_that_class(name):
    rng = np.random.default_rng(5)
    for _ in range(30):
        assert sample_weather(name, rng).category == name


def test_an_unknown_class_is_refused():
    with pytest.raises(InputError, match="unknown weather class; known: fine, moderate"):
        sample_weather("stormy", np.random.default_rng(0))


def test_random_weathers_are_integers_over_the_whole_scale_and_seeded():
    draws = [random_weather(np.random.default_rng(3)) for _ in range(2)]
    assert draws[0] == draws[1]
    rng = np.random.default_rng(1)
    values = np.array([random_weather(rng).as_tuple() for _ in range(600)])
    assert values.min() == 0 and values.max() == 10
    assert np.all(values == np.round(values))
