"""Exact time values: integers and fractions, plus the two infinities (thesis §2.6).

Propagation adds and compares bounds many times; binary floating point would drift
(the thesis used ``Decimal`` for the same reason).  A finite time is always a
:class:`fractions.Fraction`; only ``-inf`` and ``+inf`` are floats, and they never
mix with a finite value in arithmetic except to absorb it.

This is the one converter of the project (the temporal backends and the DTNU
problem both use it), with one rule, :func:`to_time`.
"""

from __future__ import annotations

import math
from decimal import Decimal
from fractions import Fraction
from typing import Union

Time = Union[Fraction, float]  # noqa: UP007 - a runtime alias; a float is only ever +-inf
"""A finite :class:`~fractions.Fraction`, or ``math.inf`` / ``-math.inf``."""

INF: float = math.inf
NEG_INF: float = -math.inf


def to_time(value: object) -> Time:
    """Convert ints, fractions, decimals, decimal strings and finite floats exactly.

    ``"inf"``, ``"+inf"``, ``"-inf"`` (any case, or ``infinity``) and float or
    decimal infinities give the infinities.  A finite float is read through its
    shortest decimal text (``0.1`` -> ``1/10``, ``20.5`` -> ``41/2``), the way a
    user meant it, never through its binary expansion.  NaN, booleans, malformed
    strings and any other type raise ``ValueError`` naming the value.
    """
    if isinstance(value, bool):
        raise ValueError(f"not a time value: {value!r}")
    if isinstance(value, Fraction):
        return value
    if isinstance(value, int):
        return Fraction(value)
    if isinstance(value, Decimal):
        if value.is_nan():
            raise ValueError("NaN is not a time value")
        if value.is_infinite():
            return INF if value > 0 else NEG_INF
        return Fraction(value)
    if isinstance(value, float):
        if math.isnan(value):
            raise ValueError("NaN is not a time value")
        if math.isinf(value):
            return value
        return Fraction(repr(value))
    if isinstance(value, str):
        text = value.strip().lower()
        if text in ("inf", "+inf", "infinity", "+infinity"):
            return INF
        if text in ("-inf", "-infinity"):
            return NEG_INF
        try:
            return Fraction(text)
        except (ValueError, ZeroDivisionError):
            raise ValueError(f"not a time value: {value!r}") from None
    raise ValueError(f"not a time value: {value!r}")


def time_to_json(value: Time) -> int | str:
    """JSON form: an integer when whole, ``"p/q"`` otherwise, ``"inf"``/``"-inf"``."""
    if isinstance(value, float):
        return "inf" if value > 0 else "-inf"
    if value.denominator == 1:
        return int(value.numerator)
    return f"{value.numerator}/{value.denominator}"


def is_finite(value: Time) -> bool:
    """True for a finite time."""
    return isinstance(value, Fraction)
