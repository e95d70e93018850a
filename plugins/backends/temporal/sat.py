"""DTNs by lazy SAT modulo difference logic, with python-sat (thesis §6.2.2.1).

One boolean per disjunct and one clause per disjunction; then a loop (the lazy
"offline" scheme of SMT solvers): the SAT solver proposes a model, one true disjunct
per disjunction is taken, the resulting STN is checked exactly (:mod:`.stn`), and a
negative cycle becomes the learned clause "not all of these disjuncts together".
Each clause is valid (the cycle's differences are jointly infeasible) and excludes
the current choice, so the loop ends: feasible with an exact schedule, or
infeasible when the clauses are unsatisfiable.

python-sat is optional (extra ``sat``) and imported only when a solve runs.
"""

from __future__ import annotations

import importlib.util
from typing import Any

from maneuver.budget import Deadline
from maneuver.plugins.backends.quiet import native_output_silenced
from maneuver.plugins.backends.temporal.leaves import prepare_leaf
from maneuver.plugins.backends.temporal.model import DTN, DTNSolution
from maneuver.plugins.backends.temporal.plugin import SAT_EXTRA, SAT_MODULES

REQUIRED_MODULES: tuple[str, ...] = SAT_MODULES
"""Modules this backend imports (checked with :func:`importlib.util.find_spec`)."""

EXTRA = SAT_EXTRA
"""The extra that installs them: ``pip install 'maneuver[sat]'``."""

SOLVERS: tuple[str, ...] = ("glucose4", "glucose42", "cadical195", "minisat22", "maplechrono")
"""SAT solvers of python-sat that this backend accepts (all incremental)."""

CONFLICT_SLICE = 20_000
"""Conflicts per SAT call between two looks at the deadline."""


def available() -> bool:
    """Whether python-sat can be imported here."""
    return importlib.util.find_spec("pysat") is not None


def require() -> None:
    """Raise ``ImportError`` with the install hint when python-sat is missing."""
    if not available():
        raise ImportError("the DTN SAT backend needs python-sat: pip install 'maneuver[sat]'")


def solve_dtn_sat(dtn: DTN, deadline: Deadline | None = None, *,
                  solver: str = "glucose4") -> DTNSolution:
    """Solve ``dtn`` by lazy SAT over difference logic; ``feasible`` is ``None`` when
    ``deadline`` expires first (the deadline is polled between SAT slices)."""
    if solver not in SOLVERS:
        raise ValueError(f"unknown SAT solver {solver!r}; known: {', '.join(SOLVERS)}")
    deadline = deadline or Deadline()
    stats: dict[str, Any] = {"method": "sat", "sat_calls": 0, "stn_checks": 0,
                             "learned_clauses": 0}
    require()
    prepared, potential, settled = prepare_leaf(dtn, stats, deadline)
    if settled is not None:
        return settled
    assert prepared is not None and potential is not None
    from pysat.solvers import Solver

    pool = prepared.pool
    # the SAT library is native code: nothing it may print reaches stdout/stderr.
    with native_output_silenced(), Solver(name=solver) as sat:
        for group in prepared.groups:
            sat.add_clause([pool_index + 1 for pool_index, _ in group])
        while True:
            if deadline.expired():
                return DTNSolution(None, stats=stats)
            sat.conf_budget(CONFLICT_SLICE)
            stats["sat_calls"] += 1
            answer = sat.solve_limited()
            if answer is None:
                continue
            if not answer:
                return DTNSolution(False, stats=stats)
            model = sat.get_model()
            truth = [False] * (len(pool.differences) + 1)
            for literal in model:
                if literal > 0 and literal <= len(pool.differences):
                    truth[literal] = True
            members = [next(p for p, _ in group if truth[p + 1]) for group in prepared.groups]
            stats["stn_checks"] += 1
            found, cycle = pool.check(members, list(potential))
            if found is not None:
                return prepared.finish(members, found, stats)
            assert cycle is not None
            sat.add_clause([-(p + 1) for p in cycle])
            stats["learned_clauses"] += 1
