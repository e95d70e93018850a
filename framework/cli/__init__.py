"""The ``maneuver`` command line: solve, generate, plugins, stacks, bench, demo, and the
commands plugins add (no thesis method lives here)."""
