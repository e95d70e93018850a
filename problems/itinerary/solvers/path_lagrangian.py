"""The Held-Karp bound of the start-to-destination path, by subgradient ascent.

A walk through every mandatory node is a Hamiltonian path of the terminal closure
from ``start`` (index 0) to ``dest`` (index ``k + 1``) (thesis §3.1, §4.3), and a
Hamiltonian path is a spanning tree in which ``start`` and ``dest`` have degree 1
and every other terminal degree 2.  Relaxing the degree rows with multipliers
``π`` (Held and Karp, 1970-71) gives, for *any* ``π``,

    ``L(π) = MST(c_ij + π_i + π_j) - Σ_i b_i π_i <= optimum``   (``b`` = 1, 2, ..., 2, 1),

because the path is one of the trees and pays exactly ``Σ b_i π_i`` of penalties.
The best ``L(π)`` equals the subtour LP that the closure MILP's cut loop reaches
(§4.3), but each step is one ``O(k²)`` spanning tree instead of an LP over
``k² / 2`` columns: the bound for thousands of terminals, where that LP does not
fit the budget.  Any matrix works: an asymmetric one is bounded through
``min(C, C.T)``, which no path can undercut.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from maneuver.budget import Deadline

__all__ = ["LagrangianBound", "path_held_karp_bound", "penalised_tree"]

#: Subgradient steps without a better bound before the step factor is halved.
STALL_STEPS = 8

#: The step factor starts here and the ascent stops once it falls below the floor.
FIRST_STEP_FACTOR = 2.0
LAST_STEP_FACTOR = 1e-3


@dataclass
class LagrangianBound:
    """``bound`` (``-inf`` when no tree finished); ``proven``: the best tree was a
    Hamiltonian path of a symmetric matrix, so ``bound`` is the optimum;
    ``penalties`` of the best bound."""

    bound: float
    proven: bool = False
    penalties: np.ndarray | None = None
    stats: dict[str, float | int] = field(default_factory=dict)


def penalised_tree(weights: np.ndarray, penalties: np.ndarray) -> tuple[float, np.ndarray]:
    """Weight and node degrees of a minimum spanning tree of the complete graph under
    ``weights[i, j] + penalties[i] + penalties[j]`` (Prim, ``O(n²)``, one row at a
    time so that no penalised copy of the matrix is ever made)."""
    size = weights.shape[0]
    degrees = np.zeros(size, dtype=np.int64)
    if size <= 1:
        return 0.0, degrees
    outside = np.ones(size, dtype=bool)
    outside[0] = False
    best = weights[0] + penalties + penalties[0]
    best[0] = np.inf
    parent = np.zeros(size, dtype=np.int64)
    total = 0.0
    for _ in range(size - 1):
        nearest = int(np.argmin(best))
        total += float(best[nearest])
        degrees[nearest] += 1
        degrees[parent[nearest]] += 1
        outside[nearest] = False
        best[nearest] = np.inf
        row = weights[nearest] + penalties
        row += penalties[nearest]
        closer = np.less(row, best, where=outside, out=np.zeros(size, dtype=bool))
        best[closer] = row[closer]
        parent[closer] = nearest
    return total, degrees


def path_held_karp_bound(costs: np.ndarray, upper: float, deadline: Deadline,
                         max_steps: int = 1000) -> LagrangianBound:
    """The best ``L(π)`` the subgradient ascent reaches before ``deadline`` (or after
    ``max_steps`` trees, or once the step factor has decayed).

    ``upper``: the cost of a known walk, which sizes the Polyak step
    ``λ (upper - L) / |g|²``; the bound stays valid whatever it is, only the speed
    of the ascent depends on it.  Every reported bound is an ``L(π)`` computed
    exactly, so it never exceeds the optimum (module docstring)."""
    matrix = np.asarray(costs, dtype=np.float64)
    size = matrix.shape[0]
    if size < 2 or not np.isfinite(matrix).all():
        return LagrangianBound(-math.inf, stats={"steps": 0})
    weights = np.minimum(matrix, matrix.T)
    symmetric = bool(np.array_equal(weights, matrix))
    target = np.full(size, 2, dtype=np.int64)
    target[0] = target[-1] = 1
    if size == 2:
        return LagrangianBound(float(weights[0, 1]), proven=True, stats={"steps": 0})
    return subgradient_ascent(lambda penalties: penalised_tree(weights, penalties), size,
                              upper, deadline, max_steps, proven_on_path=symmetric)


def subgradient_ascent(tree: Callable[[np.ndarray], tuple[float, np.ndarray]], count: int,
                       upper: float, deadline: Deadline, max_steps: int, *,
                       shift: bool = False, proven_on_path: bool = False) -> LagrangianBound:
    """The ascent of ``L(π) = tree(π) - Σ b_i π_i`` over the penalised spanning trees
    ``tree(π)`` (weight, degrees; ``b`` is 1 at the ends, 2 elsewhere): Polyak steps
    ``λ (upper - L) / |g|²`` along ``g = degrees - b``, ``λ`` halved after
    :data:`STALL_STEPS` steps without progress.  ``shift``: ``π`` moved to a minimum of
    0 before each tree, for trees that need ``π >= 0``; ``L`` does not change when
    every ``π_i`` moves by one constant ``c`` (the ``n - 1`` tree edges gain ``2c``
    each, and ``Σ b_i = 2n - 2``).
    ``proven_on_path``: a tree whose degrees are ``b`` (a Hamiltonian path) proves its
    ``L`` optimal (symmetric costs).  Every value reported is an ``L(π)`` computed
    exactly, so it is a bound whenever ``tree`` is exact."""
    target = np.full(count, 2, dtype=np.int64)
    target[0] = target[-1] = 1
    penalties = np.zeros(count)
    best = LagrangianBound(-math.inf)
    factor, stalled, steps = FIRST_STEP_FACTOR, 0, 0
    started = time.perf_counter()
    while steps < max_steps and factor > LAST_STEP_FACTOR:
        if steps and deadline.expired():
            break
        if shift:
            penalties = penalties - penalties.min()
        weight, degrees = tree(penalties)
        if not math.isfinite(weight):
            break
        value = weight - float(target @ penalties)
        steps += 1
        gradient = degrees - target
        if value > best.bound:
            best = LagrangianBound(value, penalties=penalties.copy())
            stalled = 0
        else:
            stalled += 1
            if stalled >= STALL_STEPS:
                factor, stalled = factor / 2.0, 0
        norm = float(gradient @ gradient)
        if norm == 0:  # the tree is a path: no penalty moves any more
            if proven_on_path:
                best = LagrangianBound(value, proven=True, penalties=penalties.copy())
            break
        gap = max(upper - value, 1e-9 * max(1.0, abs(upper))) if math.isfinite(upper) \
            else max(1.0, abs(value)) * 0.01
        penalties = penalties + factor * gap / norm * gradient
    best.stats = {"steps": steps, "seconds": time.perf_counter() - started,
                  "step_factor": factor}
    return best
