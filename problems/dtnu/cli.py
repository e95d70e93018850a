"""Command-line pieces of the DTNU problem: loading, printing, ``maneuver perroquet``."""

from __future__ import annotations

import argparse
import json
import os
import sys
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
        if '"dtnus"' not in text and '"controllables"' not in text:
            return False  # no key a DTNU file needs: a large graph is not parsed here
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


#: The parameters of ``maneuver perroquet`` a user may set, and their flags.
_PERROQUET_FLAGS = {"delta": "--delta", "delta1": "--delta1", "delta2": "--delta2",
                    "dmax": "--dmax", "hmax": "--hmax"}


def add_perroquet_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``maneuver perroquet`` (thesis §1.1.3, Eq. 1.1-1.3; §6.3)."""
    parser.add_argument("--pairs", type=int, default=3,
                        help="AUGV / partner movement pairs, 1..1000 (--reactive: 2..1000; "
                             "default: 3)")
    parser.add_argument("--delta", default=None, help="duration of one movement (default 10)")
    parser.add_argument("--delta1", default=None,
                        help="start of the exposure window (default 25)")
    parser.add_argument("--delta2", default=None, help="end of the exposure window (default 65)")
    parser.add_argument("--dmax", default=None,
                        help="latest partner start after the AUGV (default 40)")
    parser.add_argument("--hmax", default=None,
                        help="latest AUGV start after the partner (default 40)")
    parser.add_argument("--reactive", action="store_true",
                        help="the variant whose partner starts 10-20 or 40-50 after the "
                             "AUGV: no fixed schedule works, a reactive strategy does "
                             "(fixes --delta ... --hmax to the §6.3 values)")
    parser.add_argument("--stack", default="dtnu/ts",
                        help="a shipped stack name (see 'maneuver stacks') or a TOML file")
    parser.add_argument("--time-limit", type=float, default=60.0,
                        help="seconds, finite and > 0 (default: 60)")
    parser.add_argument("--json", action="store_true", help="the Result JSON on one line")


def _perroquet_dtnu(args: argparse.Namespace) -> DTNU:
    """The maneuver the options describe (thesis values where an option is not given)."""
    from maneuver.problems.dtnu.scenarios.perroquet import (
        THESIS_PARAMETERS,
        perroquet,
        reactive_perroquet,
    )

    given = [flag for key, flag in _PERROQUET_FLAGS.items() if getattr(args, key) is not None]
    try:
        if args.reactive:
            if given:
                raise InputError("--reactive fixes the durations and the window (see "
                                 "docs/problems/dtnu.md, 'Dynamic-only DTNUs')", field=given[0],
                                 value=getattr(args, given[0].lstrip("-")))
            return reactive_perroquet(args.pairs)
        values = {key: THESIS_PARAMETERS[key] if getattr(args, key) is None
                  else getattr(args, key) for key in _PERROQUET_FLAGS}
        return perroquet(args.pairs, **values)
    except ValueError as exc:
        raise InputError(str(exc), field="perroquet") from None


def run_perroquet(args: argparse.Namespace, host: Any) -> int:
    """Build the perroquet DTNU, solve it, print the strategy."""
    from maneuver.stack import load_stack

    check_time_limit(args.time_limit, source=None, field="--time-limit")
    dtnu = _perroquet_dtnu(args)
    stack = load_stack(args.stack, host=host)
    result = stack.solve(dtnu, Budget(time_limit=args.time_limit))
    print(result.to_json() if args.json else format_result(dtnu, result))
    return 0


def add_generate_arguments(parser: argparse.ArgumentParser) -> None:
    """``maneuver generate dtnu``: random DTNUs of the thesis' generator (§6.2.5), of
    the sizes of B1-B3 (§6.2.6) or larger, optionally only those proven not strongly
    controllable (§2.6) and labelled by a stack."""
    from maneuver.problems.dtnu.generators import SIZE_PRESETS

    parser.add_argument("--count", type=int, default=10,
                        help="DTNUs written (with --not-strong: DTNUs kept)")
    parser.add_argument("--size", choices=list(SIZE_PRESETS), default=None,
                        help="sizes of the thesis' benchmarks B1 (10-20 controllables), B2 "
                             "(20-25), B3 (25-30), with 1-3 uncontrollables, 2-3 disjuncts, "
                             "1-5 link intervals; XL (30-40) and XXL (40-50) beyond the "
                             "thesis; the options below override a size's value")
    parser.add_argument("--controllables", default=None, metavar="LOW-HIGH",
                        help="controllable timepoints per DTNU, drawn uniformly "
                             "(default 10-20, the thesis'; B1 10-20, B2 20-25, B3 25-30)")
    parser.add_argument("--uncontrollables", default=None, metavar="LOW-HIGH",
                        help="uncontrollable timepoints per DTNU (default 1-3, the thesis')")
    parser.add_argument("--disjuncts", default=None, metavar="LOW-HIGH",
                        help="disjuncts per constraint (default 1-5: the thesis' 'at most "
                             "5'; its published files, and --size, hold 2-3)")
    parser.add_argument("--not-strong", action="store_true",
                        help="keep only DTNUs that the exact strong-controllability check "
                             "proves not strongly controllable (no fixed schedule works); "
                             "draws go on until --count are kept")
    parser.add_argument("--max-draws", type=int, default=None,
                        help="with --not-strong: most DTNUs drawn (default 200 x --count)")
    parser.add_argument("--strong-time-limit", type=float, default=60.0,
                        help="with --not-strong: seconds of the check per DTNU; a DTNU "
                             "left undecided is dropped and counted (default: 60)")
    parser.add_argument("--label", type=float, default=None, metavar="SECONDS",
                        help="solve each DTNU with --stack for up to SECONDS and write "
                             "labels.csv and labels.json in the --output folder; a rerun "
                             "labels only the DTNUs not labelled yet")
    parser.add_argument("--stack", default="dtnu/ts",
                        help="the stack of --label, whose DTN backend also runs the "
                             "--not-strong check (default: dtnu/ts)")
    parser.add_argument("--seed", type=int, default=0,
                        help="random seed: the same seed gives the same DTNUs")
    # text, not a Path: a trailing separator (DIR/) is what asks for a folder
    parser.add_argument("-o", "--output", required=True,
                        help="FILE.json (maneuver JSON, read by 'maneuver solve'), FILE.txt "
                             "(the thesis' benchmark text), or a folder (DIR/, or any path "
                             "with --label): dtnus.json, dtnus.txt and generation.json in it")


def _generator_config(args: argparse.Namespace) -> Any:
    """The §6.2.5 generator's parameters: ``--size``, then the explicit ranges."""
    from dataclasses import replace

    from maneuver.batch import integer_range
    from maneuver.problems.dtnu.generators import SIZE_PRESETS, GeneratorConfig

    config = SIZE_PRESETS[args.size] if args.size else GeneratorConfig()
    changes = {}
    if args.controllables is not None:
        changes["controllables"] = integer_range(args.controllables, "--controllables",
                                                 example="10-20")
    if args.uncontrollables is not None:
        changes["uncontrollables"] = integer_range(args.uncontrollables, "--uncontrollables",
                                                   low=0, example="1-3")
    if args.disjuncts is not None:
        changes["disjuncts"] = integer_range(args.disjuncts, "--disjuncts", example="2-3")
    try:
        return replace(config, **changes)
    except ValueError as exc:
        raise InputError(str(exc), field="--uncontrollables",
                         value=args.uncontrollables) from None


