"""What the harvest has done so far and says now: counters, the attempt log, and the planner/status document.

`Tally` is written by the manager and its parts (survey, picks); `status_document` is the JSON object the
node publishes on planner/status (keys are a contract with picker_eval and the graph tests).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from picker_core.planning.cruise import Leg
from picker_core.planning.fruit_map import FruitMap, TrackStatus


@dataclass
class Tally:
    message: str = "waiting for start"  # the latest decision or event, for people
    stops: int = 0  # aisle stops reached
    surveys: int = 0  # surveys started (at rest and while driving)
    moving_surveys: int = 0  # of which taken while driving
    late_arrays: int = 0  # arrays fused after their survey's decision
    phase_time_s: dict[str, float] = field(default_factory=dict)  # time spent in each phase
    failed_by_reason: dict[str, int] = field(default_factory=dict)  # failed tracks by their last code
    attempts_log: list[tuple[float, str, str, str]] = field(default_factory=list)  # (t, fruit, code, message)

    def failed(self, code: str) -> None:
        self.failed_by_reason[code] = self.failed_by_reason.get(code, 0) + 1


def status_document(*, phase: str, tally: Tally, leg: Leg | None, s: float | None, target_s: float | None,
                    odom_ok: bool, current_fruit: str | None, queue: list[str], repositions: int,
                    arm_phase: str | None, arm_wait_timeouts: int, fruit_map: FruitMap) -> dict[str, object]:
    """The planner/status object (without its stamp, which the node adds)."""
    counts = fruit_map.counts()
    total = sum(tally.phase_time_s.values())
    return {
        "phase": phase,
        "message": tally.message,
        "leg": None if leg is None else leg.name,
        "aisle": None if leg is None else leg.aisle,
        "s": s,
        "target_s": target_s,
        "odom_ok": odom_ok,
        "current_fruit": current_fruit,
        "queue": list(queue),
        "stops": tally.stops,
        "surveys": tally.surveys,
        "moving_surveys": tally.moving_surveys,
        "repositions": repositions,
        "late_arrays": tally.late_arrays,
        "arm_phase": arm_phase,
        "arm_wait_timeouts": arm_wait_timeouts,
        "tracks": counts["tracks"],
        "ripe_seen": counts["ripe_seen"],
        "unripe_seen": counts["unripe_seen"],
        "picked": counts[TrackStatus.PICKED.value],
        "failed": counts[TrackStatus.FAILED.value],
        "skipped": counts[TrackStatus.SKIPPED.value],
        "pending_ripe": sum(1 for tr in fruit_map.tracks() if fruit_map.pickable(tr)),
        "attempts": len(tally.attempts_log),
        "failed_by_reason": dict(tally.failed_by_reason),
        "phase_time_s": {k: round(v, 3) for k, v in tally.phase_time_s.items()},
        "driving_share": (tally.phase_time_s["drive"] / total) if total > 0 else 0.0,
    }
