"""Checks that a :class:`~maneuver.problems.dtnu.model.DTNU` is well formed.

Definition 1 of the thesis (§6.2.1, restating §2.6) fixes what a DTNU is:

- ``A`` and ``U`` are disjoint sets of named timepoints;
- every free constraint is a disjunction of ``q >= 1`` conjuncts, each ``v_j - v_i in
  [x, y]`` (or ``v in [x, y]``) over known timepoints, ``x, y`` in ``R ∪ {-inf, +inf}``;
- every uncontrollable ``u_j`` has exactly one contingency link ``<a_i, ∨ [x'_k, y'_k],
  u_j>`` whose activator ``a_i`` is controllable, with ``0 <= x'_1 <= y'_1 <= x'_2 <=
  ...``.

We add what the search needs to be sound: an interval is never empty (``x <= y``, and
neither ``[+inf, +inf]`` nor ``[-inf, -inf]``), bounds are exact times (no NaN, no
binary floats), and a contingency link's upper bounds are finite, because an
uncontrollable timepoint must eventually occur (§2.6: "``y`` at latest").

Limits (docs/file-formats.md, "Limits"): every finite bound is below ``10^31`` in
magnitude (:data:`~maneuver.plugins.backends.temporal.time_values.MAX_MAGNITUDE`), and
the bounds brought to integer units (the search multiplies them by the least common
multiple of their denominators) stay below ``10^200`` (:data:`MAX_SCALED`), so that
every time the search computes is exact and within float range.

Every error is an :class:`~maneuver.errors.InputError` whose message names the DTNU
(name or index), the constraint or link (label or index) and the offending value.
"""

from __future__ import annotations

import math
from collections.abc import Container, Iterable, Sequence
from fractions import Fraction

from maneuver.errors import InputError
from maneuver.plugins.backends.temporal.time_values import (
    MAX_MAGNITUDE,
    Time,
    time_to_json,
    to_time,
)
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

__all__ = [
    "MAX_SCALED",
    "build_dtnu",
    "check_conjunct",
    "check_link_intervals",
    "describe_dtnu",
    "validate",
]


MAX_SCALED = 10 ** 200
"""The largest bound times the least common multiple of the bounds' denominators (the
DTNU in the search's integer units) stays below this."""


def describe_dtnu(dtnu: DTNU | None = None, index: int | None = None,
                  name: str | None = None) -> str:
    """How messages name a DTNU: ``DTNU #3 'name'``, ``DTNU #3`` or ``DTNU 'name'``."""
    name = dtnu.name if dtnu is not None and name is None else name
    parts = ["DTNU"]
    if index is not None:
        parts.append(f"#{index}")
    if name:
        parts.append(repr(name))
    if len(parts) == 1:
        parts.append("(unnamed)")
    return " ".join(parts)


def _describe_item(kind: str, index: int, label: str) -> str:
    """``constraint #2 'label'`` or ``constraint #2``."""
    return f"{kind} #{index} {label!r}" if label else f"{kind} #{index}"


def _is_exact_time(value: object) -> bool:
    """A Fraction, or one of the float infinities (the contract of
    :mod:`~maneuver.plugins.backends.temporal.time_values`)."""
    if isinstance(value, Fraction):
        return True
    return isinstance(value, float) and math.isinf(value)


def _shown(lower: Time, upper: Time) -> list[int | str]:
    """An interval as its JSON form (``[3, 2]``, ``["1/2", "inf"]``) for messages."""
    return [time_to_json(lower), time_to_json(upper)]


def _digits(value: Fraction) -> str:
    """A short description of a huge value (``repr`` of a 5000-digit int fails)."""
    return f"a number of about {abs(value).numerator.bit_length() * 3 // 10 + 1} digits"


def _check_bound(value: object, *, source: str | None, where: str, field: str) -> None:
    if not _is_exact_time(value):
        raise InputError(f"{where}: bound is not an exact time (Fraction or +-inf); "
                         "convert it with to_time", source=source, field=field, value=value)
    if isinstance(value, Fraction) and not abs(value) < MAX_MAGNITUDE:
        shown = time_to_json(value) if abs(value) < 10 ** 60 else _digits(value)
        raise InputError(f"{where}: bound out of range (a finite bound must be below 1e31 "
                         "in magnitude)", source=source, field=field, value=shown)


