"""The text format of the thesis' published DTNU benchmarks (§6.2.6, B1-B3).

Each DTNU is four lines of Python literals, DTNUs separated by blank lines::

    Set of controllables = [0, 1, 2]
    Set of uncontrollables = [3]
    Set of free constraints = [[[1, 0, Decimal('1'), Decimal('6')]], [[2, Decimal('7'), 9]]]
    Set of contingency links = {0: [3, [[Decimal('5'), Decimal('20')]]]}

``[i, j, lo, hi]`` is the conjunct ``t_i - t_j in [lo, hi]`` and ``[i, lo, hi]`` the
unary ``t_i in [lo, hi]``; a constraint is a list of conjuncts joined by OR; a link
``a: [u, [[lo1, hi1], ...]]`` means ``u - a`` falls in one of the intervals.

The text is parsed as data: :mod:`ast` builds a syntax tree and only lists, dicts,
numbers, strings, unary minus and ``Decimal(<literal>)`` calls are accepted; nothing is
ever evaluated.  Timepoint ``i`` becomes the name ``str(i)``; the n-th DTNU of
``10-20.txt`` is named ``10-20#n``.  A bare decimal literal is read from its text,
exactly (``0.1`` is 1/10, ``1e400`` is refused by the number limits, never rounded to
a float or to infinity); a key given twice in the links' dict is an error, and so is
nesting too deep for the parser.

:func:`dumps_thesis` writes DTNUs in this format, so that generated sets can be read
by the thesis' own code too: timepoints are numbered in their fixed order
(controllables, then uncontrollables) and every bound is ``Decimal('...')``.
"""

from __future__ import annotations

import ast
import io
import warnings
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

from maneuver.errors import InputError
from maneuver.plugins.backends.temporal.time_values import Time, to_time
from maneuver.problems.dtnu.instance_checks import describe_dtnu, validate
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

__all__ = ["HEADERS", "dumps_thesis", "loads_thesis", "looks_like_thesis_format"]

HEADERS = ("Set of controllables", "Set of uncontrollables", "Set of free constraints",
           "Set of contingency links")


class _TimeLiteral:
    """A bound read from ``Decimal('...')`` or a bare number, kept apart from the ints
    that name timepoints."""

    __slots__ = ("value",)

    def __init__(self, value: Time) -> None:
        self.value = value


def looks_like_thesis_format(text: str) -> bool:
    """True when the first non-blank line starts with ``Set of controllables`` (lines
    read lazily: a large file of another kind is not split whole)."""
    for line in io.StringIO(text):
        if line.strip():
            return line.lstrip().startswith(HEADERS[0])
    return False


def _literal(node: ast.AST, fail: Any, text: str = "") -> Any:
    """Plain data from a syntax tree of literals; ``fail(message)`` builds the error;
    ``text`` is the parsed source, from which float literals are read exactly."""
    if isinstance(node, ast.Constant) and not isinstance(node.value, bool) \
            and isinstance(node.value, int | float | str):
        if isinstance(node.value, float):
            written = ast.get_source_segment(text, node) if text else None
            return _TimeLiteral(_to_time(written if written else node.value, fail))
        return node.value
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
        inner = _literal(node.operand, fail, text)
        sign = -1 if isinstance(node.op, ast.USub) else 1
        if isinstance(inner, _TimeLiteral):
            return _TimeLiteral(sign * inner.value)
        if isinstance(inner, int):
            return sign * inner
        raise fail("unary minus applies only to numbers")
    if isinstance(node, ast.List | ast.Tuple):
        return [_literal(item, fail, text) for item in node.elts]
    if isinstance(node, ast.Dict):
        if any(key is None for key in node.keys):
            raise fail("'**' is not allowed")
        result: dict[Any, Any] = {}
        for key_node, value_node in zip(node.keys, node.values, strict=True):
            key = _literal(key_node, fail, text)
            try:
                duplicate = key in result
            except TypeError:
                raise fail("a dict key must be a number or a string") from None
            if duplicate:
                raise fail(f"duplicate key {_shown(key)!r} in a dict")
            result[key] = _literal(value_node, fail, text)
        return result
    if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
            and node.func.id == "Decimal" and len(node.args) == 1 and not node.keywords:
        arg = node.args[0]
        if isinstance(arg, ast.Constant) and isinstance(arg.value, str | int) \
                and not isinstance(arg.value, bool):
            return _TimeLiteral(_to_time(str(arg.value), fail))
        raise fail("Decimal(...) takes one string or integer literal")
    raise fail(f"not a literal: {ast.dump(node)[:60]}")


def _to_time(value: object, fail: Any) -> Time:
    try:
        return to_time(value, bound=True)
    except ValueError as exc:
        raise fail(str(exc)) from None


