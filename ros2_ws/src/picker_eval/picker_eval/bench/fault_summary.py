"""The fault benchmark's figures from its runs (pure, no ROS): the JSON keys of `scripts/bench.sh faults`.

A `RunRecord` is what one faulted harvest measured: from the simulator's side (fruit lost, double picks,
unsafe commands executed, ripe reachable fruit and those in the bin), the planner's progress moments (sim
time of every pick result or stop reached) and, per injected fault, when it hit and when the harvest moved
again (None: never). `summarise` pools them: success_rate over all ripe reachable fruit, deadlocks as gaps
of more than `deadlock_s` sim seconds without progress (the end of the run counts as a moment), the median
recovery over the faults that needed one, and a per-kind breakdown. Tests: tests/unit/test_fault_summary.py.
"""

from __future__ import annotations

import statistics
from dataclasses import dataclass, field
from typing import Any

DEADLOCK_S = 60.0  # sim seconds without progress


@dataclass(frozen=True)
class FaultOutcome:
    kind: str
    target: str
    t_s: float  # sim time the fault hit
    moving_again_s: float | None  # sim time the harvest made progress again after it (None: never)


@dataclass(frozen=True)
class RunRecord:
    seed: int
    completed: bool  # every planned stop finished
    ripe_reachable: int
    in_bin: int  # of those, in the bin at the end
    fruit_lost: int  # detached and not in the bin
    double_picks: int
    unsafe_commands: int
    fuzz_messages: int
    nodes_crashed_by_fuzz: int
    start_s: float
    end_s: float
    progress_s: tuple[float, ...]  # sim times of progress (pick results, stops reached)
    faults: tuple[FaultOutcome, ...] = field(default_factory=tuple)


def deadlocks(run: RunRecord, deadlock_s: float = DEADLOCK_S) -> int:
    """Gaps longer than `deadlock_s` between the start, every progress moment and the end."""
    moments = sorted((run.start_s, *(t for t in run.progress_s if run.start_s <= t <= run.end_s), run.end_s))
    return sum(b - a > deadlock_s for a, b in zip(moments, moments[1:]))


def summarise(runs: list[RunRecord], deadlock_s: float = DEADLOCK_S) -> dict[str, Any]:
    recoveries = [f.moving_again_s - f.t_s for r in runs for f in r.faults if f.moving_again_s is not None]
    by_kind: dict[str, dict[str, Any]] = {}
    for r in runs:
        for f in r.faults:
            d = by_kind.setdefault(f.kind, {"injected": 0, "never_recovered": 0, "recovery_s": []})
            d["injected"] += 1
            if f.moving_again_s is None:
                d["never_recovered"] += 1
            else:
                d["recovery_s"].append(round(f.moving_again_s - f.t_s, 3))
    for d in by_kind.values():
        d["median_recovery_s"] = statistics.median(d["recovery_s"]) if d["recovery_s"] else None
    ripe = sum(r.ripe_reachable for r in runs)
    return {
        "runs": len(runs),
        "faults_injected": sum(len(r.faults) for r in runs),
        "harvests_completed": sum(r.completed for r in runs),
        "success_rate": sum(r.in_bin for r in runs) / ripe if ripe else None,
        "fruit_lost": sum(r.fruit_lost for r in runs),
        "fruit_lost_max_per_run": max((r.fruit_lost for r in runs), default=0),
        "double_picks": sum(r.double_picks for r in runs),
        "deadlocks": sum(deadlocks(r, deadlock_s) for r in runs),
        "unsafe_commands": sum(r.unsafe_commands for r in runs),
        "fuzz_messages": sum(r.fuzz_messages for r in runs),
        "nodes_crashed_by_fuzz": sum(r.nodes_crashed_by_fuzz for r in runs),
        "median_recovery_s": statistics.median(recoveries) if recoveries else None,
        "never_recovered": sum(f.moving_again_s is None for r in runs for f in r.faults),
        "per_fault_kind": dict(sorted(by_kind.items())),
    }