def check_conjunct(conjunct: Conjunct, known: Container[str], *,
                   source: str | None, where: str, field: str) -> None:
    """Check one conjunct: known timepoints, exact bounds, a non-empty interval.

    ``where`` is the human part of the message (``DTNU #0: constraint #2: conjunct #1``),
    ``field`` the path to the conjunct (``constraints[2].conjuncts[1]``).  Public so that
    file readers can check a conjunct as soon as they read it and report a line number.
    """
    if not isinstance(conjunct, Conjunct):
        raise InputError(f"{where}: not a Conjunct", source=source, field=field, value=conjunct)
    for role in ("later", "earlier"):
        name = getattr(conjunct, role)
        if role == "earlier" and name is None:
            continue
        if not isinstance(name, str) or name not in known:
            raise InputError(f"{where}: unknown timepoint", source=source,
                             field=f"{field}.{role}", value=name)
    _check_bound(conjunct.lower, source=source, where=where, field=f"{field}.lower")
    _check_bound(conjunct.upper, source=source, where=where, field=f"{field}.upper")
    _check_interval(conjunct.lower, conjunct.upper, source=source, where=where, field=field)


def _check_interval(lower: Time, upper: Time, *, source: str | None, where: str,
                    field: str) -> None:
    if lower > upper:
        raise InputError(f"{where}: lower bound exceeds upper bound", source=source,
                         field=field, value=_shown(lower, upper))
    if lower == math.inf or upper == -math.inf:
        raise InputError(f"{where}: the interval holds no real time", source=source,
                         field=field, value=_shown(lower, upper))


def check_link_intervals(intervals: Sequence[tuple[Time, Time]], *, source: str | None,
                         where: str, field: str) -> None:
    """Check ``0 <= x1 <= y1 <= x2 <= y2 <= ...`` with finite bounds (Definition 1).

    Intervals may touch (``y_k == x_{k+1}``, as the definition allows) but not overlap
    or come out of order.  Finite upper bounds: the uncontrollable must occur.
    """
    if not isinstance(intervals, tuple | list) or not intervals:
        raise InputError(f"{where}: a contingency link needs at least one interval",
                         source=source, field=f"{field}.intervals", value=intervals)
    previous_upper: Time | None = None
    for k, interval in enumerate(intervals):
        item_field = f"{field}.intervals[{k}]"
        item_where = f"{where}: interval #{k}"
        if not isinstance(interval, tuple | list) or len(interval) != 2:
            raise InputError(f"{item_where}: an interval is a pair [lower, upper]",
                             source=source, field=item_field, value=interval)
        lower, upper = interval
        _check_bound(lower, source=source, where=item_where, field=f"{item_field}.lower")
        _check_bound(upper, source=source, where=item_where, field=f"{item_field}.upper")
        if not (isinstance(lower, Fraction) and isinstance(upper, Fraction)):
            raise InputError(f"{item_where}: contingency bounds must be finite "
                             "(an uncontrollable timepoint must occur)", source=source,
                             field=item_field, value=_shown(lower, upper))
        if lower < 0:
            raise InputError(f"{item_where}: contingency bounds must be >= 0", source=source,
                             field=item_field, value=_shown(lower, upper))
        _check_interval(lower, upper, source=source, where=item_where, field=item_field)
        if previous_upper is not None and lower < previous_upper:
            raise InputError(f"{item_where}: intervals must be ordered and must not overlap "
                             f"(starts before the previous one ends at {previous_upper})",
                             source=source, field=item_field, value=_shown(lower, upper))
        previous_upper = upper


def _check_names(dtnu: DTNU, source: str | None, who: str) -> None:
    seen: dict[str, str] = {}
    for kind in ("controllables", "uncontrollables"):
        names = getattr(dtnu, kind)
        if not isinstance(names, tuple):
            raise InputError(f"{who}: {kind} must be a tuple of names", source=source,
                             field=kind, value=names)
        for k, name in enumerate(names):
            if not isinstance(name, str) or not name:
                raise InputError(f"{who}: a timepoint name must be a non-empty string",
                                 source=source, field=f"{kind}[{k}]", value=name)
            if name in seen:
                both = "both controllable and uncontrollable" if seen[name] != kind \
                    else f"listed twice in {kind}"
                raise InputError(f"{who}: timepoint is {both}", source=source,
                                 field=f"{kind}[{k}]", value=name)
            seen[name] = kind


