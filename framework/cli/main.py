"""``maneuver``: solve, generate, plugins, stacks, bench, demo.

Every user error (bad file, bad option, unknown plugin) is printed as one line
``maneuver: error: ...`` with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from maneuver.budget import Budget
from maneuver.errors import ManeuverError
from maneuver.plugin_host import PluginHost, build_plugin_host
from maneuver.result import Result
from maneuver.specs import (
    SPEC_KINDS,
    BackendSpec,
    BenchmarkSpec,
    ComponentSpec,
    GuidanceSpec,
    ModelSpec,
    ProblemSpec,
    SolverSpec,
)
from maneuver.stack import Stack, named_stacks, resolve_stack


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _default_stack(paths: list[Path], host: PluginHost) -> str:
    """The default stack of the one problem that recognizes ``paths``."""
    claimed = [entry.spec for entry in host.registry.entries("problem")
               if entry.spec.recognizes(*paths)]
    if len(claimed) == 1:
        return claimed[0].name
    names = ", ".join(str(p) for p in paths)
    if not claimed:
        problems = ", ".join(host.registry.names("problem"))
        raise ManeuverError(f"{names}: not a file of any known problem ({problems}); "
                            "name a stack with --stack (see 'maneuver stacks')")
    raise ManeuverError(f"{names}: read by several problems "
                        f"({', '.join(s.name for s in claimed)}); choose one with --stack")


def _cmd_solve(args: argparse.Namespace, host: PluginHost) -> int:
    paths = [Path(p) for p in args.files]
    config = resolve_stack(args.stack or _default_stack(paths, host), host)
    stack = Stack(config, host)
    budget = Budget(time_limit=args.time_limit, node_limit=args.node_limit)
    if stack.problem.load_instances is not None:
        # files holding many instances: one result per instance, one JSON per line, in
        # file order, each printed as soon as it and those before it are done
        instances = stack.problem.load_instances(*paths)
        done: dict[int, Result] = {}
        printed = 0
        for index, result in stack.solve_many(instances, budget):
            done[index] = result
            while printed in done:
                ready = done.pop(printed)
                if args.json:
                    print(ready.to_json(), flush=True)
                else:
                    print(stack.problem.format_result(instances[printed], ready), flush=True)
                printed += 1
        return 0
    instance = stack.problem.load_instance(*paths)
    result = stack.solve(instance, budget)
    if args.json:
        print(result.to_json(indent=2 if args.pretty else None))
    else:
        print(stack.problem.format_result(instance, result))
    return 0


def _details(spec: ComponentSpec) -> str:
    """What a stack must know of a component beyond its name: the capabilities a
    backend offers, a model's architecture, what a solver needs, a model-guided
    component."""
    parts = []
    if isinstance(spec, BackendSpec) and spec.capabilities:
        parts.append(f"offers {', '.join(spec.capabilities)}")
    if isinstance(spec, SolverSpec) and spec.backend_capabilities:
        parts.append(f"needs a backend with {', '.join(spec.backend_capabilities)}"
                     + (f" (default {spec.default_backend})" if spec.default_backend else ""))
    if isinstance(spec, ModelSpec) and spec.architecture:
        parts.append(f"architecture {spec.architecture}")
    if isinstance(spec, GuidanceSpec) and spec.uses_model:
        accepted = ", ".join(spec.model_architectures) or "any architecture"
        parts.append(f"guided by a model ({accepted})")
    return f" [{'; '.join(parts)}]" if parts else ""


def _cmd_plugins(args: argparse.Namespace, host: PluginHost) -> int:
    registry = host.registry
    for kind, spec_class in SPEC_KINDS.items():
        entries = registry.entries(kind)
        if not entries:
            continue
        print(f"{spec_class.plural}:")
        for entry in entries:
            spec = entry.spec
            missing = spec.missing_modules()
            state = "ok" if not missing else (
                f"unavailable: needs {missing[0]}"
                + (f" (pip install 'maneuver[{spec.extra}]')" if spec.extra else ""))
            scope = f" [{', '.join(spec.applies_to)}]" if spec.applies_to else ""
            origin = entry.distribution or "?"
            print(f"  {spec.name:<28} {state:<12} from {entry.plugin} ({origin}){scope}"
                  + _details(spec)
                  + (f" - {spec.summary}" if spec.summary and args.verbose else ""))
    if host.errors:
        print("plugins that failed to load:")
        for error in host.errors:
            print(f"  {error}")
            if args.verbose:
                print("    " + error.traceback.replace("\n", "\n    "))
    return 0


def _cmd_stacks(args: argparse.Namespace, host: PluginHost) -> int:
    for name, (_problem, text) in sorted(named_stacks(host).items()):
        config = resolve_stack(name, host)
        print(f"{name:<28} solver={config.solver.name:<16} {config.description}")
        del text
    return 0


def _cmd_bench(args: argparse.Namespace, host: PluginHost) -> int:
    spec = host.registry.get(BenchmarkSpec, args.benchmark)
    return int(spec.run(args, host) or 0)


def _cmd_generate(args: argparse.Namespace, host: PluginHost) -> int:
    spec = host.registry.get(ProblemSpec, args.problem)
    if spec.generate is None:
        raise ManeuverError(f"problem {spec.name!r} has no generator")
    return int(spec.generate(args, host) or 0)


def _cmd_demo(args: argparse.Namespace, host: PluginHost) -> int:
    if args.problem is None:  # every problem's demo, in name order
        specs = [e.spec for e in host.registry.entries("problem") if e.spec.demo is not None]
        if not specs:
            raise ManeuverError("no registered problem has a demo")
        return max(int(spec.demo(args, host) or 0) for spec in specs)
    spec = host.registry.get(ProblemSpec, args.problem)
    if spec.demo is None:
        raise ManeuverError(f"problem {spec.name!r} has no demo")
    return int(spec.demo(args, host) or 0)


def build_parser(host: PluginHost) -> argparse.ArgumentParser:
    """The argument parser; problem and benchmark plugins add their own options."""
    parser = argparse.ArgumentParser(
        prog="maneuver",
        description="Mission and maneuver planning for autonomous ground vehicles.")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    solve = commands.add_parser("solve", help="solve an instance with a solver stack")
    solve.add_argument("files", nargs="+",
                       help="a mission file, or a graph file and an instance file")
    solve.add_argument("--stack", default=None,
                       help="a shipped stack name (see 'maneuver stacks') or a TOML file "
                            "(default: the default stack of the problem the files belong to)")
    solve.add_argument("--time-limit", type=_positive_float, default=None, metavar="SECONDS")
    solve.add_argument("--node-limit", type=_positive_int, default=None, metavar="N")
    solve.add_argument("--json", action="store_true", help="print the Result as JSON")
    solve.add_argument("--pretty", action="store_true", help="indent the JSON")
    solve.set_defaults(handler=_cmd_solve)

    generate = commands.add_parser("generate", help="generate graphs and instances")
    problems = generate.add_subparsers(dest="problem", required=True, metavar="PROBLEM")
    for entry in host.registry.entries("problem"):
        spec = entry.spec
        if spec.add_generate_arguments is not None:
            sub = problems.add_parser(spec.name, help=spec.summary)
            spec.add_generate_arguments(sub)
    generate.set_defaults(handler=_cmd_generate)

    plugins = commands.add_parser("plugins", help="list registered components")
    plugins.add_argument("-v", "--verbose", action="store_true")
    plugins.set_defaults(handler=_cmd_plugins)

    stacks = commands.add_parser("stacks", help="list the shipped solver stacks")
    stacks.set_defaults(handler=_cmd_stacks)

    bench = commands.add_parser("bench", help="run a benchmark")
    benchmarks = bench.add_subparsers(dest="benchmark", required=True, metavar="BENCHMARK")
    for entry in host.registry.entries("benchmark"):
        sub = benchmarks.add_parser(entry.spec.name, help=entry.spec.summary)
        entry.spec.add_arguments(sub)
    bench.set_defaults(handler=_cmd_bench)

    for entry in host.registry.entries("command"):
        spec = entry.spec
        sub = commands.add_parser(spec.name, help=spec.summary)
        spec.add_arguments(sub)
        sub.set_defaults(handler=lambda args, host, spec=spec: int(spec.run(args, host) or 0))

    demo = commands.add_parser("demo", help="solve a shipped example and print it")
    demo.add_argument("problem", nargs="?", default=None,
                      help="the problem whose example to solve (default: every problem "
                           "that ships a demo)")
    demo.set_defaults(handler=_cmd_demo)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``maneuver`` console script."""
    try:
        host = build_plugin_host()
        for error in host.errors:
            print(f"maneuver: warning: {error}", file=sys.stderr)
        parser = build_parser(host)
        args = parser.parse_args(argv)
        return args.handler(args, host)
    except ManeuverError as error:
        print(f"maneuver: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("maneuver: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`maneuver stacks | head`): not an error
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":
    sys.exit(main())
