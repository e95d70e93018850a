"""The validator inside a solve honours the solve's budget, with a floor of replays."""

from __future__ import annotations

from maneuver.budget import Budget
from maneuver.problems.dtnu.execution.strategy_validator import validate_strategy
from maneuver.problems.dtnu.scenarios.perroquet import perroquet
from maneuver.problems.dtnu.status import DtnuStatus
from maneuver.problems.dtnu.strategies.tree import StrategyNode
from maneuver.stack import load_stack


def test_a_tight_budget_stops_validation_after_the_minimum(pm, tmp_path):
    """10,000 random walks and as many draws on 20 pairs take seconds: half a second of
    budget stops them (after the minimum of 64 realizations)."""
    dtnu = perroquet(20, 10, 25, 65, 40, 40)
    path = tmp_path / "stack.toml"
    path.write_text('problem = "dtnu"\n[solver]\nname = "rtdc"\nvalidation_samples = 10000\n'
                    'validation_grace = 0.001\n[backend]\nname = "dtn_auto"\n',
                    encoding="utf-8")
    stack = load_stack(path, host=pm)
    result = stack.solve(dtnu, Budget(time_limit=0.5))
    assert result.status == DtnuStatus.CONTROLLABLE
    stats = result.stats
    assert stats["validation_stopped_by_deadline"] is True
    assert stats["validated_realizations"] >= 64
    strategy = StrategyNode.from_json_dag(result.solution["strategy"])
    assert validate_strategy(dtnu, strategy, samples=20).ok


def test_without_a_time_limit_validation_runs_in_full(pm):
    dtnu = perroquet(3, 10, 25, 65, 40, 40)
    result = load_stack("dtnu/ts", host=pm).solve(dtnu)
    assert result.stats["validation_stopped_by_deadline"] is False
    assert result.stats["validation_exhaustive"] is True


def test_an_expired_deadline_still_replays_the_minimum():
    dtnu = perroquet(5, 10, 25, 65, 40, 40)
    strategy = load_stack("dtnu/ts").solve(dtnu).solution["strategy"]
    expired = Budget(time_limit=1e-9).start()
    report = validate_strategy(dtnu, StrategyNode.from_json_dag(strategy), deadline=expired,
                               minimum=10)
    assert report.stopped_by_deadline and report.checked >= 10 and report.ok
