"""``maneuver examples``: list the shipped example files, print where one is, copy
them into a folder (see :mod:`maneuver.examples`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from maneuver.examples import copy_examples, find_example, shipped_examples
from maneuver.plugin_host import PluginHost


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``maneuver examples``."""
    parser.add_argument("names", nargs="*", metavar="NAME",
                        help="examples to print or copy (default: every one)")
    parser.add_argument("--path", action="store_true",
                        help="print the installed path of each named example")
    parser.add_argument("--to", default=None, metavar="DIR",
                        help="copy the examples (and their sources and licences) into "
                             "DIR/<problem>/..., created if missing (default: list them)")


def run(args: argparse.Namespace, host: PluginHost) -> int:
    """List, locate or copy the shipped examples."""
    if args.to is not None:
        for written in copy_examples(list(args.names), Path(args.to), host):
            print(written)
        return 0
    if args.path or args.names:
        for name in args.names or list(shipped_examples(host)):
            print(find_example(name, host))
        return 0
    examples = shipped_examples(host)
    width = max([24] + [len(name) for name in examples])
    for name, path in examples.items():
        print(f"{name:<{width}} {_size(path.stat().st_size)}")
    print("solve one with 'maneuver solve --example NAME', copy them with "
          "'maneuver examples --to DIR'")
    return 0


def _size(size: int) -> str:
    return f"{size / 1024:.1f} KB" if size >= 1024 else f"{size} B"
