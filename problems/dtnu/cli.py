"""Command-line pieces of the DTNU problem: loading, printing, ``maneuver perroquet``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from maneuver.batch import add_seeded_output_arguments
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


def add_generate_arguments(parser: argparse.ArgumentParser) -> None:
    """``maneuver generate dtnu``: random DTNUs of the thesis' generator (§6.2.5)."""
    parser.add_argument("--count", type=int, default=10, help="DTNUs in the file")
    parser.add_argument("--controllables", default="10-20", metavar="LOW-HIGH",
                        help="controllable timepoints per DTNU, drawn uniformly "
                             "(thesis: 10-20; B1 10-20, B2 20-25, B3 25-30)")
    parser.add_argument("--uncontrollables", default="1-3", metavar="LOW-HIGH",
                        help="uncontrollable timepoints per DTNU (thesis: 1-3)")
    parser.add_argument("--disjuncts", default="1-5", metavar="LOW-HIGH",
                        help="disjuncts per constraint (thesis: at most 5; its published "
                             "files hold 2-3)")
    add_seeded_output_arguments(
        parser, made="file", output_help="the JSON file of the DTNUs (read by 'maneuver solve')")


def generate(args: argparse.Namespace, host: Any = None) -> int:
    """Run ``maneuver generate dtnu``: every option checked before anything is drawn."""
    from maneuver.batch import integer_range
    from maneuver.outputs import prepare_output_file
    from maneuver.problems.dtnu.formats.io import write_dtnus
    from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnus

    if isinstance(args.count, bool) or args.count < 1:
        raise InputError("must be at least 1", field="--count", value=args.count)
    if args.seed < 0:
        raise InputError("expected a seed >= 0", field="--seed", value=args.seed)
    config = GeneratorConfig(
        controllables=integer_range(args.controllables, "--controllables", example="10-20"),
        uncontrollables=integer_range(args.uncontrollables, "--uncontrollables", low=0,
                                      example="1-3"),
        disjuncts=integer_range(args.disjuncts, "--disjuncts", example="2-3"))
    path = prepare_output_file(args.output, field="--output")
    dtnus = generate_dtnus(args.count, seed=args.seed, config=config)
    write_dtnus(dtnus, path)
    sizes = [len(d.controllables) for d in dtnus]
    print(f"wrote {path}: {len(dtnus)} DTNUs, {min(sizes)}-{max(sizes)} controllables")
    return 0


def demo(args: argparse.Namespace, host: Any) -> int:
    """Solve the shipped example of Cimatti et al. (thesis Figure 6.2) with the default
    stack and print the strategy found (Listing 6.1 layout)."""
    from maneuver.problems.dtnu.formats.io import EXAMPLES, read_dtnu
    from maneuver.stack import load_stack

    path = EXAMPLES / "cimatti-figure-6-2.json"
    dtnu = read_dtnu(path)
    result = load_stack("dtnu", host=host).solve(dtnu)
    print(f"DTNU: {path.name}: {len(dtnu.controllables)} controllable and "
          f"{len(dtnu.uncontrollables)} uncontrollable timepoints, "
          f"{len(dtnu.constraints)} constraints")
    print(format_result(dtnu, result))
    return 0
