"""The fault benchmark's figures: pooled success, deadlocks as long gaps, recoveries per fault kind."""

from __future__ import annotations

import pytest
from picker_eval.bench.fault_summary import FaultOutcome, RunRecord, deadlocks, summarise


def run(seed: int, progress: tuple[float, ...], faults: tuple[FaultOutcome, ...], **kw) -> RunRecord:  # noqa: ANN003
    base = dict(completed=True, ripe_reachable=10, in_bin=9, fruit_lost=0, double_picks=0, unsafe_commands=0,
                fuzz_messages=5000, nodes_crashed_by_fuzz=0, start_s=0.0, end_s=300.0)
    return RunRecord(seed=seed, progress_s=progress, faults=faults, **{**base, **kw})


def test_deadlocks_are_gaps_without_progress_including_the_start_and_the_end() -> None:
    assert deadlocks(run(0, (50.0, 100.0, 150.0, 200.0, 250.0), ())) == 0
    assert deadlocks(run(0, (30.0, 100.0, 250.0), ())) == 2  # 30 -> 100 and 100 -> 250
    assert deadlocks(run(0, (), ())) == 1  # nothing for 300 s
    assert deadlocks(run(0, (10.0, 200.0), ()), deadlock_s=200.0) == 0


def test_summary_pools_runs_and_breaks_faults_down_by_kind() -> None:
    a = run(0, tuple(range(0, 300, 30)), (FaultOutcome("sigkill", "arm_servo", 40.0, 46.0),
                                          FaultOutcome("stall", "gripper", 90.0, 92.0)), fruit_lost=1)
    b = run(1, tuple(range(0, 300, 30)), (FaultOutcome("sigkill", "chassis_planner", 40.0, 52.0),
                                          FaultOutcome("sigterm", "recorder", 100.0, None)),
            in_bin=10, completed=False, unsafe_commands=2)
    s = summarise([a, b])
    assert s["runs"] == 2 and s["faults_injected"] == 4 and s["harvests_completed"] == 1
    assert s["success_rate"] == pytest.approx(19 / 20) and s["fruit_lost"] == 1 and s["fruit_lost_max_per_run"] == 1
    assert s["unsafe_commands"] == 2 and s["fuzz_messages"] == 10000 and s["deadlocks"] == 0
    assert s["median_recovery_s"] == pytest.approx(6.0) and s["never_recovered"] == 1  # of 2, 6 and 12 s
    kill = s["per_fault_kind"]["sigkill"]
    assert kill["injected"] == 2 and kill["median_recovery_s"] == pytest.approx(9.0)
    assert s["per_fault_kind"]["sigterm"] == {"injected": 1, "never_recovered": 1, "recovery_s": [],
                                              "median_recovery_s": None}
    assert summarise([])["success_rate"] is None
