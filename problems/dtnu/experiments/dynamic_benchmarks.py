"""``maneuver bench dtnu --dynamic-only``: the instances no fixed schedule solves
(thesis §2.6, §6.2.5, §6.2.6).

About 95% of the §6.2.5 generator's DTNUs with the sizes of B1-B3 are strongly
controllable: the exact strong-controllability check that runs before the tree
search answers them with one fixed schedule, and a curve over all of them says
little about *reactive* strategies.  ``--dynamic-only`` measures the others: DTNUs
of the generator with the B1/B2/B3 sizes (:data:`~maneuver.problems.dtnu.generators.
SIZE_PRESETS`), kept only when :func:`~maneuver.problems.dtnu.dynamic_only.
draw_not_strong` proves them not strongly controllable.  Their benchmarks are named
``B1-dynamic``... (:func:`~.generated_benchmarks.dynamic_name`) in every row,
report line and plot, so they are never mistaken for the thesis' files nor for
``--generate``'s DTNUs.

The draws are those of ``maneuver generate dtnu --size B2 --not-strong --seed S``:
draw ``k`` of a benchmark comes from the random stream ``(seed, k)``, the check
runs on the DTN backend of ``dtnu/ts`` with :data:`STRONG_TIME_LIMIT` seconds per
draw, and instance ``i`` is the ``i``-th DTNU kept, so it is the same whatever
``--sample`` (a larger ``--sample`` with ``--resume`` adds instances, the others
are measured once).  A DTNU is named after its draw: ``B2-dynamic-417``.
"""

from __future__ import annotations

from collections.abc import Sequence

from maneuver.errors import ConfigError
from maneuver.problems.dtnu.dynamic_only import (
    DrawCounts,
    LeafSolver,
    draw_not_strong,
    leaf_solver_of,
)
from maneuver.problems.dtnu.experiments.generated_benchmarks import dynamic_name, thesis_name
from maneuver.problems.dtnu.generators import SIZE_PRESETS
from maneuver.problems.dtnu.model import DTNU
from maneuver.progress import Progress

__all__ = ["CHECK_STACK", "MAX_DRAWS_PER_DTNU", "STRONG_TIME_LIMIT", "draw_counts",
           "draw_dynamic_benchmarks", "dynamic_source_label"]

#: The stack whose DTN backend runs the strong check of the draws (as in its solves).
CHECK_STACK = "dtnu/ts"
#: Seconds of the strong check per draw (``maneuver generate dtnu``'s default): a
#: DTNU it leaves undecided is dropped and counted.
STRONG_TIME_LIMIT = 60.0
#: Draws allowed per DTNU asked for (``maneuver generate dtnu``'s default).
MAX_DRAWS_PER_DTNU = 200

#: What the draws of this process gave, by ``(benchmark, seed, count)``: the report
#: says how many draws were strongly controllable.
_drawn: dict[tuple[str, int, int], tuple[list[DTNU], DrawCounts]] = {}


def dynamic_source_label(seed: int) -> str:
    """What the ``file`` column holds for a ``--dynamic-only`` instance."""
    return f"generated (thesis 6.2.5, seed {seed}), proven not strongly controllable"


def _leaf_solver() -> LeafSolver:
    from maneuver.stack import load_stack

    return leaf_solver_of(load_stack(CHECK_STACK))


def draw_dynamic_benchmark(name: str, count: int, seed: int, leaf_solver: LeafSolver,
                           progress: Progress | None = None) -> tuple[list[DTNU], DrawCounts]:
    """The first ``count`` DTNUs of ``name``'s sizes proven not strongly controllable,
    and the counts of the draws (kept for the report; drawn once per process)."""
    if name not in SIZE_PRESETS:
        raise ConfigError(f"no generator sizes for {name}; known: B1, B2, B3",
                          field="--benchmarks", value=name)
    key = (name, seed, count)
    if key not in _drawn:
        try:
            _drawn[key] = draw_not_strong(count, seed, SIZE_PRESETS[name], leaf_solver,
                                          strong_time_limit=STRONG_TIME_LIMIT,
                                          max_draws=MAX_DRAWS_PER_DTNU * count,
                                          name_prefix=dynamic_name(name), progress=progress)
        except ConfigError:  # the bench has no --max-draws: name its own option
            raise ConfigError(f"{dynamic_name(name)}: {MAX_DRAWS_PER_DTNU * count} draws "
                              f"did not give {count} DTNUs proven not strongly "
                              "controllable; ask for fewer or give another --seed",
                              field="--sample", value=count) from None
    elif progress is not None:
        progress.advance(count)
    return _drawn[key]


def draw_dynamic_benchmarks(names: Sequence[str], count: int, seed: int
                            ) -> dict[str, list[DTNU]]:
    """``count`` DTNUs proven not strongly controllable for each of ``names``, keyed by
    their label (``B2-dynamic``); a progress line on stderr (DTNUs kept) once drawing
    has taken over a second, and one line per benchmark with the counts of its draws."""
    import sys

    solver = _leaf_solver()
    made: dict[str, list[DTNU]] = {}
    with Progress(count * len(names), "bench dtnu: drawing DTNUs proven not strongly "
                  "controllable") as progress:
        for name in names:
            made[dynamic_name(name)] = draw_dynamic_benchmark(name, count, seed, solver,
                                                              progress)[0]
    for name in names:
        counts = _drawn[(name, seed, count)][1]
        print(f"bench dtnu: {dynamic_name(name)}: {counts.line()}", file=sys.stderr)
    return made


def draw_counts(label: str, seed: int) -> DrawCounts | None:
    """The counts of the largest draw of ``label`` with ``seed`` in this process
    (``None`` when none was drawn here)."""
    found = [(count, drawn[1]) for (name, s, count), drawn in _drawn.items()
             if name == thesis_name(label) and s == seed]
    return max(found, key=lambda pair: pair[0])[1] if found else None
