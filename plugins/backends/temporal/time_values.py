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
import re
from decimal import Decimal
from fractions import Fraction
from typing import Union

Time = Union[Fraction, float]  # noqa: UP007 - a runtime alias; a float is only ever +-inf
"""A finite :class:`~fractions.Fraction`, or ``math.inf`` / ``-math.inf``."""

INF: float = math.inf
NEG_INF: float = -math.inf


MAX_SIGNIFICANT_DIGITS = 40
"""A decimal number (text, :class:`~decimal.Decimal` or float) has at most this many
significant digits (leading and trailing zeros not counted)."""

MAX_EXPONENT = 30
"""A decimal number written ``d.ddd × 10^E`` (scientific form) has ``-30 <= E <= 30``:
its magnitude is below ``10^31`` and its finest digit is no finer than ``10^-69``."""

MAX_MAGNITUDE = 10 ** (MAX_EXPONENT + 1)
"""Every finite bound of an instance is below this in magnitude (``|x| < 10^31``): the
DTNU checks hold ints, fractions and ``p/q`` texts to it, whatever their form."""

MAX_FRACTION_DIGITS = 300
"""``p`` and ``q`` of a ``"p/q"`` text have at most this many digits each (the writer
emits exact times this way; any such value stays in float range)."""

_DECIMAL = re.compile(r"([-+]?)(?=\d|\.\d)(\d+(?:_\d+)*)?(?:\.(\d+(?:_\d+)*)?)?"
                      r"(?:e([-+]?\d+(?:_\d+)*))?")
_FRACTION = re.compile(r"([-+]?)(\d+(?:_\d+)*)\s*/\s*(\d+(?:_\d+)*)")


def _limited_decimal(negative: bool, digits: str, point_exponent: int, shown: object) -> Fraction:
    """``±digits × 10^point_exponent`` after the limits above (nothing expanded before)."""
    stripped = digits.lstrip("0")
    if not stripped:
        return Fraction(0)
    kept = stripped.rstrip("0")
    point_exponent += len(stripped) - len(kept)
    exponent = point_exponent + len(kept) - 1
    if len(kept) > MAX_SIGNIFICANT_DIGITS:
        raise ValueError(f"time value has {len(kept)} significant digits, more than the "
                         f"limit of {MAX_SIGNIFICANT_DIGITS}: {_short(shown)}")
    if not -MAX_EXPONENT <= exponent <= MAX_EXPONENT:
        raise ValueError(f"time value out of range (about 1e{exponent}; the exponent of a "
                         f"decimal number is limited to -{MAX_EXPONENT}..{MAX_EXPONENT}): "
                         f"{_short(shown)}")
    mantissa = -int(kept) if negative else int(kept)
    if point_exponent >= 0:
        return Fraction(mantissa * 10 ** point_exponent)
    return Fraction(mantissa, 10 ** -point_exponent)


def _short(value: object) -> str:
    """``repr(value)``, cut to 60 characters (a hostile value may be megabytes long)."""
    if isinstance(value, int | Fraction) and not abs(value) < 10 ** 60:
        digits = abs(Fraction(value)).numerator.bit_length() * 3 // 10
        return f"a number of about {digits} digits"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _from_text(value: str) -> Time:
    text = value.strip().lower()
    if text in ("inf", "+inf", "infinity", "+infinity"):
        return INF
    if text in ("-inf", "-infinity"):
        return NEG_INF
    match = _DECIMAL.fullmatch(text)
    if match:
        sign, whole, fraction, exponent = match.groups()
        whole = (whole or "").replace("_", "")
        fraction = (fraction or "").replace("_", "")
        power = 0
        if exponent:
            exponent = exponent.replace("_", "")
            digits = exponent.lstrip("+-").lstrip("0")
            if len(digits) > 9:
                raise ValueError(f"time value out of range (exponent of {len(digits)} "
                                 f"digits): {_short(value)}")
            power = int(exponent)
        return _limited_decimal(sign == "-", whole + fraction, power - len(fraction), value)
    match = _FRACTION.fullmatch(text)
    if match:
        sign, numerator, denominator = (g.replace("_", "") for g in match.groups())
        for part in (numerator, denominator):
            if len(part.lstrip("0")) > MAX_FRACTION_DIGITS:
                raise ValueError(f"time value has a fraction part of {len(part)} digits, "
                                 f"more than the limit of {MAX_FRACTION_DIGITS}: "
                                 f"{_short(value)}")
        if not denominator.strip("0"):
            raise ValueError(f"not a time value: {_short(value)} (zero denominator)")
        return Fraction(int(sign + numerator), int(denominator))
    raise ValueError(f"not a time value: {_short(value)}")


def to_time(value: object, *, bound: bool = False) -> Time:
    """Convert ints, fractions, decimals, decimal strings and finite floats exactly.

    ``"inf"``, ``"+inf"``, ``"-inf"`` (any case, or ``infinity``) and float or
    decimal infinities give the infinities.  A finite float is read through its
    shortest decimal text (``0.1`` -> ``1/10``, ``20.5`` -> ``41/2``), the way a
    user meant it, never through its binary expansion.  NaN, booleans, malformed
    strings and any other type raise ``ValueError`` naming the value.

    Limits, checked on the text before anything is expanded (so that
    ``"1e999999999"`` is refused at once instead of building ``10**999999999``): a
    decimal number (a string, a :class:`~decimal.Decimal`, a float) has at most
    :data:`MAX_SIGNIFICANT_DIGITS` significant digits and a scientific exponent within
    ``±``:data:`MAX_EXPONENT`; ``"p/q"`` has at most :data:`MAX_FRACTION_DIGITS` digits
    in ``p`` and in ``q``.  Ints and Fractions are exact values already and pass
    unchanged, unless ``bound`` is true: then a finite result must also be below
    :data:`MAX_MAGNITUDE` (the readers of instance files convert every bound so).  A
    value beyond a limit raises ``ValueError`` saying which limit.
    """
    time = _to_time(value)
    if bound and isinstance(time, Fraction) and not abs(time) < MAX_MAGNITUDE:
        raise ValueError(f"time value out of range (a finite bound must be below 1e"
                         f"{MAX_EXPONENT + 1} in magnitude): {_short(value)}")
    return time


def _to_time(value: object) -> Time:
    """:func:`to_time` without the magnitude check."""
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
        sign, digits, exponent = value.as_tuple()
        assert isinstance(exponent, int)
        return _limited_decimal(bool(sign), "".join(map(str, digits)), exponent, value)
    if isinstance(value, float):
        if math.isnan(value):
            raise ValueError("NaN is not a time value")
        if math.isinf(value):
            return value
        return _from_text(repr(value))
    if isinstance(value, str):
        return _from_text(value)
    raise ValueError(f"not a time value: {_short(value)}")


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
