"""An R-TDC strategy as text, in the form of thesis Listing 6.1 (§6.3).

Each node prints ``Schedule [..] at current time t = s,`` when it executes
controllables, then ``Wait w units at current time t = s with reactive strategy:
{..},``; each child follows one level deeper under ``If these points occurred:
[..]``.  A leaf prints one ``Schedule x at given time: [t, t]`` line per
controllable it fixes, then ``Problem solved``.  Timepoints are printed by name, or
by their index in the DTNU (controllables then uncontrollables, as in the listing)
when a DTNU is given.
"""

from __future__ import annotations

from collections.abc import Sequence
from decimal import Decimal
from fractions import Fraction

from maneuver.plugins.backends.temporal.time_values import Time, time_to_json, to_time
from maneuver.problems.dtnu.model import DTNU
from maneuver.problems.dtnu.strategies.tree import StrategyNode

INDENT = " "


def format_instant(value: Time) -> str:
    """``15.00`` as in the listing when two decimals are exact, else ``p/q``."""
    if isinstance(value, Fraction) and (value * 100).denominator == 1:
        return f"{Decimal(value.numerator) / Decimal(value.denominator):.2f}"
    return str(time_to_json(value))


def format_amount(value: Time) -> str:
    """``10`` for whole amounts, ``2.5`` for exact decimals, ``p/q`` otherwise."""
    if isinstance(value, Fraction) and value.denominator != 1:
        denominator = value.denominator
        while denominator % 2 == 0:
            denominator //= 2
        while denominator % 5 == 0:
            denominator //= 5
        if denominator == 1:
            return str(Decimal(value.numerator) / Decimal(value.denominator))
    return str(time_to_json(value))


def render_strategy(strategy: StrategyNode, dtnu: DTNU | None = None) -> str:
    """The whole tree as indented text in the form of thesis Listing 6.1 (no trailing
    newline).  A sub-strategy shared by several outcomes is written once, under a
    label ``N<k>:``, and referred to as ``Continue as N<k>`` afterwards."""
    index = dtnu.index if dtnu is not None else None

    def names(points: Sequence[str]) -> str:
        ordered = sorted(points, key=lambda p: (index.get(p, len(index)), p)) \
            if index is not None else sorted(points)
        shown = [str(index[p]) if index is not None and p in index else p for p in ordered]
        return "[" + ", ".join(shown) + "]"

    def one(point: str) -> str:
        return str(index[point]) if index is not None and point in index else point

    lines: list[str] = []
    parents: dict[int, int] = {}
    for node in strategy.distinct_nodes():
        for child in node.children.values():
            parents[id(child)] = parents.get(id(child), 0) + 1
    labels: dict[int, str] = {}

    def visit(node: StrategyNode, depth: int) -> None:
        pad = INDENT * depth
        start = to_time(node.start)
        if id(node) in labels:  # a shared sub-strategy is written once
            lines.append(f"{pad}Continue as {labels[id(node)]},")
            return
        if parents.get(id(node), 0) > 1 and not node.is_leaf:
            labels[id(node)] = f"N{len(labels) + 1}"
            lines.append(f"{pad}{labels[id(node)]}:")
        if node.schedule:
            lines.append(f"{pad}Schedule {names(node.schedule)} at current time "
                         f"t = {format_instant(start)},")
        if node.is_leaf:
            for point, moment in sorted((node.leaf_schedule or {}).items(),
                                        key=lambda item: (item[1], item[0])):
                shown = format_amount(to_time(moment))
                lines.append(f"{pad}Schedule {one(point)} at given time: [{shown}, {shown}]")
            lines.append(f"{pad}Problem solved")
            return
        reactive = ", ".join(f"{one(u)}: {names(answer)}"
                             for u, answer in sorted(node.reactions.items()))
        lines.append(f"{pad}Wait {format_amount(to_time(node.end) - start)} units at current "
                     f"time t = {format_instant(start)} with reactive strategy: {{{reactive}}},")
        for key, child in sorted(node.children.items(),
                                 key=lambda item: (len(item[0]), names(item[0]))):
            lines.append(f"{pad}{INDENT}If these points occurred: {names(key)}")
            visit(child, depth + 2)

    visit(strategy, 0)
    return "\n".join(lines)
