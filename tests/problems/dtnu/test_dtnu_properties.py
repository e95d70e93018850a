"""Property tests on hundreds of generated DTNUs (thesis §6.2.5 generator).

Every leaf backend must reach the same verdict, and every strategy found must pass
the independent validator: an unsound strategy is the worst possible bug.
"""

from __future__ import annotations

import pytest

from maneuver.budget import Budget
from maneuver.plugins.backends.temporal.dispatch import solve_dtn
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.generators import GeneratorConfig, generate_dtnus
from maneuver.problems.dtnu.solvers.rtdc import solve_rtdc
from maneuver.testing import needs_extra

SMALL = GeneratorConfig(controllables=(2, 5), uncontrollables=(1, 2), disjuncts=(1, 3),
                        link_intervals=(1, 2), bounds=(0, 30))
METHODS = ["milp", "sat", "auto"]


def solve(dtnu, method: str, enumeration_limit: int):
    return solve_rtdc(dtnu, Budget(time_limit=5).start(),
                      leaf_solver=lambda dtn, deadline: solve_dtn(dtn, deadline, method),
                      enumeration_limit=enumeration_limit, widen=False)


@pytest.mark.parametrize("chunk", range(4))
def test_backends_agree_and_every_strategy_validates(chunk):
    needs_extra("pysat", "sat")
    dtnus = generate_dtnus(35, seed=1000 + chunk, config=SMALL)
    verdicts = {"controllable": 0, "not_controllable": 0, "unknown": 0}
    for dtnu in dtnus:
        # enumeration_limit=0 sends every disjunctive leaf to the backend under test
        outcomes = {method: solve(dtnu, method, 0) for method in METHODS}
        statuses = {o.status for o in outcomes.values() if o.status != "unknown"}
        assert len(statuses) <= 1, (dtnu, {m: o.status for m, o in outcomes.items()})
        for outcome in outcomes.values():
            verdicts[outcome.status] += 1
            if outcome.strategy is not None:
                report = validate_strategy(dtnu, outcome.strategy, samples=20)
                assert report.ok, (dtnu, report.failures[:1])
    assert verdicts["controllable"] >= 6 and verdicts["not_controllable"] >= 6, verdicts