class _Block:
    """The four lines of one DTNU, with their line numbers for messages."""

    def __init__(self, source: str | None, index: int, name: str,
                 lines: list[tuple[int, str]]) -> None:
        self.source = source
        self.index = index
        self.name = name
        self.lines = lines
        self.who = describe_dtnu(index=index, name=name)

    def error(self, lineno: int, field: str, message: str, value: object = None) -> InputError:
        where = f"{self.source}, line {lineno}" if self.source else f"line {lineno}"
        return InputError(f"{self.who}: {message}", source=where, field=field, value=value)

    def value(self, position: int) -> tuple[int, Any]:
        lineno, line = self.lines[position]
        header, sep, expression = line.partition("=")
        field = HEADERS[position]
        if header.strip() != field or not sep:
            raise self.error(lineno, field, f"expected a line '{field} = ...'", line[:60])
        text = expression.strip()
        try:
            with warnings.catch_warnings():  # "1if", "'\\d'": refused, not warned
                warnings.simplefilter("error", SyntaxWarning)
                warnings.simplefilter("error", DeprecationWarning)
                tree = ast.parse(text, mode="eval")
            return lineno, _literal(tree.body, lambda m: self.error(lineno, field, m), text)
        except (SyntaxError, SyntaxWarning, DeprecationWarning) as exc:
            message = exc.msg if isinstance(exc, SyntaxError) else str(exc)
            raise self.error(lineno, field, f"not a Python literal: {message}") from None
        except (RecursionError, MemoryError):
            raise self.error(lineno, field, "nested too deeply (or too large) to read "
                             "(parentheses, brackets or signs)") from None

    def timepoints(self, position: int) -> list[str]:
        lineno, ids = self.value(position)
        field = HEADERS[position]
        if not isinstance(ids, list):
            raise self.error(lineno, field, "expected a list of timepoint numbers", ids)
        for k, item in enumerate(ids):
            if not isinstance(item, int):
                raise self.error(lineno, f"{field}[{k}]", "a timepoint is an integer",
                                 _shown(item))
        return [str(i) for i in ids]

    def conjunct(self, raw: Any, lineno: int, field: str) -> Conjunct:
        if not isinstance(raw, list) or len(raw) not in (3, 4):
            raise self.error(lineno, field, "a conjunct is [i, j, lo, hi] or [i, lo, hi]",
                             _shown(raw))
        *points, lower, upper = raw
        if not all(isinstance(p, int) for p in points):
            raise self.error(lineno, field, "timepoints of a conjunct are integers",
                             _shown(raw))
        if not (_is_bound(lower) and _is_bound(upper)):
            raise self.error(lineno, field, "bounds must be numbers or Decimal(...)",
                             _shown(raw))
        earlier = str(points[1]) if len(points) == 2 else None
        return Conjunct(str(points[0]), earlier, self.bound(lower, lineno, field, raw),
                        self.bound(upper, lineno, field, raw))

    def bound(self, value: Any, lineno: int, field: str, shown: Any) -> Time:
        """A bound read by :func:`_literal`, or an int one, within the number limits."""
        if isinstance(value, _TimeLiteral):
            return value.value
        try:
            return to_time(value, bound=True)
        except ValueError as exc:
            raise self.error(lineno, field, str(exc), _shown(shown)) from None

    def constraints(self) -> tuple[Constraint, ...]:
        lineno, raw = self.value(2)
        field = HEADERS[2]
        if not isinstance(raw, list):
            raise self.error(lineno, field, "expected a list of constraints", _shown(raw))
        built = []
        for i, constraint in enumerate(raw):
            if not isinstance(constraint, list):
                raise self.error(lineno, f"{field}[{i}]", "a constraint is a list of conjuncts",
                                 _shown(constraint))
            built.append(Constraint(tuple(self.conjunct(c, lineno, f"{field}[{i}][{k}]")
                                          for k, c in enumerate(constraint))))
        return tuple(built)

    def links(self) -> tuple[ContingencyLink, ...]:
        lineno, raw = self.value(3)
        field = HEADERS[3]
        if not isinstance(raw, dict):
            raise self.error(lineno, field, "expected a dict {activator: [u, intervals]}",
                             _shown(raw))
        built = []
        for activator, entry in raw.items():
            where = f"{field}[{activator!r}]"
            if not (isinstance(activator, int) and isinstance(entry, list) and len(entry) == 2
                    and isinstance(entry[0], int) and isinstance(entry[1], list)):
                raise self.error(lineno, where, "a link is a: [u, [[lo, hi], ...]]",
                                 _shown(entry))
            intervals = []
            for pair in entry[1]:
                if not (isinstance(pair, list) and len(pair) == 2
                        and all(_is_bound(b) for b in pair)):
                    raise self.error(lineno, where, "an interval is [lo, hi] of numbers",
                                     _shown(pair))
                intervals.append((self.bound(pair[0], lineno, where, pair),
                                  self.bound(pair[1], lineno, where, pair)))
            built.append(ContingencyLink(str(activator), tuple(intervals), str(entry[0])))
        return tuple(built)

    def dtnu(self) -> DTNU:
        if len(self.lines) != len(HEADERS):
            raise self.error(self.lines[0][0], "", f"a DTNU is {len(HEADERS)} lines, "
                             f"found {len(self.lines)}")
        dtnu = DTNU(tuple(self.timepoints(0)), tuple(self.timepoints(1)), self.constraints(),
                    self.links(), name=self.name)
        first = self.lines[0][0]
        where = f"{self.source}, lines {first}-{first + 3}" if self.source \
            else f"lines {first}-{first + 3}"
        return validate(dtnu, where, index=self.index)


