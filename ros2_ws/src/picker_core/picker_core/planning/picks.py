"""The pick queue of a stop: the order, the one goal outstanding, its result, retries and cancels.

Order: Shi's (right A..B, then left D..C, as the stop rule gives it) or the shortest joint-space tour from
where the arm is (`optimised`, needs a joint map). One goal at a time; before it is sent the reach check
(when given) tests it, and a refused fruit goes to the stop planner (left for later, a stop of its own, or
UNREACHABLE). A retryable failure is tried again at once from the same stop, up to the fruit map's
max_attempts; PLANNER_CANCELED and SERVER_UNAVAILABLE are no attempt (the latter retried after
server_retry_s). A goal outstanding longer than pick_timeout_s is cancelled (TIMEOUT).
Only ripe tracks are ever sent (FruitMap.pickable). Tests: tests/unit/test_planning_harvest.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from picker_core.planning.config import PICK_CODES, HarvestConfig
from picker_core.planning.cruise import Leg, Pose2D
from picker_core.planning.errors import PlanningError
from picker_core.planning.fruit_map import RIPE, FruitMap, TrackStatus
from picker_core.planning.status import Tally
from picker_core.planning.stop_rule import JointMap, choose_lift, optimised_order
from picker_core.planning.stops import Relocation, StopPlanner

# Results that do not count as an attempt: the planner itself cancelled (stop), or the server was absent.
NOT_AN_ATTEMPT = ("PLANNER_CANCELED", "SERVER_UNAVAILABLE")

ReachCheck = Callable[[NDArray[np.float64]], "str | None"]
# base_link target -> the joint vector the arm will pre-position to (lift, waist, ...), None if unreachable
ArmPrePose = Callable[[NDArray[np.float64]], "NDArray[np.float64] | None"]


@dataclass(frozen=True)
class PickRequest:
    fruit_id: str
    position_base: tuple[float, float, float]  # base_link at the current pose (m)
    lift_hint: float | None  # lift (m) that centres the fruit in the pick box (Shi eq. 7)
    diameter: float
    ripeness: float
    confidence: float
    source: str
    attempt: int  # 1-based


@dataclass
class Pending:
    fruit_id: str
    t_sent: float
    cancel_reason: str = ""  # set when the planner cancels (stop or timeout)
    cancel_sent: bool = False


@dataclass(frozen=True)
class Reposition:
    """Drive `shift` m along the aisle, then pick `picks` (the refused fruit first)."""

    shift: float
    picks: tuple[str, ...]
    message: str


def in_base(position: NDArray[np.float64], pose: Pose2D) -> NDArray[np.float64]:
    """A map position in base_link of `pose`."""
    dx, dy = float(position[0]) - pose.x, float(position[1]) - pose.y
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    return np.array([c * dx + s * dy, -s * dx + c * dy, float(position[2])])


class PickQueue:
    def __init__(self, config: HarvestConfig, fruit_map: FruitMap, tally: Tally, stops: StopPlanner,
                 joint_map: JointMap | None, reach_check: ReachCheck | None, arm_pre_pose: ArmPrePose | None) -> None:
        self.config = config
        self.fruit_map = fruit_map
        self.tally = tally
        self.stops = stops
        self.joint_map = joint_map
        self.reach_check = reach_check
        self.arm_pre_pose = arm_pre_pose
        self.queue: list[str] = []
        self.pending: Pending | None = None
        self._blocked_until = 0.0
        self._request: PickRequest | None = None

    def take_request(self) -> PickRequest | None:
        """The goal to send now (once)."""
        req, self._request = self._request, None
        return req

    def take_cancel(self) -> bool:
        """Whether to cancel the outstanding goal now (once per cancel)."""
        pend = self.pending
        if pend is not None and pend.cancel_reason and not pend.cancel_sent:
            pend.cancel_sent = True
            return True
        return False

    def interrupt(self) -> tuple[list[str], list[str]]:
        """planner/stop: cancel the outstanding goal; (its fruit, the queue), the queue emptied."""
        pend = self.pending
        resume = [] if pend is None else [pend.fruit_id]
        if pend is not None and not pend.cancel_reason:
            pend.cancel_reason = "PLANNER_CANCELED"
        queued, self.queue = self.queue, []
        return resume, queued

    def order(self, ids: list[str], robot: Pose2D | None, lift: float | None, waist: float | None,
              pose: Pose2D | None = None) -> list[str]:
        """Pick order of `ids` from `pose` (default: `robot`, where the robot is; lift and waist: the arm's)."""
        if self.config.pick_order == "shi" or len(ids) < 2:
            return ids
        assert self.joint_map is not None and robot is not None
        at = pose if pose is not None else robot
        configs: list[NDArray[np.float64]] = []
        reachable: list[str] = []
        unreachable: list[str] = []
        for fid in ids:
            q = self.joint_map(in_base(self.fruit_map[fid].position, at))
            if q is None:
                unreachable.append(fid)
            else:
                reachable.append(fid)
                configs.append(np.asarray(q, dtype=float))
        via = np.asarray(self.config.arm_via, dtype=float) if self.config.arm_via else None
        start = np.asarray(self.config.arm_start, dtype=float)
        if lift is not None:
            start[0] = lift  # the tour starts where the arm is: a side switch costs ~3 s of waist travel
        if waist is not None:
            start[1] = waist
        idx = optimised_order(configs, start, np.asarray(self.config.joint_max_speed), via)
        # Unreachable ones go last: the reach check before sending records why.
        return [reachable[i] for i in idx] + unreachable

    def premove(self, leg: Leg, target_s: float, ids: list[str], robot: Pose2D | None, lift: float | None,
                waist: float | None) -> tuple[float, float] | None:
        """(lift m, waist rad) of the first pick's pre-position at the stop at `target_s` (None: unknown)."""
        if self.arm_pre_pose is None:
            return None
        x, y = leg.line.point_at(target_s)
        at_stop = Pose2D(x, y, leg.line.heading_at(target_s))
        ids = [f for f in ids if f in self.fruit_map]
        if not ids:
            return None
        first = self.order(ids, robot, lift, waist, at_stop)[0]
        q = self.arm_pre_pose(in_base(self.fruit_map[first].position, at_stop))
        if q is None or len(q) < 2 or not all(math.isfinite(float(v)) for v in q[:2]):
            return None
        lo, hi = self.config.lift_range
        return min(hi, max(lo, float(q[0]))), float(q[1])

    def step(self, t_s: float, pose: Pose2D, lift: float | None, s_now: float | None,
             leg: Leg | None) -> bool | Reposition:
        """Send the next goal when none is outstanding. True when the queue is empty (decide what next),
        a Reposition when the next fruit needs a stop of its own, else False."""
        c = self.config
        if self.pending is not None:
            if t_s - self.pending.t_sent > c.pick_timeout_s and not self.pending.cancel_reason:
                self.pending.cancel_reason = "TIMEOUT"
            return False
        if t_s < self._blocked_until:
            return False
        while self.queue:
            fid = self.queue.pop(0)
            tr = self.fruit_map[fid]
            if not self.fruit_map.pickable(tr):
                continue
            p_base = in_base(tr.position, pose)
            if self.reach_check is not None:
                why = self.reach_check(p_base)
                if why is not None:
                    where, shift = self.stops.relocate(fid, p_base, s_now, leg)
                    if where is Relocation.DEFER:
                        self.tally.message = f"{fid}: not reachable from this stop ({why}); left for the next one"
                        continue
                    if where is Relocation.SHIFT:
                        rest = [f for f in self.queue if f != fid]
                        self.queue = []
                        why_moving = f"{fid}: not reachable from this stop ({why}); moving {shift:+.2f} m to pick it"
                        return Reposition(shift, (fid, *rest), why_moving)
                    self.fruit_map.record_attempt(fid, False, f"UNREACHABLE: {why}", retryable=False)
                    self.tally.failed("UNREACHABLE")
                    self.tally.attempts_log.append((t_s, fid, "UNREACHABLE", f"not sent: {why}"))
                    continue
            az = c.arm_base_in_base_link[2]
            lift_hint = choose_lift(float(p_base[2]) - az, c.box, c.lift_range, lift, c.lift_keep_band_m)
            self.pending = Pending(fid, t_s)
            self._request = PickRequest(
                fruit_id=fid, position_base=(float(p_base[0]), float(p_base[1]), float(p_base[2])),
                lift_hint=lift_hint, diameter=tr.diameter, ripeness=tr.ripeness, confidence=tr.confidence,
                source="+".join(sorted(tr.sources)), attempt=tr.attempts + 1,
            )
            assert tr.stage == RIPE  # pickable() guarantees it; unripe fruit are never sent
            self.tally.message = f"picking {fid} (attempt {tr.attempts + 1})"
            return False
        return True

    def check_result(self, fruit_id: str) -> None:
        """PlanningError unless `fruit_id` is the outstanding goal's."""
        pend = self.pending
        if pend is None or pend.fruit_id != fruit_id:
            raise PlanningError(f"pick result for {fruit_id!r} but the outstanding goal is "
                                f"{None if pend is None else pend.fruit_id!r}")

    def on_result(self, t_s: float, fruit_id: str, code: str, message: str) -> str | None:
        """Result of the outstanding goal (a Pick result code name, or one of NOT_AN_ATTEMPT); returns the
        attempt's code (None: no attempt)."""
        self.check_result(fruit_id)
        pend = self.pending
        assert pend is not None
        self.pending = None
        if code == "CANCELED" and pend.cancel_reason:
            code = pend.cancel_reason
        if code in NOT_AN_ATTEMPT:
            if code == "SERVER_UNAVAILABLE":
                self._blocked_until = t_s + self.config.server_retry_s
                self.queue.insert(0, fruit_id)
            self.tally.message = f"{fruit_id}: {code} ({message})"
            return None
        if code not in PICK_CODES:
            raise PlanningError(f"unknown pick result code {code!r}")
        self.tally.attempts_log.append((t_s, fruit_id, code, message))
        status = self.fruit_map.record_attempt(fruit_id, code == "OK", f"{code}: {message}",
                                               retryable=code in self.config.retry_codes)
        if status == TrackStatus.PENDING:
            self.queue.insert(0, fruit_id)  # retry at once, from the same stop
        elif status == TrackStatus.FAILED:
            self.tally.failed(code)
        self.tally.message = f"{fruit_id}: {code} ({message})"
        return code
