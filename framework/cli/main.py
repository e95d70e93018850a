"""``maneuver``: solve, generate, plugins, stacks, bench, train, demo.

Every user error (bad file, bad option, unknown plugin) is printed as one line
``maneuver: error: ...`` with exit code 2, never as a traceback.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, NoReturn

from maneuver.budget import Budget, check_time_limit
from maneuver.cli import examples as examples_cli
from maneuver.cli.problem_options import problem_options, write_outputs
from maneuver.errors import BudgetError, ManeuverError, PluginError
from maneuver.examples import find_example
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
    TrainerSpec,
)
from maneuver.stack import Stack, named_stacks, resolve_stack, stack_aliases


class _HelpFormatter(argparse.HelpFormatter):
    """Every option's help line ends with its default, unless the line already
    states it: a flag's is ``off`` (``on`` for a flag that turns a thing off), an
    option with nothing by default says ``none``."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        if action.help is argparse.SUPPRESS:
            return action.help
        if not action.option_strings and action.nargs not in ("?", "*"):
            return text  # a required positional argument has no default
        if isinstance(action, argparse._HelpAction | argparse._VersionAction) \
                or "default" in text.lower() or action.default is argparse.SUPPRESS:
            return text
        default = _default_words(action)
        return f"{text} (default: {default})" if text else f"(default: {default})"


def _default_words(action: argparse.Action) -> str:
    """How an option's default reads in its help line."""
    if isinstance(action, argparse._StoreTrueAction):
        return "off"
    if isinstance(action, argparse._StoreFalseAction):
        return "on"
    if action.default is None or action.default == []:
        return "none"
    return "%(default)s"


class ManeuverArgumentParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line ``maneuver: error: ...``
    (exit code 2), like every other user error, and whose help shows defaults;
    subcommand parsers (plugins' included) are of this class too."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)
        self._deferred: list[Callable[[argparse.ArgumentParser], None]] = []

    def defer(self, add_arguments: Callable[[argparse.ArgumentParser], None]) -> None:
        """Add this (sub)command's options only when it is parsed or its help shown.

        A plugin's option definitions may live beside its solvers; deferring them keeps
        ``maneuver --help`` and the other commands from importing every plugin's
        modules (the subcommand a user picks is the only one populated).
        """
        self._deferred.append(add_arguments)

    def populate(self) -> None:
        """Run the deferred option definitions (idempotent)."""
        while self._deferred:
            self._deferred.pop(0)(self)

    def parse_known_args(self, *args: Any, **kwargs: Any) -> Any:
        self.populate()
        return super().parse_known_args(*args, **kwargs)

    def format_help(self) -> str:
        self.populate()
        return super().format_help()

    def format_usage(self) -> str:
        self.populate()
        return super().format_usage()

    def add_argument(self, *args: Any, **kwargs: Any) -> argparse.Action:
        action = super().add_argument(*args, **kwargs)
        # an option without a help text still shows its default
        if action.help is None and action.option_strings \
                and action.default is not argparse.SUPPRESS:
            action.help = f"(default: {_default_words(action)})"
        return action

    def error(self, message: str) -> NoReturn:
        command = self.prog.removeprefix("maneuver").strip()
        where = f"{command}: " if command else ""
        text = " ".join(message.split())
        self.exit(2, f"maneuver: error: {where}{text} (see '{self.prog} --help')\n")


def version() -> str:
    """The installed distribution's version, else the package's."""
    try:
        return importlib.metadata.version("maneuver")
    except importlib.metadata.PackageNotFoundError:
        import maneuver

        return maneuver.__version__


def _time_limit(text: str) -> float:
    """``--time-limit``: refused by :func:`~maneuver.budget.check_time_limit`, in the
    words a Budget or a stack file gets, showing the text as typed."""
    try:
        value: object = float(text)
    except ValueError:
        value = text  # not a number: refused below like any other non-number
    try:
        check_time_limit(value, source=None, field=None, shown=text)
    except BudgetError as error:
        raise argparse.ArgumentTypeError(str(error)) from None
    return float(text)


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


def _solve_paths(args: argparse.Namespace, host: PluginHost) -> list[Path]:
    """The files to solve: the named examples, then FILES; a missing file is said
    first, before any problem is asked to read it."""
    paths = [find_example(name, host) for name in args.example]
    paths += [Path(p) for p in args.files]
    if not paths:
        raise ManeuverError("solve: give a file, or a shipped example with --example NAME "
                            "(see 'maneuver examples')")
    for path in paths:
        if not path.exists():
            raise ManeuverError(f"{path}: file not found")
        if not path.is_file():
            raise ManeuverError(f"{path}: not a file")
    return paths


#: The share of the time limit a solve keeps however long start-up and reading took
#: (a loaded machine must not turn a 2 s limit into a solver with no time at all).
LEAST_SOLVE_SHARE = 0.5


def _budget_left(budget: Budget, stack: Stack, args: argparse.Namespace) -> Budget:
    """``budget`` less the seconds since the command started (:func:`main`): the one
    place where the time limit of a one-instance solve (``--time-limit``, else the
    stack's) is made to bound loading the plugins, assembling the stack and reading
    the files too, so that the answer comes at the limit; the solve keeps at least
    :data:`LEAST_SOLVE_SHARE` of the limit."""
    limit = stack.config.budget.merged(budget).time_limit
    started = getattr(args, "command_started", None)
    if limit is None or started is None:
        return budget
    left = limit - (time.perf_counter() - started)
    return Budget(time_limit=max(left, LEAST_SOLVE_SHARE * limit),
                  node_limit=budget.node_limit)


def _cmd_solve(args: argparse.Namespace, host: PluginHost) -> int:
    paths = _solve_paths(args, host)
    config = resolve_stack(args.stack or _default_stack(paths, host), host)
    stack = Stack(config, host)
    budget = Budget(time_limit=args.time_limit, node_limit=args.node_limit)
    options = problem_options(args, stack)
    loading = {"weight": options["weight"]} if "weight" in options else {}
    if stack.problem.load_instances is not None and ("plot" in options
                                                     or "geojson" in options):
        raise ManeuverError("--plot and --geojson draw one instance; these files hold many")
    if stack.problem.load_instances is not None:
        # files holding many instances: one result per instance, one JSON per line, in
        # file order, each printed as soon as it and those before it are done
        instances = stack.problem.load_instances(*paths, **loading)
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
    instance = stack.problem.load_instance(*paths, **loading)
    result = stack.solve(instance, _budget_left(budget, stack, args))
    if args.json:
        print(result.to_json(indent=2 if args.pretty else None))
    else:
        print(stack.problem.format_result(instance, result))
    write_outputs(stack, instance, result, options, paths)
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
    rows: list[tuple[str, list[tuple[str, str, str, str]]]] = []
    for kind, spec_class in SPEC_KINDS.items():
        entries = registry.entries(kind)
        if not entries:
            continue
        table = []
        for entry in entries:
            spec = entry.spec
            missing = spec.missing_modules()
            state = "ok" if not missing else (
                f"unavailable: needs {missing[0]}"
                + (f" (pip install 'maneuver[{spec.extra}]')" if spec.extra else ""))
            scope = f" [{', '.join(spec.applies_to)}]" if spec.applies_to else ""
            origin = entry.distribution or "?"
            rest = (f"from {entry.plugin} ({origin}){scope}" + _details(spec)
                    + (f" - {spec.summary}" if spec.summary and args.verbose else ""))
            table.append((spec.name, state, rest, ""))
        rows.append((spec_class.plural, table))
    # one width per column over every table, so that long states keep the alignment
    name_width = max([28] + [len(r[0]) for _, t in rows for r in t])
    state_width = max([12] + [len(r[1]) for _, t in rows for r in t])
    for plural, table in rows:
        print(f"{plural}:")
        for name, state, rest, _ in table:
            print(f"  {name:<{name_width}} {state:<{state_width}} {rest}")
    if host.errors:
        print("plugins that failed to load:")
        for error in host.errors:
            print(f"  {error}")
            if args.verbose:
                print("    " + error.traceback.replace("\n", "\n    "))
    return 0


def _cmd_stacks(args: argparse.Namespace, host: PluginHost) -> int:
    aliases = stack_aliases(host)
    for name in sorted(named_stacks(host)):
        config = resolve_stack(name, host)
        note = f" (alias of {aliases[name]})" if name in aliases else ""
        print(f"{name:<28} solver={config.solver.name:<16} {config.description}{note}")
    return 0


def _cmd_bench(args: argparse.Namespace, host: PluginHost) -> int:
    spec = host.registry.get(BenchmarkSpec, args.benchmark)
    return int(spec.run(args, host) or 0)


def _cmd_train(args: argparse.Namespace, host: PluginHost) -> int:
    spec = host.registry.get(TrainerSpec, args.trainer)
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


def _add_solve(commands: argparse._SubParsersAction) -> None:
    """``maneuver solve``: the files, the stack, the budget and the outputs."""
    solve = commands.add_parser("solve", help="solve an instance with a solver stack")
    solve.add_argument("files", nargs="*",
                       help="a mission file, or a graph file and an instance file")
    solve.add_argument("--example", action="append", default=[], metavar="NAME",
                       help="a shipped example file (see 'maneuver examples'), placed "
                            "before FILES; repeatable (default: none)")
    solve.add_argument("--stack", default=None,
                       help="a shipped stack name (see 'maneuver stacks') or a TOML file "
                            "(default: the default stack of the problem the files belong to)")
    solve.add_argument("--time-limit", type=_time_limit, default=None, metavar="SECONDS",
                       help="seconds per instance; for one instance they count from the "
                            "command's start, reading the files included (default: the "
                            "stack's budget.time_limit)")
    solve.add_argument("--node-limit", type=_positive_int, default=None, metavar="N",
                       help="search nodes per instance (default: the stack's "
                            "budget.node_limit)")
    solve.add_argument("--json", action="store_true", help="print the Result as JSON")
    solve.add_argument("--pretty", action="store_true", help="indent the JSON")
    solve.add_argument("--weight", default=None, metavar="ATTR",
                       help="graph files: the edge attribute that is the cost (length, "
                            "travel_time...; default: weight, or length on OSMnx maps)")
    solve.add_argument("--plot", default=None, metavar="FILE",
                       help="draw the answer to FILE (.png or .svg; extra 'plot')")
    solve.add_argument("--geojson", default=None, metavar="FILE",
                       help="write the answer as GeoJSON (graphs with positions)")
    solve.add_argument("--dem", default=None, metavar="DEM.tif",
                       help="an elevation model whose relief --plot draws under a lon/lat "
                            "map (default: the map's own, when it has one)")
    solve.set_defaults(handler=_cmd_solve)


def _add_generate(commands: argparse._SubParsersAction, host: PluginHost) -> None:
    """``maneuver generate PROBLEM``: one subcommand per problem with a generator."""
    generate = commands.add_parser("generate", help="generate graphs and instances")
    problems = generate.add_subparsers(dest="problem", required=True, metavar="PROBLEM")
    for entry in host.registry.entries("problem"):
        spec = entry.spec
        if spec.add_generate_arguments is not None:
            sub = problems.add_parser(spec.name, help=spec.summary)
            sub.defer(spec.add_generate_arguments)
    generate.set_defaults(handler=_cmd_generate)


def _add_registered(commands: argparse._SubParsersAction, host: PluginHost, kind: str, command: str,
                    help_text: str, handler: Callable[..., int]) -> None:
    """``maneuver bench|train NAME``: one subcommand per registered spec of ``kind``,
    its options deferred (they may live beside the plugin's heavy modules)."""
    parser = commands.add_parser(command, help=help_text)
    subs = parser.add_subparsers(dest=kind, required=True, metavar=kind.upper())
    for entry in host.registry.entries(kind):
        sub = subs.add_parser(entry.spec.name, help=entry.spec.summary)
        sub.defer(entry.spec.add_arguments)
    parser.set_defaults(handler=handler)


def _add_listings(commands: argparse._SubParsersAction) -> None:
    """``maneuver plugins`` and ``maneuver stacks``: what is installed."""
    plugins = commands.add_parser("plugins", help="list registered components")
    plugins.add_argument("-v", "--verbose", action="store_true",
                         help="add summaries, and the tracebacks of failed plugins")
    plugins.set_defaults(handler=_cmd_plugins)
    stacks = commands.add_parser("stacks", help="list the shipped solver stacks")
    stacks.set_defaults(handler=_cmd_stacks)


def _add_examples_and_demo(commands: argparse._SubParsersAction) -> None:
    """``maneuver examples`` and ``maneuver demo``: the shipped example files."""
    examples = commands.add_parser("examples", help="list, locate or copy the shipped "
                                                    "example files")
    examples.defer(examples_cli.add_arguments)
    examples.set_defaults(handler=examples_cli.run)
    demo = commands.add_parser("demo", help="solve a shipped example and print it")
    demo.add_argument("problem", nargs="?", default=None,
                      help="the problem whose example to solve (default: every problem "
                           "that ships a demo)")
    demo.set_defaults(handler=_cmd_demo)


def _add_plugin_commands(commands: argparse._SubParsersAction, host: PluginHost) -> None:
    """Commands registered by plugins; one may not shadow a built-in command."""
    for entry in host.registry.entries("command"):
        spec = entry.spec
        if spec.name in commands.choices:
            message = (f"plugin {entry.plugin!r} registers a command {spec.name!r}, which "
                       "is a built-in command; the plugin's command is ignored")
            if host.strict:
                raise PluginError(message)
            print(f"maneuver: warning: {message}", file=sys.stderr)
            continue
        sub = commands.add_parser(spec.name, help=spec.summary)
        sub.defer(spec.add_arguments)
        sub.set_defaults(handler=lambda args, host, spec=spec: int(spec.run(args, host) or 0))


def build_parser(host: PluginHost) -> argparse.ArgumentParser:
    """The argument parser; problem and benchmark plugins add their own options."""
    parser = ManeuverArgumentParser(
        prog="maneuver",
        description="Mission and maneuver planning for autonomous ground vehicles.")
    parser.add_argument("--version", action="version", version=f"maneuver {version()}",
                        help="print the version and exit")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_solve(commands)
    _add_generate(commands, host)
    _add_listings(commands)
    _add_registered(commands, host, "benchmark", "bench", "run a benchmark", _cmd_bench)
    _add_registered(commands, host, "trainer", "train", "generate training data and train "
                    "a model (the offline phase)", _cmd_train)
    _add_examples_and_demo(commands)
    _add_plugin_commands(commands, host)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``maneuver`` console script."""
    started = time.perf_counter()  # a solve's time limit counts from here (_budget_left)
    arguments = list(sys.argv[1:] if argv is None else argv)
    if arguments == ["--version"]:  # no plugin host needed
        print(f"maneuver {version()}")
        return 0
    try:
        host = build_plugin_host()
        for error in host.errors:
            print(f"maneuver: warning: {error}", file=sys.stderr)
        parser = build_parser(host)
        args = parser.parse_args(arguments)
        args.command_started = started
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
