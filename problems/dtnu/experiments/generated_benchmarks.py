"""Stand-ins for the thesis' benchmarks B1-B3, made by its own generator (thesis §6.2.5).

The thesis built B1, B2 and B3 with the generator of §6.2.5 "with varying number of
timepoints" (§6.2.6, l. 2561): 500 DTNUs each, 1 to 3 uncontrollables, 10-20, 20-25
and 25-30 controllables.  When the published files are not at hand,
``maneuver bench dtnu --generate`` runs the same protocol on DTNUs drawn the same way
with these sizes (:func:`generator_config`).  They are *other* instances: their
benchmarks are named ``B1-generated``... (:func:`generated_name`) in every row, report
line and plot, so they are never mistaken for the thesis' files.

Sizes the thesis leaves open follow the published files
(``../shared/benchmarks/dtnu-thesis``, measured on all 1500 DTNUs): the text allows
"up to 5" conjuncts per disjunction (l. 2561), the files hold 2 or 3, and so do these
(:data:`DISJUNCTS`); contingency links hold 1 to 5 intervals, as in the files.  The
number of constraints is not drawn: it follows from step 3 of the generator (every
timepoint not yet mentioned gets one), as in the thesis.

Instance ``i`` of a benchmark is drawn from its own random stream, seeded by
``(seed, benchmark number, i)``: the same seed gives the same DTNUs on every machine,
and ``--sample N`` gives the first ``N`` of the 500 (as on the files), so
``--resume`` with a larger ``--sample`` adds instances without changing the others.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np

from maneuver.errors import ConfigError
from maneuver.problems.dtnu.experiments.thesis_figures import BENCHMARKS
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnu
from maneuver.problems.dtnu.model import DTNU
from maneuver.progress import Progress

__all__ = ["DISJUNCTS", "DYNAMIC_SUFFIX", "GENERATED_SUFFIX", "LINK_INTERVALS",
           "dynamic_name", "generate_benchmark", "generate_benchmarks", "generated_name",
           "generator_config", "is_dynamic", "is_generated", "source_label", "thesis_name"]

#: Appended to B1/B2/B3 in the ``benchmark`` column, the report and the plots.
GENERATED_SUFFIX = "-generated"
#: The same for ``--dynamic-only``: drawn DTNUs proven not strongly controllable
#: (:mod:`maneuver.problems.dtnu.experiments.dynamic_benchmarks`).
DYNAMIC_SUFFIX = "-dynamic"
#: Conjuncts per disjunction: the published files hold 2 or 3 (thesis text: "up to 5").
DISJUNCTS = (2, 3)
#: Intervals of a contingency link: the published files hold 1 to 5.
LINK_INTERVALS = (1, 5)
#: Generation taking longer than this shows a progress line.
PROGRESS_AFTER_SECONDS = 1.0


def generated_name(name: str) -> str:
    """``B1`` -> ``B1-generated``: the label of the stand-in of thesis benchmark ``name``."""
    return f"{name}{GENERATED_SUFFIX}"


def dynamic_name(name: str) -> str:
    """``B2`` -> ``B2-dynamic``: the label of ``--dynamic-only``'s DTNUs of ``name``'s sizes."""
    return f"{name}{DYNAMIC_SUFFIX}"


def is_dynamic(label: str) -> bool:
    """Whether ``label`` names DTNUs of ``--dynamic-only`` (proven not strongly
    controllable)."""
    return label.endswith(DYNAMIC_SUFFIX)


def is_generated(label: str) -> bool:
    """Whether ``label`` names DTNUs drawn from the generator (``--generate`` or
    ``--dynamic-only``: seeded, so the seed identifies them) rather than a thesis
    benchmark."""
    return label.endswith(GENERATED_SUFFIX) or is_dynamic(label)


def thesis_name(label: str) -> str:
    """``B1-generated``, ``B1-dynamic`` -> ``B1``; a thesis benchmark's name is returned
    as it is."""
    for suffix in (GENERATED_SUFFIX, DYNAMIC_SUFFIX):
        if label.endswith(suffix):
            return label[:-len(suffix)]
    return label


def source_label(seed: int) -> str:
    """What the ``file`` column holds for a generated instance."""
    return f"generated (thesis 6.2.5, seed {seed})"


def generator_config(name: str) -> GeneratorConfig:
    """The §6.2.5 generator with the sizes of thesis benchmark ``name`` (B1, B2 or B3)."""
    if name not in BENCHMARKS:
        raise ConfigError(f"unknown DTNU benchmark; known: {', '.join(BENCHMARKS)}",
                          field="--benchmarks", value=name)
    thesis = BENCHMARKS[name]
    return GeneratorConfig(controllables=thesis.controllables,
                           uncontrollables=thesis.uncontrollables,
                           disjuncts=DISJUNCTS, link_intervals=LINK_INTERVALS)


def check_seed(seed: int) -> None:
    """Random streams take seeds >= 0: refuse another one before any work starts."""
    if not isinstance(seed, int) or seed < 0:
        raise ConfigError("expected an integer >= 0 to seed the generated benchmarks",
                          field="--seed", value=seed)


def _instance_seed(seed: int, name: str, index: int) -> np.random.Generator:
    """The random stream of instance ``index`` of ``name``: independent of the count."""
    number = list(BENCHMARKS).index(name) + 1
    return np.random.default_rng([seed, number, index])


def generate_benchmark(name: str, count: int, seed: int, *,
                       progress: Progress | None = None) -> list[DTNU]:
    """``count`` DTNUs of the stand-in of ``name``, named ``B1-generated#0``, ``#1``..."""
    check_seed(seed)
    config = generator_config(name)
    label = generated_name(name)
    dtnus = []
    for index in range(count):
        dtnus.append(generate_dtnu(_instance_seed(seed, name, index), config,
                                   name=f"{label}#{index}"))
        if progress is not None:
            progress.advance()
    return dtnus


class _LateProgress(Progress):
    """A progress line that stays silent for the first second (a quick job shows none)."""

    def advance(self, units: int = 1, note: str = "") -> None:
        self.enabled = time.perf_counter() - self.started > PROGRESS_AFTER_SECONDS
        super().advance(units, note)


def generate_benchmarks(names: Sequence[str], count: int, seed: int,
                        label: str = "generating DTNUs") -> dict[str, list[DTNU]]:
    """The stand-ins of ``names``, ``count`` each, keyed by their label (``B1-generated``).

    A progress line (stderr) appears only when generation has taken over a second.
    """
    progress = _LateProgress(count * len(names), label)
    try:
        return {generated_name(name): generate_benchmark(name, count, seed, progress=progress)
                for name in names}
    finally:
        progress.close()
