"""The interval text format of Cimatti, Micheli and Roveri (AAAI-16) benchmarks.

One DTNU per file, whitespace separated, ``#`` starting a comment to the end of the
line, blank lines ignored::

    # N timepoints, M constraints
    4 3
    a0 c                      # name, then c (controllable) or u (uncontrollable)
    a1 c
    a2 c
    u3 u
    1 f a0 a1 1 6             # k, then f (free) and k disjuncts "src dst lb ub"
    2 f a1 u3 0 2 a2 u3 0 10  # u3 - a1 in [0, 2]  or  u3 - a2 in [0, 10]
    1 c a0 u3 5 20            # c: contingency link from src (activator) to dst

Each disjunct ``src dst lb ub`` reads ``dst - src in [lb, ub]`` (an edge from ``src``
to ``dst``, the STN convention).  The disjuncts of a contingency line must all join
the same activator to the same uncontrollable; they become the link's intervals,
sorted.  Bounds are integers, decimals, ``p/q`` or ``inf``/``-inf``.  The format has
no unary conjunct ``v in [x, y]``.  Errors give the line number.
"""

from __future__ import annotations

import io

from maneuver.errors import InputError
from maneuver.plugins.backends.temporal.time_values import Time, to_time
from maneuver.problems.dtnu.instance_checks import (
    check_conjunct,
    check_link_intervals,
    describe_dtnu,
    validate,
)
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

__all__ = ["loads_cimatti", "looks_like_cimatti_format"]


def _significant_lines(text: str) -> list[tuple[int, list[str]]]:
    """(line number, tokens) of every line that holds something once comments go."""
    lines = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        tokens = line.split("#", 1)[0].split()
        if tokens:
            lines.append((lineno, tokens))
    return lines


def _is_count(token: str) -> bool:
    """A non-negative integer of ASCII digits, short enough to be a count (``"²"`` is
    a digit to :meth:`str.isdigit` but no number; a 5000-digit count is no count)."""
    return token.isascii() and token.isdigit() and len(token) <= 9


def looks_like_cimatti_format(text: str) -> bool:
    """True when the first significant line is two non-negative integers ``N M`` (lines
    read lazily: a large file of another kind is not split whole)."""
    for line in io.StringIO(text):
        tokens = line.split("#", 1)[0].split()
        if tokens:
            return len(tokens) == 2 and all(t.isascii() and t.isdigit() for t in tokens)
    return False


class _Parser:
    def __init__(self, text: str, source: str | None, name: str) -> None:
        self.source = source
        self.name = name
        self.who = describe_dtnu(name=name)
        self.lines = _significant_lines(text)

    def where(self, lineno: int) -> str:
        return f"{self.source}, line {lineno}" if self.source else f"line {lineno}"

    def error(self, lineno: int, field: str, message: str, value: object = None) -> InputError:
        return InputError(f"{self.who}: {message}", source=self.where(lineno), field=field,
                          value=value)

    def time(self, token: str, lineno: int, field: str) -> Time:
        try:
            return to_time(token, bound=True)
        except ValueError as exc:
            raise self.error(lineno, field, str(exc), token) from None

    def parse(self) -> DTNU:
        if not self.lines:
            raise InputError("empty file: expected a header 'N M'", source=self.source)
        lineno, header = self.lines[0]
        if len(header) != 2 or not all(_is_count(t) for t in header):
            raise self.error(lineno, "header", "expected 'N M' (timepoints, constraints)",
                             " ".join(header))
        n_points, n_constraints = int(header[0]), int(header[1])
        expected = 1 + n_points + n_constraints
        if len(self.lines) != expected:
            last = self.lines[-1][0]
            raise self.error(last, "header", f"the header announces {n_points} timepoints and "
                             f"{n_constraints} constraints ({expected} lines), the file has "
                             f"{len(self.lines)} significant lines", " ".join(header))
        kinds: dict[str, str] = {}
        for lineno, tokens in self.lines[1:1 + n_points]:
            if len(tokens) != 2 or tokens[1] not in ("c", "u"):
                raise self.error(lineno, "timepoint", "expected 'name c' or 'name u'",
                                 " ".join(tokens))
            if tokens[0] in kinds:
                raise self.error(lineno, "timepoint", "timepoint declared twice", tokens[0])
            kinds[tokens[0]] = tokens[1]
        constraints: list[Constraint] = []
        links: list[ContingencyLink] = []
        for lineno, tokens in self.lines[1 + n_points:]:
            self.constraint_line(lineno, tokens, kinds, constraints, links)
        dtnu = DTNU(tuple(n for n, k in kinds.items() if k == "c"),
                    tuple(n for n, k in kinds.items() if k == "u"),
                    tuple(constraints), tuple(links), name=self.name)
        return validate(dtnu, self.source)

    def constraint_line(self, lineno: int, tokens: list[str], kinds: dict[str, str],
                        constraints: list[Constraint], links: list[ContingencyLink]) -> None:
        if len(tokens) < 2 or not _is_count(tokens[0]) or tokens[1] not in ("c", "f"):
            raise self.error(lineno, "constraint", "expected 'k c|f src dst lb ub ...'",
                             " ".join(tokens))
        count = int(tokens[0])
        if count < 1 or len(tokens) != 2 + 4 * count:
            raise self.error(lineno, "constraint", f"k = {count} needs k >= 1 and exactly "
                             f"{4 * count} tokens after the type, found {len(tokens) - 2}",
                             " ".join(tokens))
        quads = [tokens[2 + 4 * k: 6 + 4 * k] for k in range(count)]
        where = f"{self.who}: line {lineno}"
        if tokens[1] == "f":
            conjuncts = []
            for k, (src, dst, lower, upper) in enumerate(quads):
                field = f"disjunct[{k}]"
                conjunct = Conjunct(dst, src, self.time(lower, lineno, f"{field}.lb"),
                                    self.time(upper, lineno, f"{field}.ub"))
                check_conjunct(conjunct, kinds, source=self.where(lineno),
                               where=f"{where}: disjunct #{k}", field=field)
                conjuncts.append(conjunct)
            constraints.append(Constraint(tuple(conjuncts)))
            return
        pairs = {(src, dst) for src, dst, _, _ in quads}
        if len(pairs) != 1:
            raise self.error(lineno, "contingency link", "all disjuncts of a contingency link "
                             "must join the same activator and uncontrollable", sorted(pairs))
        activator, uncontrollable = pairs.pop()
        if kinds.get(activator) != "c":
            raise self.error(lineno, "contingency link.src", "the activator must be a "
                             "declared controllable timepoint", activator)
        if kinds.get(uncontrollable) != "u":
            raise self.error(lineno, "contingency link.dst", "the linked timepoint must be a "
                             "declared uncontrollable timepoint", uncontrollable)
        intervals = sorted((self.time(lower, lineno, f"disjunct[{k}].lb"),
                            self.time(upper, lineno, f"disjunct[{k}].ub"))
                           for k, (_, _, lower, upper) in enumerate(quads))
        check_link_intervals(intervals, source=self.where(lineno), where=where,
                             field="contingency link")
        links.append(ContingencyLink(activator, tuple(intervals), uncontrollable))


def loads_cimatti(text: str, *, source: str | None = None, name: str = "") -> DTNU:
    """The one DTNU of a Cimatti et al. interval text."""
    return _Parser(text, source, name).parse()
