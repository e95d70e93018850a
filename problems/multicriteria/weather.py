"""The weather of a drive and the fine / moderate / difficult classes (thesis §5.2.1,
§5.2.4).

A weather is ``(rain, fog, wind)``: the thesis' ``u1, u2, u3``, each an intensity on a
0-10 scale (the thesis uses the integers 0..10; any real number in ``[0, 10]`` is
accepted here).  The three classes of the experiments of §5.2.4 are defined here and
nowhere else, by the strongest of the three intensities:

- ``fine``: every intensity at most 3;
- ``moderate``: the strongest between 4 and 6;
- ``difficult``: the strongest at least 7.

Why the strongest: one heavy component (a storm of wind in dry weather) is enough to
make many edges hard for the vehicle, so a weather is as difficult as its worst part.
The classes cover ``[0, 10]^3`` with no gap (a strongest intensity of 3.5 is
``moderate``: the bounds are ``<= 3``, ``< 7``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from maneuver.errors import InputError

#: The weather fields, in the order of the feature vector (thesis §5.2.1).
FIELDS = ("rain", "fog", "wind")
LOW, HIGH = 0.0, 10.0

#: ``class name -> (lowest, highest)`` strongest integer intensity of the class.
CLASSES: dict[str, tuple[int, int]] = {"fine": (0, 3), "moderate": (4, 6),
                                       "difficult": (7, 10)}
FINE_MAX = 3.0
DIFFICULT_MIN = 7.0


def check_intensity(value: Any, field: str, source: str | None = None) -> float:
    """``value`` as a float in ``[0, 10]``; a bool, a non-number, NaN or a value out of
    range is an :class:`~maneuver.errors.InputError` naming ``field`` and the value."""
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        hint = " (got None)" if value is None else ""  # InputError shows no None value
        raise InputError(f"expected a number from 0 to 10{hint}", source=source, field=field,
                         value=value)
    if isinstance(value, int | np.integer) and not LOW <= value <= HIGH:
        # float() of an int of hundreds of digits overflows: compare it as an int
        raise InputError("expected a number from 0 to 10", source=source, field=field,
                         value=value)
    number = float(value)
    if not (math.isfinite(number) and LOW <= number <= HIGH):
        raise InputError("expected a number from 0 to 10", source=source, field=field,
                         value=value)
    return number


@dataclass(frozen=True)
class Weather:
    """Rain, fog and wind intensities (each 0-10), checked when built."""

    rain: float
    fog: float
    wind: float

    def __post_init__(self) -> None:
        for name in FIELDS:
            object.__setattr__(self, name, check_intensity(getattr(self, name), name))

    @classmethod
    def from_mapping(cls, data: Any, source: str | None = None) -> Weather:
        """A weather from ``{"rain": .., "fog": .., "wind": ..}`` (a file's table)."""
        if not isinstance(data, dict):
            raise InputError("a weather must be a table with rain, fog and wind",
                             source=source, field="weather", value=type(data).__name__)
        unknown = sorted(str(k) for k in data if k not in FIELDS)
        if unknown:
            raise InputError(f"unknown weather fields {unknown}; known: {list(FIELDS)}",
                             source=source, field="weather")
        values = {}
        for name in FIELDS:
            if name not in data:
                raise InputError("missing field", source=source, field=f"weather.{name}")
            values[name] = check_intensity(data[name], f"weather.{name}", source)
        return cls(**values)

    def as_tuple(self) -> tuple[float, float, float]:
        """``(rain, fog, wind)``: the first three features of an edge (§5.2.1)."""
        return (self.rain, self.fog, self.wind)

    @property
    def category(self) -> str:
        """``fine``, ``moderate`` or ``difficult`` (:func:`weather_class`)."""
        return weather_class(self)


def weather_class(weather: Weather) -> str:
    """The class of ``weather`` by its strongest intensity (module docstring)."""
    strongest = max(weather.as_tuple())
    if strongest <= FINE_MAX:
        return "fine"
    if strongest < DIFFICULT_MIN:
        return "moderate"
    return "difficult"


def check_class(name: Any, field: str = "weather class") -> str:
    """``name`` if it is a class name, else an InputError listing the classes."""
    if name not in CLASSES:
        raise InputError(f"unknown weather class; known: {', '.join(CLASSES)}", field=field,
                         value=name)
    return str(name)


def random_weather(rng: np.random.Generator) -> Weather:
    """A weather of independent uniform integer intensities 0..10 (the training data's:
    the thesis varies ``u1, u2, u3`` over their whole scales)."""
    rain, fog, wind = (int(v) for v in rng.integers(0, 11, size=3))
    return Weather(rain, fog, wind)


def sample_weather(name: str, rng: np.random.Generator) -> Weather:
    """A weather of class ``name``: integer intensities, uniform among those of the class
    (rejection from the uniform weather, at most a few draws: the rarest class, fine,
    holds 64 of the 1331 integer weathers)."""
    check_class(name)
    while True:
        weather = random_weather(rng)
        if weather_class(weather) == name:
            return weather