def _is_bound(value: Any) -> bool:
    """A bound is ``Decimal(...)``, a float or an int (the README writes ``[1, 0, 1, 6]``)."""
    return isinstance(value, _TimeLiteral) or (isinstance(value, int)
                                               and not isinstance(value, bool))


def _shown(value: Any) -> Any:
    """Undo :class:`_TimeLiteral` wrapping so that error values read naturally."""
    if isinstance(value, _TimeLiteral):
        return str(value.value)
    if isinstance(value, list):
        return [_shown(v) for v in value]
    if isinstance(value, dict):
        return {k: _shown(v) for k, v in value.items()}
    return value


def loads_thesis(text: str, *, source: str | None = None, stem: str = "dtnu") -> list[DTNU]:
    """Every DTNU of a thesis benchmark text; ``stem`` names them ``stem#0``, ``stem#1``."""
    blocks: list[list[tuple[int, str]]] = []
    current: list[tuple[int, str]] = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        if line.strip():
            current.append((lineno, line))
        elif current:
            blocks.append(current)
            current = []
    if current:
        blocks.append(current)
    if not blocks:
        raise InputError("no DTNU in the file", source=source)
    return [_Block(source, i, f"{stem}#{i}", lines).dtnu() for i, lines in enumerate(blocks)]


def _decimal(value: Time) -> str:
    """``Decimal('...')`` of an exact bound: integers, finite decimals, ``Infinity``;
    a fraction without a finite decimal expansion (``1/3``) raises ``ValueError``."""
    if not isinstance(value, Fraction):
        return "Decimal('Infinity')" if value > 0 else "Decimal('-Infinity')"
    if value.denominator == 1:
        return f"Decimal('{value.numerator}')"
    denominator, twos, fives = value.denominator, 0, 0
    while denominator % 2 == 0:
        denominator, twos = denominator // 2, twos + 1
    while denominator % 5 == 0:
        denominator, fives = denominator // 5, fives + 1
    if denominator != 1:
        raise ValueError(f"the thesis format writes decimals; {value} has no finite "
                         f"decimal expansion")
    places = max(twos, fives)
    scaled = value * 10 ** places
    sign = "-" if scaled < 0 else ""
    digits = str(abs(scaled.numerator)).rjust(places + 1, "0")
    return f"Decimal('{sign}{digits[:-places]}.{digits[-places:]}')"


def _thesis_block(dtnu: DTNU) -> str:
    """The four lines of one DTNU (thesis §6.2.6 layout)."""
    number = dtnu.index
    activators = [link.activator for link in dtnu.links]
    if len(set(activators)) != len(activators):
        raise ValueError(f"{dtnu.name or 'a DTNU'}: the thesis format keys links by their "
                         "activator, and two links share one")

    def conjunct(c: Conjunct) -> str:
        points = [number[c.later]] + ([] if c.earlier is None else [number[c.earlier]])
        return "[" + ", ".join([*map(str, points), _decimal(c.lower), _decimal(c.upper)]) + "]"

    constraints = ", ".join("[" + ", ".join(conjunct(c) for c in constraint.conjuncts) + "]"
                            for constraint in dtnu.constraints)
    links = ", ".join(
        f"{number[link.activator]}: [{number[link.uncontrollable]}, ["
        + ", ".join(f"[{_decimal(x)}, {_decimal(y)}]" for x, y in link.intervals) + "]]"
        for link in dtnu.links)
    controllables = [number[a] for a in dtnu.controllables]
    uncontrollables = [number[u] for u in dtnu.uncontrollables]
    return (f"{HEADERS[0]} = {controllables}\n{HEADERS[1]} = {uncontrollables}\n"
            f"{HEADERS[2]} = [{constraints}]\n{HEADERS[3]} = {{{links}}}\n")


def dumps_thesis(dtnus: DTNU | Sequence[DTNU]) -> str:
    """The thesis' text of ``dtnus``, blank lines between DTNUs.

    :func:`loads_thesis` reads it back as the same DTNUs up to the names (timepoint
    ``i`` is named ``str(i)``; names and labels are not part of the format).
    Raises ``ValueError`` for what the format cannot hold: two links with one
    activator, a bound without a finite decimal expansion."""
    items = [dtnus] if isinstance(dtnus, DTNU) else list(dtnus)
    return "\n".join(_thesis_block(d) for d in items)
