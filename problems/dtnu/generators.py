"""The random DTNU generator of thesis §6.2.5 (training data; benchmarks B1-B3 of §6.2.6).

The procedure, as the thesis states it:

1. draw ``n1`` controllables in ``[10, 20]`` and ``n2`` uncontrollables in ``[1, 3]``;
2. link each uncontrollable to a *different* random controllable;
3. walk the timepoints in order; a timepoint not yet mentioned by a constraint or a
   link gets a new constraint (a disjunction) one of whose conjuncts constrains it; a
   timepoint already mentioned gets one only with probability 20%;
4. the conjunct constraining ``v_i`` is a *distance* ``v_i - v_j in [x, y]`` or a
   *bounded* ``v_i in [x, y]`` conjunct, with probability 50% each;
5. a constraint has at most 5 disjuncts ("conjuncts inside a disjunct", §6.2.5);
6. interval bounds are drawn in ``[0, 100]``.

The thesis draws real numbers; the published benchmark files hold integers, and so
does this generator (exact :class:`~fractions.Fraction` bounds).  Two choices the text
leaves open are parameters here: the number of intervals of a contingency link
(the benchmark files hold 1 to 5) and how the other disjuncts of a constraint are
drawn (random timepoints, random type).  The published files use 2 or 3 disjuncts
per constraint: ``GeneratorConfig(disjuncts=(2, 3))`` mimics them.  The number of
constraints follows from step 3, as in the thesis.

:data:`SIZE_PRESETS` names the sizes of the thesis' benchmarks B1-B3 (§6.2.6: 10-20,
20-25 and 25-30 controllables, 1-3 uncontrollables, the published files' 2-3
disjuncts and 1-5 link intervals) and two larger ones beyond the thesis.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction

import numpy as np

from maneuver.problems.dtnu.instance_checks import validate
from maneuver.problems.dtnu.model import DTNU, Conjunct, Constraint, ContingencyLink

__all__ = ["SIZE_PRESETS", "GeneratorConfig", "generate_dtnu", "generate_dtnus"]

Range = tuple[int, int]


@dataclass(frozen=True)
class GeneratorConfig:
    """Parameters of the §6.2.5 generator; every range is inclusive ``(low, high)``."""

    controllables: Range = (10, 20)
    uncontrollables: Range = (1, 3)
    disjuncts: Range = (1, 5)
    link_intervals: Range = (1, 5)
    bounds: Range = (0, 100)
    bounded_probability: float = 0.5
    extra_constraint_probability: float = 0.2

    def __post_init__(self) -> None:
        for name in ("controllables", "uncontrollables", "disjuncts", "link_intervals",
                     "bounds"):
            low, high = getattr(self, name)
            if not (isinstance(low, int) and isinstance(high, int)) or low > high:
                raise ValueError(f"{name} must be an integer range (low, high) with low <= "
                                 f"high, got {(low, high)!r}")
        if self.controllables[0] < 1 or self.disjuncts[0] < 1 or self.link_intervals[0] < 1:
            raise ValueError("controllables, disjuncts and link_intervals start at 1 or more")
        if self.uncontrollables[0] < 0:
            raise ValueError("uncontrollables cannot be negative")
        if self.uncontrollables[1] > self.controllables[0]:
            raise ValueError("each uncontrollable needs its own activator: uncontrollables' "
                             "high end must not exceed controllables' low end")
        if self.bounds[0] < 0:
            raise ValueError("contingency bounds must be >= 0: bounds must start at 0 or more")
        for name in ("bounded_probability", "extra_constraint_probability"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must lie in [0, 1]")


def _preset(controllables: Range) -> GeneratorConfig:
    return GeneratorConfig(controllables=controllables, uncontrollables=(1, 3),
                           disjuncts=(2, 3), link_intervals=(1, 5))


SIZE_PRESETS: dict[str, GeneratorConfig] = {
    "B1": _preset((10, 20)),
    "B2": _preset((20, 25)),
    "B3": _preset((25, 30)),
    "XL": _preset((30, 40)),
    "XXL": _preset((40, 50)),
}
"""``maneuver generate dtnu --size NAME``: B1, B2, B3 are the sizes of the thesis'
benchmark files ``10-20.txt``, ``20-25.txt``, ``25-30.txt`` (§6.2.6); XL (30-40
controllables) and XXL (40-50) are larger than any the thesis measured."""


def _rng(seed: int | np.random.Generator | None) -> np.random.Generator:
    return seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)


def _draw(rng: np.random.Generator, span: Range) -> int:
    return int(rng.integers(span[0], span[1] + 1))


def _interval(rng: np.random.Generator, config: GeneratorConfig) -> tuple[Fraction, Fraction]:
    """Two integers of ``bounds``, in order."""
    x, y = sorted(int(v) for v in rng.integers(config.bounds[0], config.bounds[1] + 1, size=2))
    return Fraction(x), Fraction(y)


def _link_intervals(rng: np.random.Generator,
                    config: GeneratorConfig) -> tuple[tuple[Fraction, Fraction], ...]:
    """``k`` intervals ``0 <= x1 <= y1 <= x2 <= ...``: 2k sorted draws, paired in order."""
    count = _draw(rng, config.link_intervals)
    points = sorted(int(v) for v in rng.integers(config.bounds[0], config.bounds[1] + 1,
                                                 size=2 * count))
    return tuple((Fraction(points[2 * k]), Fraction(points[2 * k + 1])) for k in range(count))


def _conjunct(rng: np.random.Generator, config: GeneratorConfig, subject: str,
              timepoints: tuple[str, ...]) -> Conjunct:
    """A bounded ``subject in [x, y]`` or a distance ``subject - other in [x, y]``."""
    lower, upper = _interval(rng, config)
    others = [t for t in timepoints if t != subject]
    if not others or rng.random() < config.bounded_probability:
        return Conjunct(subject, None, lower, upper)
    return Conjunct(subject, others[int(rng.integers(len(others)))], lower, upper)


def generate_dtnu(seed: int | np.random.Generator | None = None,
                  config: GeneratorConfig | None = None, *, name: str = "") -> DTNU:
    """One random DTNU by thesis §6.2.5, validated, with integer bounds.

    Controllables are named ``a1 ... an1`` and uncontrollables ``u1 ... un2`` (the
    thesis' notation).  The same integer seed gives the same DTNU.
    """
    config = config or GeneratorConfig()
    rng = _rng(seed)
    n_controllable = _draw(rng, config.controllables)
    n_uncontrollable = _draw(rng, config.uncontrollables)
    controllables = tuple(f"a{i + 1}" for i in range(n_controllable))
    uncontrollables = tuple(f"u{i + 1}" for i in range(n_uncontrollable))
    timepoints = controllables + uncontrollables
    activators = rng.choice(n_controllable, size=n_uncontrollable, replace=False)
    links = tuple(ContingencyLink(controllables[int(a)], _link_intervals(rng, config), u)
                  for a, u in zip(activators, uncontrollables, strict=True))
    mentioned = {v for link in links for v in (link.activator, link.uncontrollable)}
    constraints = []
    for subject in timepoints:
        if subject in mentioned and rng.random() >= config.extra_constraint_probability:
            continue
        conjuncts = [_conjunct(rng, config, subject, timepoints)]
        for _ in range(_draw(rng, config.disjuncts) - 1):
            other = timepoints[int(rng.integers(len(timepoints)))]
            conjuncts.append(_conjunct(rng, config, other, timepoints))
        constraint = Constraint(tuple(conjuncts))
        mentioned |= constraint.timepoints()
        constraints.append(constraint)
    return validate(DTNU(controllables, uncontrollables, tuple(constraints), links, name=name))


def generate_dtnus(count: int, seed: int | np.random.Generator | None = None,
                   config: GeneratorConfig | None = None, *,
                   name_prefix: str = "random") -> list[DTNU]:
    """``count`` DTNUs from one random stream, named ``{name_prefix}-0``, ``-1``, ..."""
    if count < 0:
        raise ValueError(f"count must be >= 0, got {count}")
    rng = _rng(seed)
    return [generate_dtnu(rng, config, name=f"{name_prefix}-{i}") for i in range(count)]