def _check_generate(args: argparse.Namespace) -> None:
    """Every number option, before anything is drawn or written."""
    if isinstance(args.count, bool) or args.count < 1:
        raise InputError("must be at least 1", field="--count", value=args.count)
    if args.seed < 0:
        raise InputError("expected a seed >= 0", field="--seed", value=args.seed)
    if args.max_draws is not None and args.max_draws < 1:
        raise InputError("must be at least 1", field="--max-draws", value=args.max_draws)
    check_time_limit(args.strong_time_limit, source=None, field="--strong-time-limit")
    if args.label is not None:
        check_time_limit(args.label, source=None, field="--label")
    if not args.not_strong and args.max_draws is not None:
        raise InputError("only draws with --not-strong", field="--max-draws",
                         value=args.max_draws)


def _is_folder(args: argparse.Namespace) -> bool:
    """``-o`` names a folder: it ends with a separator, is one, or ``--label`` is given."""
    text = str(args.output)
    folder = text.endswith(("/", os.sep)) or Path(text).is_dir()
    if args.label is not None and not folder and Path(text).suffix in (".json", ".txt"):
        raise InputError("--label writes a folder (DTNU files, labels.csv, labels.json): "
                         "give -o DIR/", field="--output", value=text)
    return folder or args.label is not None


def _options(args: argparse.Namespace, config: Any) -> dict[str, Any]:
    """What made a folder's DTNUs (its ``generation.json``): a rerun must match it."""
    options: dict[str, Any] = {
        "count": args.count, "seed": args.seed, "size": args.size,
        "controllables": list(config.controllables),
        "uncontrollables": list(config.uncontrollables),
        "disjuncts": list(config.disjuncts), "link_intervals": list(config.link_intervals),
        "not_strong": args.not_strong}
    if args.not_strong:
        options.update(max_draws=args.max_draws or 200 * args.count,
                       strong_time_limit=args.strong_time_limit, check_stack=args.stack)
    return options