def _item_place(item: object, expected: type, name: str, i: int, who: str,
                source: str | None) -> tuple[str, str]:
    """``(field, description)`` of item ``i`` of the DTNU's ``name + "s"``, after
    refusing an item of the wrong type."""
    field = f"{name}s[{i}]"
    if not isinstance(item, expected):
        raise InputError(f"{who}: {name} #{i}: not a {expected.__name__}", source=source,
                         field=field, value=item)
    return field, f"{who}: {_describe_item(name, i, item.label)}"


def _check_constraints(dtnu: DTNU, source: str | None, who: str) -> None:
    known = dtnu.index
    for i, constraint in enumerate(dtnu.constraints):
        field, what = _item_place(constraint, Constraint, "constraint", i, who, source)
        if not isinstance(constraint.conjuncts, tuple) or not constraint.conjuncts:
            raise InputError(f"{what}: a constraint needs at least one conjunct",
                             source=source, field=f"{field}.conjuncts",
                             value=constraint.conjuncts)
        for k, conjunct in enumerate(constraint.conjuncts):
            check_conjunct(conjunct, known, source=source, where=f"{what}: conjunct #{k}",
                           field=f"{field}.conjuncts[{k}]")


def _check_links(dtnu: DTNU, source: str | None, who: str) -> None:
    controllable = set(dtnu.controllables)
    uncontrollable = set(dtnu.uncontrollables)
    linked: dict[str, int] = {}
    for i, link in enumerate(dtnu.links):
        field, what = _item_place(link, ContingencyLink, "link", i, who, source)
        if link.activator not in controllable:
            reason = ("the activator must be controllable, not uncontrollable"
                      if link.activator in uncontrollable else "unknown activator timepoint")
            raise InputError(f"{what}: {reason}", source=source, field=f"{field}.activator",
                             value=link.activator)
        if link.uncontrollable not in uncontrollable:
            reason = ("the linked timepoint is controllable"
                      if link.uncontrollable in controllable else "unknown uncontrollable")
            raise InputError(f"{what}: {reason}", source=source,
                             field=f"{field}.uncontrollable", value=link.uncontrollable)
        if link.uncontrollable in linked:
            raise InputError(f"{what}: uncontrollable already has link "
                             f"#{linked[link.uncontrollable]} (exactly one allowed)",
                             source=source, field=f"{field}.uncontrollable",
                             value=link.uncontrollable)
        linked[link.uncontrollable] = i
        check_link_intervals(link.intervals, source=source, where=what, field=field)
    for name in dtnu.uncontrollables:
        if name not in linked:
            raise InputError(f"{who}: uncontrollable timepoint has no contingency link",
                             source=source, field="uncontrollables", value=name)


def validate(dtnu: DTNU, source: str | None = None, *, index: int | None = None) -> DTNU:
    """Return ``dtnu`` unchanged if it is a DTNU of Definition 1 (thesis §6.2.1), else
    raise :class:`~maneuver.errors.InputError`.

    ``source`` (a file name, say) prefixes every message; ``index`` is the DTNU's place
    in its file, used with its name to say which DTNU is wrong.
    """
    who = describe_dtnu(dtnu if isinstance(dtnu, DTNU) else None, index)
    if not isinstance(dtnu, DTNU):
        raise InputError(f"{who}: not a DTNU", source=source, value=dtnu)
    if not isinstance(dtnu.name, str):
        raise InputError(f"{who}: the name must be a string", source=source, field="name",
                         value=dtnu.name)
    _check_names(dtnu, source, who)
    if not isinstance(dtnu.constraints, tuple) or not isinstance(dtnu.links, tuple):
        raise InputError(f"{who}: constraints and links must be tuples", source=source)
    _check_constraints(dtnu, source, who)
    _check_links(dtnu, source, who)
    _check_scale(dtnu, source, who)
    return dtnu


def _check_scale(dtnu: DTNU, source: str | None, who: str) -> None:
    """The bounds in integer units (times the lcm of their denominators) stay below
    :data:`MAX_SCALED`; stops as soon as the product passes it."""
    bounds = [(f"constraints[{i}].conjuncts[{k}].{side}", getattr(j, side))
              for i, c in enumerate(dtnu.constraints) for k, j in enumerate(c.conjuncts)
              for side in ("lower", "upper")]
    bounds += [(f"links[{i}].intervals[{k}]", b) for i, link in enumerate(dtnu.links)
               for k, pair in enumerate(link.intervals) for b in pair]
    finite = [(field, b) for field, b in bounds if isinstance(b, Fraction)]
    if not finite:
        return
    largest = max(max(abs(b) for _, b in finite), Fraction(1))
    scale = 1
    for field, bound in finite:
        scale = math.lcm(scale, bound.denominator)
        if largest * scale >= MAX_SCALED:
            raise InputError(f"{who}: the bounds need too fine a common unit: brought to "
                             "one denominator (the least common multiple of theirs), they "
                             "exceed 1e200; use fewer distinct or simpler fractions",
                             source=source, field=field,
                             value=f"denominator of {len(str(bound.denominator))} digits")


