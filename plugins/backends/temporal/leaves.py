"""The shared preparation and exact verification of DTN solves (thesis §6.2.2.1).

Every DTN backend (:mod:`.milp`, :mod:`.sat`) chooses one disjunct per disjunction;
the choice is then checked and scheduled exactly by :mod:`.stn`, so that a returned
schedule is always verified on Fractions whatever arithmetic chose it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maneuver.budget import Deadline
from maneuver.plugins.backends.temporal.model import DTN, DTNSolution
from maneuver.plugins.backends.temporal.stn import DifferencePool


@dataclass
class PreparedDTN:
    """A DTN with its trivial disjunctions set aside and its void disjuncts dropped.

    ``groups[g]`` lists ``(pool index, disjunct index)`` of the open disjunction
    ``disjunction_of[g]``; ``pool`` holds their differences, scaled once.  ``fixed``
    maps the disjunctions that some disjunct satisfies for every schedule to that
    disjunct; ``empty`` is the first disjunction with no satisfiable disjunct (the
    DTN is then infeasible), or ``None``.
    """

    dtn: DTN
    pool: DifferencePool
    groups: list[list[tuple[int, int]]]
    disjunction_of: list[int]
    fixed: dict[int, int] = field(default_factory=dict)
    empty: int | None = None

    @classmethod
    def of(cls, dtn: DTN) -> PreparedDTN:
        """Prepare ``dtn``."""
        differences = []
        groups: list[list[tuple[int, int]]] = []
        disjunction_of: list[int] = []
        fixed: dict[int, int] = {}
        empty = None
        for position, disjunction in enumerate(dtn.disjunctions):
            trivial = next((i for i, d in enumerate(disjunction) if d.trivial), None)
            if trivial is not None:
                fixed[position] = trivial
                continue
            group = []
            for index, difference in enumerate(disjunction):
                if not difference.void:
                    group.append((len(differences), index))
                    differences.append(difference)
            if not group and empty is None:
                empty = position
            groups.append(group)
            disjunction_of.append(position)
        pool = DifferencePool(dtn.n_variables, differences)
        return cls(dtn, pool, groups, disjunction_of, fixed, empty)

    @property
    def open_disjunctions(self) -> int:
        """How many disjunctions have more than one satisfiable disjunct."""
        return sum(len(group) > 1 for group in self.groups)

    def finish(self, members: Sequence[int], potential: list[int],
               stats: dict[str, Any]) -> DTNSolution:
        """The verified solution of a consistent choice ``members`` (one pool index per
        group): earliest schedule of the chosen STN, checked exactly."""
        schedule = self.pool.earliest(members, potential)
        disjunct_of = {pool_index: index for group in self.groups for pool_index, index in group}
        chosen = [0] * len(self.dtn.disjunctions)
        for position, index in self.fixed.items():
            chosen[position] = index
        for group_index, pool_index in enumerate(members):
            chosen[self.disjunction_of[group_index]] = disjunct_of[pool_index]
        for disjunction, index in zip(self.dtn.disjunctions, chosen, strict=True):
            if not disjunction[index].holds(schedule):
                raise AssertionError(f"schedule violates {disjunction[index]}: bug in stn")
        return DTNSolution(True, schedule, tuple(chosen), stats)


def base_distances(pool: DifferencePool, members: Sequence[int]) -> tuple[np.ndarray, int] | None:
    """All-pairs shortest distances (scaled integers, ``int64``) of a consistent
    subset and the bound ``total`` above which an entry means "no path"; ``None``
    when they might not fit in ``int64``."""
    n = pool.n
    total = sum(abs(w) for k in members for _, _, w in pool.edges[k])
    big = 2 * total + 1
    if 2 * big >= 2**62:
        return None
    matrix = np.full((n, n), big, dtype=np.int64)
    np.fill_diagonal(matrix, 0)
    for k in members:
        for tail, head, weight in pool.edges[k]:
            if weight < matrix[tail, head]:
                matrix[tail, head] = weight
    for k in range(n):
        np.minimum(matrix, matrix[:, k, None] + matrix[None, k, :], out=matrix)
        matrix[matrix > total] = big
    return matrix, total


def tighten(prepared: PreparedDTN, stats: dict[str, Any]) -> list[int] | None:
    """Check the plain constraints (groups of one disjunct) exactly, and drop every
    disjunct that contradicts them alone (a two-edge negative cycle through the plain
    network), to a fixpoint.  Returns a feasible potential of the plain constraints,
    or ``None`` when the DTN is infeasible (``stats["infeasible_by"]`` says why)."""
    pool = prepared.pool
    while True:
        base = [group[0][0] for group in prepared.groups if len(group) == 1]
        stats["stn_checks"] = stats.get("stn_checks", 0) + 1
        potential, _ = pool.check(base)
        if potential is None:
            stats["infeasible_by"] = "exact check of the plain constraints"
            return None
        if prepared.open_disjunctions == 0:
            return potential
        found = base_distances(pool, base)
        if found is None:
            return potential
        distances, total = found
        changed = False
        for group_index, group in enumerate(prepared.groups):
            if len(group) < 2:
                continue
            kept = [(p, index) for p, index in group
                    if not any(distances[head, tail] <= total and w + distances[head, tail] < 0
                               for tail, head, w in pool.edges[p])]
            if len(kept) < len(group):
                dropped = len(group) - len(kept)
                stats["pruned_disjuncts"] = stats.get("pruned_disjuncts", 0) + dropped
                prepared.groups[group_index] = kept
                changed = changed or len(kept) <= 1
                if not kept:
                    stats["infeasible_by"] = "exact check: a disjunction contradicts the plain " \
                                             "constraints"
                    return None
        if not changed:
            return potential


def prepare_leaf(dtn: DTN, stats: dict[str, Any], deadline: Deadline
                 ) -> tuple[PreparedDTN | None, list[int] | None, DTNSolution | None]:
    """The steps both DTN backends take first: prepare, tighten, settle the easy cases.

    Returns ``(prepared, potential, settled)``; ``settled`` is the answer when the DTN
    is decided without a search (budget already spent, an empty disjunction, an
    inconsistent core, no disjunction left open), else ``None``.
    """
    if deadline.expired():
        return None, None, DTNSolution(None, stats=stats)
    prepared = PreparedDTN.of(dtn)
    if prepared.empty is not None:
        stats["empty_disjunction"] = prepared.empty
        return prepared, None, DTNSolution(False, stats=stats)
    potential = tighten(prepared, stats)
    if potential is None:
        return prepared, None, DTNSolution(False, stats=stats)
    if prepared.open_disjunctions == 0:
        chosen = [group[0][0] for group in prepared.groups]
        return prepared, potential, prepared.finish(chosen, potential, stats)
    return prepared, potential, None
