"""Command-line pieces of the DTNU problem: loading, printing, ``maneuver perroquet``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from maneuver.budget import Budget, check_time_limit
from maneuver.errors import InputError
from maneuver.problems.dtnu.formats.cimatti_format import looks_like_cimatti_format
from maneuver.problems.dtnu.formats.io import read_dtnus
from maneuver.problems.dtnu.formats.thesis_format import looks_like_thesis_format
from maneuver.problems.dtnu.model import DTNU
from maneuver.result import Result


def recognizes(*paths: Path) -> bool:
    """Whether every file looks like a DTNU file: JSON holding ``dtnus`` or
    ``controllables``, the thesis format, or the Cimatti et al. format (read as text,
    never raising; the loader then reports what is wrong inside)."""
    if not paths:
        return False
    for path in paths:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            return False
        if looks_like_thesis_format(text) or looks_like_cimatti_format(text):
            continue
        try:
            data = json.loads(text)
        except (ValueError, RecursionError, MemoryError):
            return False
        if not (isinstance(data, dict) and ("dtnus" in data or "controllables" in data)):
            return False
    return True


def load_instances(*paths: Path) -> list[DTNU]:
    """Every DTNU of every file (JSON, the thesis format or the Cimatti format)."""
    dtnus: list[DTNU] = []
    for path in paths:
        dtnus.extend(read_dtnus(path))
    return dtnus


def load_instance(*paths: Path) -> DTNU:
    """Exactly one DTNU (the Python API's single-instance path)."""
    dtnus = load_instances(*paths)
    if len(dtnus) != 1:
        raise InputError(f"expected one DTNU, found {len(dtnus)}",
                         source=", ".join(map(str, paths)))
    return dtnus[0]


def format_result(dtnu: DTNU, result: Result) -> str:
    """Status, the strategy in the text form of Listing 6.1 (or, without one, what
    the verdict proves), and the counters."""
    lines = [f"{dtnu.name or 'DTNU'}: {result.status!s}"]
    if result.message:
        lines.append(f"  {result.message}")
    proof = result.stats.get("proof")
    if proof and result.solution is None:
        lines.append(f"  {proof}")
    if result.solution is not None:
        lines.append(result.solution["text"])
    seconds = result.stats.get("total_seconds")
    nodes = result.stats.get("nodes")
    lines.append(f"  nodes {nodes}, {seconds:.3f} s" if isinstance(seconds, float)
                 else f"  nodes {nodes}")
    return "\n".join(lines)


def add_perroquet_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver perroquet`` (thesis §1.1.3, Eq. 1.1-1.3)."""
    parser.add_argument("--pairs", type=int, default=3,
                        help="AUGV / partner movement pairs, 1..1000 (default: 3)")
    parser.add_argument("--delta", default="10", help="duration of one movement")
    parser.add_argument("--delta1", default="25", help="start of the exposure window")
    parser.add_argument("--delta2", default="65", help="end of the exposure window")
    parser.add_argument("--dmax", default="40", help="latest partner start after the AUGV")
    parser.add_argument("--hmax", default="40", help="latest AUGV start after the partner")
    parser.add_argument("--stack", default="dtnu/ts",
                        help="a shipped stack name (see 'maneuver stacks') or a TOML file")
    parser.add_argument("--time-limit", type=float, default=60.0,
                        help="seconds, finite and > 0 (default: 60)")
    parser.add_argument("--json", action="store_true", help="the Result JSON on one line")


def run_perroquet(args: argparse.Namespace, host: Any) -> int:
    """Build the perroquet DTNU, solve it, print the strategy."""
    from maneuver.problems.dtnu.scenarios.perroquet import perroquet
    from maneuver.stack import load_stack

    check_time_limit(args.time_limit, source=None, field="--time-limit")
    try:
        dtnu = perroquet(args.pairs, args.delta, args.delta1, args.delta2, args.dmax,
                         args.hmax)
    except ValueError as exc:
        raise InputError(str(exc), field="perroquet") from None
    stack = load_stack(args.stack, host=host)
    result = stack.solve(dtnu, Budget(time_limit=args.time_limit))
    print(result.to_json() if args.json else format_result(dtnu, result))
    return 0