def _draw(args: argparse.Namespace, config: Any, host: Any) -> tuple[list[DTNU], Any]:
    """The DTNUs asked for, and the counts of the draws with ``--not-strong``."""
    from maneuver.problems.dtnu.generators import generate_dtnus

    if not args.not_strong:
        return generate_dtnus(args.count, seed=args.seed, config=config), None
    from maneuver.problems.dtnu.dynamic_only import draw_not_strong, leaf_solver_of
    from maneuver.progress import Progress
    from maneuver.stack import load_stack

    solver = leaf_solver_of(load_stack(args.stack, host=host))
    with Progress(args.count, "drawing DTNUs proven not strongly controllable") as progress:
        return draw_not_strong(args.count, args.seed, config, solver,
                               strong_time_limit=args.strong_time_limit,
                               max_draws=args.max_draws or 200 * args.count,
                               name_prefix=args.size or "random", progress=progress)


def generate(args: argparse.Namespace, host: Any = None) -> int:
    """Run ``maneuver generate dtnu``: every option checked before anything is drawn."""
    from maneuver.outputs import prepare_output_file
    from maneuver.problems.dtnu.formats.io import write_dtnus

    _check_generate(args)
    config = _generator_config(args)
    if _is_folder(args):
        return _generate_folder(args, config, host)
    path = prepare_output_file(args.output, field="--output")
    dtnus, counts = _draw(args, config, host)
    write_dtnus(dtnus, path, format="thesis" if path.suffix == ".txt" else "json")
    sizes = [len(d.controllables) for d in dtnus]
    print(f"wrote {path}: {len(dtnus)} DTNUs, {min(sizes)}-{max(sizes)} controllables")
    if counts is not None:
        print(counts.line())
    return 0


def _generate_folder(args: argparse.Namespace, config: Any, host: Any) -> int:
    """DTNUs in both formats and ``generation.json`` in a folder, then the labels; a
    folder made with the same options is reused (its DTNUs read, not drawn again)."""
    from maneuver.outputs import prepare_output_folder
    from maneuver.problems.dtnu import dynamic_only as sets
    from maneuver.problems.dtnu.formats.io import write_dtnus

    folder = prepare_output_folder(args.output, field="--output")
    options = _options(args, config)
    stack = None
    if args.label is not None:
        from maneuver.stack import load_stack

        stack = load_stack(args.stack, host=host)
    made = sets.read_manifest(folder, options)
    if made is not None:
        dtnus = read_dtnus(folder / sets.DTNUS_JSON)
        print(f"{folder}: {len(dtnus)} DTNUs made with the same options, read again")
    else:
        dtnus, counts = _draw(args, config, host)
        write_dtnus(dtnus, folder / sets.DTNUS_JSON)
        write_dtnus(dtnus, folder / sets.DTNUS_TEXT, format="thesis")
        sets.write_manifest(folder, options, counts)
        sizes = [len(d.controllables) for d in dtnus]
        print(f"wrote {folder / sets.DTNUS_JSON} and {sets.DTNUS_TEXT}: {len(dtnus)} DTNUs, "
              f"{min(sizes)}-{max(sizes)} controllables")
        if counts is not None:
            print(counts.line())
    if stack is not None:
        _label(args, stack, dtnus, folder)
    return 0


def _label(args: argparse.Namespace, stack: Any, dtnus: list[DTNU], folder: Path) -> None:
    """Label every DTNU not labelled yet; ``labels.json`` is written even when Ctrl-C
    stops the run (then re-raised: exit code 130)."""
    from maneuver.batch import read_rows
    from maneuver.problems.dtnu import dynamic_only as sets

    def summary() -> dict[str, Any]:
        rows = read_rows(folder / sets.LABELS_CSV, sets.LABEL_FIELDS)
        data = sets.label_summary(rows, args.stack, args.label, len(dtnus))
        (folder / sets.LABELS_JSON).write_text(json.dumps(data, indent=1) + "\n",
                                               encoding="utf-8")
        return data

    try:
        sets.label(stack, args.stack, dtnus, args.label, folder)
    except KeyboardInterrupt:
        data = summary()
        print(f"stopped: {data['labelled']} of {len(dtnus)} DTNUs labelled in "
              f"{folder / sets.LABELS_CSV}; the same command labels the rest", file=sys.stderr)
        raise
    data = summary()
    counts = ", ".join(f"{n} {s}" for s, n in sorted(data["status"].items()))
    print(f"wrote {folder / sets.LABELS_CSV} and {sets.LABELS_JSON}: {data['labelled']} "
          f"DTNUs labelled by {args.stack} at {args.label:g} s ({counts})")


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