def _convert(value: object, *, source: str | None, where: str, field: str) -> Time:
    try:
        return to_time(value)
    except ValueError as exc:
        raise InputError(f"{where}: {exc}", source=source, field=field, value=value) from None


def _build_conjunct(raw: object, *, source: str | None, where: str, field: str) -> Conjunct:
    """A Conjunct, ``(later, earlier | None, lower, upper)`` or ``(later, lower, upper)``."""
    if isinstance(raw, Conjunct):
        later, earlier, lower, upper = raw.later, raw.earlier, raw.lower, raw.upper
    elif isinstance(raw, tuple | list) and len(raw) == 4:
        later, earlier, lower, upper = raw
    elif isinstance(raw, tuple | list) and len(raw) == 3:
        (later, lower, upper), earlier = raw, None
    else:
        raise InputError(f"{where}: a conjunct is (later, earlier, lower, upper) or "
                         "(later, lower, upper)", source=source, field=field, value=raw)
    return Conjunct(later, earlier,
                    _convert(lower, source=source, where=where, field=f"{field}.lower"),
                    _convert(upper, source=source, where=where, field=f"{field}.upper"))


def build_dtnu(controllables: Iterable[str], uncontrollables: Iterable[str],
               constraints: Iterable[Constraint | Sequence[object]],
               links: Iterable[ContingencyLink | Sequence[object]], name: str = "",
               source: str | None = None) -> DTNU:
    """Build and validate a DTNU from plain Python data, converting bounds with ``to_time``.

    A constraint is a :class:`Constraint` or a sequence of conjuncts; a conjunct is a
    :class:`Conjunct`, ``(later, earlier, lower, upper)`` (``earlier`` may be ``None``)
    or ``(later, lower, upper)``.  A link is a :class:`ContingencyLink` or
    ``(activator, [(x1, y1), ...], uncontrollable)``, the thesis' order (§6.1).
    Numbers may be ints, floats, decimals, fractions or strings such as ``"3/2"``.
    """
    who = describe_dtnu(name=name)
    built_constraints = []
    for i, raw in enumerate(constraints):
        label, conjuncts = "", raw
        if isinstance(raw, Constraint):
            label, conjuncts = raw.label, raw.conjuncts
        where = f"{who}: {_describe_item('constraint', i, label)}"
        if not isinstance(conjuncts, tuple | list):
            raise InputError(f"{where}: a constraint is a sequence of conjuncts",
                             source=source, field=f"constraints[{i}]", value=raw)
        built_constraints.append(Constraint(tuple(
            _build_conjunct(c, source=source, where=f"{where}: conjunct #{k}",
                            field=f"constraints[{i}].conjuncts[{k}]")
            for k, c in enumerate(conjuncts)), label=label))
    built_links = []
    for i, raw in enumerate(links):
        if isinstance(raw, ContingencyLink):
            activator, intervals, uncontrollable, label = (raw.activator, raw.intervals,
                                                           raw.uncontrollable, raw.label)
        elif isinstance(raw, tuple | list) and len(raw) == 3:
            (activator, intervals, uncontrollable), label = raw, ""
        else:
            raise InputError(f"{who}: link #{i}: a link is (activator, intervals, "
                             "uncontrollable)", source=source, field=f"links[{i}]", value=raw)
        where = f"{who}: {_describe_item('link', i, label)}"
        converted = []
        for k, interval in enumerate(intervals):
            field = f"links[{i}].intervals[{k}]"
            if not isinstance(interval, tuple | list) or len(interval) != 2:
                raise InputError(f"{where}: an interval is a pair [lower, upper]",
                                 source=source, field=field, value=interval)
            converted.append(tuple(_convert(b, source=source, where=where, field=field)
                                   for b in interval))
        built_links.append(ContingencyLink(activator, tuple(converted), uncontrollable,
                                           label=label))
    dtnu = DTNU(tuple(controllables), tuple(uncontrollables), tuple(built_constraints),
                tuple(built_links), name=name)
    return validate(dtnu, source)
