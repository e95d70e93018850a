"""maneuver's own DTNU JSON format, exact both ways.

One DTNU is an object::

    {"name": "figure-6-2",
     "controllables": ["a1", "a2"], "uncontrollables": ["u1"],
     "constraints": [{"label": "c0",
                      "disjuncts": [
                          {"later": "a2", "earlier": "a1", "lower": 0, "upper": "3/2"},
                          {"later": "a2", "earlier": null, "lower": "-inf", "upper": 5}]}],
     "links": [{"activator": "a1", "uncontrollable": "u1", "intervals": [[5, 20]]}]}

and a file holds either one such object or ``{"dtnus": [ ... ]}``.  A bound is an
integer, a decimal number, a ``"p/q"`` string or ``"inf"``/``"-inf"``; decimals are read
exactly (``0.1`` is 1/10, never a binary float), and the writer emits integers and
``"p/q"`` strings only, so writing and reading back gives the same DTNU.  ``earlier``
null (or absent) makes a unary conjunct ``later in [lower, upper]`` (§6.2.5's "bounded"
conjunct).  ``name``, ``uncontrollables``, ``links`` and a constraint's or link's
``label`` may be omitted.  Any other key is an error: a misspelt key must not be
silently ignored; so is a key given twice in one object, and ``NaN``/``Infinity``.
Numbers obey the limits of :func:`~maneuver.plugins.backends.temporal.time_values.to_time`
and :mod:`~maneuver.problems.dtnu.instance_checks` (docs/file-formats.md, "Limits");
nesting too deep for the parser is refused in one line.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from decimal import Decimal
from typing import Any

from maneuver.errors import InputError
from maneuver.json_data import no_duplicate_keys
from maneuver.plugins.backends.temporal.time_values import Time, time_to_json, to_time
from maneuver.problems.dtnu.instance_checks import describe_dtnu, validate
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

__all__ = ["dtnu_from_dict", "dtnu_to_dict", "dumps_dtnus", "loads_dtnus"]

_DTNU_KEYS = {"name", "controllables", "uncontrollables", "constraints", "links"}
_DTNU_REQUIRED = {"controllables", "constraints"}
_CONSTRAINT_KEYS = {"label", "disjuncts"}
_CONJUNCT_KEYS = {"later", "earlier", "lower", "upper"}
_CONJUNCT_REQUIRED = {"later", "lower", "upper"}
_LINK_KEYS = {"label", "activator", "uncontrollable", "intervals"}
_LINK_REQUIRED = {"activator", "uncontrollable", "intervals"}


def dtnu_to_dict(dtnu: DTNU) -> dict[str, Any]:
    """The JSON object of one DTNU (bounds through :func:`time_to_json`)."""
    constraints = []
    for constraint in dtnu.constraints:
        item: dict[str, Any] = {"label": constraint.label} if constraint.label else {}
        item["disjuncts"] = [
            {"later": c.later, "earlier": c.earlier, "lower": time_to_json(c.lower),
             "upper": time_to_json(c.upper)} for c in constraint.conjuncts]
        constraints.append(item)
    links = []
    for link in dtnu.links:
        entry: dict[str, Any] = {"label": link.label} if link.label else {}
        entry.update(activator=link.activator, uncontrollable=link.uncontrollable,
                     intervals=[[time_to_json(x), time_to_json(y)] for x, y in link.intervals])
        links.append(entry)
    return {"name": dtnu.name, "controllables": list(dtnu.controllables),
            "uncontrollables": list(dtnu.uncontrollables), "constraints": constraints,
            "links": links}


def _dtnu_text(dtnu: DTNU, pad: str) -> str:
    """One DTNU laid out for people: a line per key, a line per constraint and link."""
    data = dtnu_to_dict(dtnu)
    rows = []
    for key, value in data.items():
        if key in ("constraints", "links") and value:
            items = ",\n".join(f"{pad}  {json.dumps(v, ensure_ascii=False)}" for v in value)
            rows.append(f"{pad} {json.dumps(key)}: [\n{items}\n{pad} ]")
        else:
            rows.append(f"{pad} {json.dumps(key)}: {json.dumps(value, ensure_ascii=False)}")
    return f"{pad}{{\n" + ",\n".join(rows) + f"\n{pad}}}"


def dumps_dtnus(dtnus: DTNU | Sequence[DTNU]) -> str:
    """JSON text: one object for a single DTNU, ``{"dtnus": [...]}`` for a sequence."""
    if isinstance(dtnus, DTNU):
        return _dtnu_text(dtnus, "") + "\n"
    body = ",\n".join(_dtnu_text(d, "  ") for d in dtnus)
    return '{"dtnus": [\n' + body + "\n]}\n" if body else '{"dtnus": []}\n'


class _Reader:
    """Turns one decoded JSON object into a DTNU, naming file, DTNU and field on error."""

    def __init__(self, source: str | None, index: int | None, prefix: str) -> None:
        self.source = source
        self.index = index
        self.prefix = prefix
        self.who = describe_dtnu(index=index)

    def fail(self, message: str, field: str, value: object = None) -> InputError:
        return InputError(f"{self.who}: {message}", source=self.source,
                          field=f"{self.prefix}{field}" if field else self.prefix.rstrip("."),
                          value=value)

    def keys(self, data: object, field: str, allowed: set[str], required: set[str],
             what: str) -> dict[str, Any]:
        if not isinstance(data, dict):
            raise self.fail(f"{what} must be a JSON object", field, data)
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise self.fail(f"unknown key in {what} (allowed: {', '.join(sorted(allowed))})",
                            f"{field}.{unknown[0]}" if field else unknown[0], unknown[0])
        missing = sorted(required - set(data))
        if missing:
            raise self.fail(f"{what} lacks key {missing[0]!r}", field)
        return data

    def names(self, data: dict[str, Any], key: str) -> tuple[str, ...]:
        value = data.get(key, [])
        if not isinstance(value, list):
            raise self.fail("must be a list of timepoint names", key, value)
        for k, name in enumerate(value):
            if not isinstance(name, str):
                raise self.fail("a timepoint name must be a string", f"{key}[{k}]", name)
        return tuple(value)

    def label(self, data: dict[str, Any], field: str) -> str:
        label = data.get("label", "")
        if not isinstance(label, str):
            raise self.fail("a label must be a string", f"{field}.label", label)
        return label

    def time(self, value: object, field: str) -> Time:
        try:
            return to_time(value, bound=True)
        except ValueError as exc:
            raise self.fail(str(exc), field, value) from None

    def conjunct(self, data: object, field: str) -> Conjunct:
        item = self.keys(data, field, _CONJUNCT_KEYS, _CONJUNCT_REQUIRED, "a disjunct")
        later, earlier = item["later"], item.get("earlier")
        if not isinstance(later, str):
            raise self.fail("'later' must be a timepoint name", f"{field}.later", later)
        if earlier is not None and not isinstance(earlier, str):
            raise self.fail("'earlier' must be a timepoint name or null", f"{field}.earlier",
                            earlier)
        return Conjunct(later, earlier, self.time(item["lower"], f"{field}.lower"),
                        self.time(item["upper"], f"{field}.upper"))

    def constraint(self, data: object, field: str) -> Constraint:
        item = self.keys(data, field, _CONSTRAINT_KEYS, {"disjuncts"}, "a constraint")
        disjuncts = item["disjuncts"]
        if not isinstance(disjuncts, list) or not disjuncts:
            raise self.fail("a constraint needs a non-empty list of disjuncts",
                            f"{field}.disjuncts", disjuncts)
        return Constraint(tuple(self.conjunct(c, f"{field}.disjuncts[{k}]")
                                for k, c in enumerate(disjuncts)),
                          label=self.label(item, field))

    def link(self, data: object, field: str) -> ContingencyLink:
        item = self.keys(data, field, _LINK_KEYS, _LINK_REQUIRED, "a contingency link")
        for key in ("activator", "uncontrollable"):
            if not isinstance(item[key], str):
                raise self.fail(f"'{key}' must be a timepoint name", f"{field}.{key}", item[key])
        intervals = item["intervals"]
        if not isinstance(intervals, list) or not intervals:
            raise self.fail("a link needs a non-empty list of intervals", f"{field}.intervals",
                            intervals)
        pairs = []
        for k, pair in enumerate(intervals):
            where = f"{field}.intervals[{k}]"
            if not isinstance(pair, list) or len(pair) != 2:
                raise self.fail("an interval is a pair [lower, upper]", where, pair)
            pairs.append((self.time(pair[0], f"{where}[0]"), self.time(pair[1], f"{where}[1]")))
        return ContingencyLink(item["activator"], tuple(pairs), item["uncontrollable"],
                               label=self.label(item, field))

    def dtnu(self, data: object) -> DTNU:
        item = self.keys(data, "", _DTNU_KEYS, _DTNU_REQUIRED, "a DTNU")
        name = item.get("name", "")
        if not isinstance(name, str):
            raise self.fail("the name must be a string", "name", name)
        self.who = describe_dtnu(index=self.index, name=name)
        for key in ("constraints", "links"):
            if not isinstance(item.get(key, []), list):
                raise self.fail("must be a list", key, item[key])
        dtnu = DTNU(self.names(item, "controllables"), self.names(item, "uncontrollables"),
                    tuple(self.constraint(c, f"constraints[{i}]")
                          for i, c in enumerate(item["constraints"])),
                    tuple(self.link(link, f"links[{i}]")
                          for i, link in enumerate(item.get("links", []))),
                    name=name)
        return dtnu


def dtnu_from_dict(data: object, *, source: str | None = None,
                   index: int | None = None) -> DTNU:
    """One validated DTNU from its decoded JSON object."""
    prefix = f"dtnus[{index}]." if index is not None else ""
    dtnu = _Reader(source, index, prefix).dtnu(data)
    return validate(dtnu, source, index=index)


def _reject_constant(token: str) -> float:
    raise ValueError(f"{token} is not a JSON number; write \"inf\" or \"-inf\" for infinities")


def loads_dtnus(text: str, *, source: str | None = None) -> list[DTNU]:
    """Every DTNU of a JSON text: one object, or ``{"dtnus": [...]}``."""
    try:
        data = json.loads(text, parse_float=Decimal, parse_constant=_reject_constant,
                          object_pairs_hook=no_duplicate_keys)
    except ValueError as exc:
        raise InputError(f"not valid JSON: {exc}", source=source) from None
    except (RecursionError, MemoryError):
        raise InputError("not valid JSON: nested too deeply (or too large) to read",
                         source=source) from None
    if isinstance(data, dict) and "dtnus" in data:
        unknown = sorted(set(data) - {"dtnus"})
        if unknown:
            raise InputError("a DTNU collection holds only the key 'dtnus'", source=source,
                             field=unknown[0], value=unknown[0])
        if not isinstance(data["dtnus"], list):
            raise InputError("'dtnus' must be a list of DTNU objects", source=source,
                             field="dtnus", value=type(data["dtnus"]).__name__)
        return [dtnu_from_dict(item, source=source, index=i)
                for i, item in enumerate(data["dtnus"])]
    return [dtnu_from_dict(data, source=source)]
