"""The pick queue of a stop: the order, the one goal outstanding, its result, retries and cancels.

Order: Shi's (right A..B, then left D..C, as the stop rule gives it) or the shortest joint-space tour from
where the arm is (`optimised`, needs a joint map). One goal at a time; before it is sent the reach check
(when given) tests it, and a refused fruit goes to the stop planner (left for later, a stop of its own, or
UNREACHABLE). A retryable failure is tried again at once from the same stop, up to the fruit map's
max_attempts; PLANNER_CANCELED, SERVER_UNAVAILABLE and REFUSED (the server would not take the goal) are no
attempt (the latter two retried after server_retry_s). A goal outstanding longer than pick_timeout_s is
cancelled (TIMEOUT).
Liveness: the arm names its goal's fruit in every arm/servo_state. A goal lost with the arm (no answer to
it within goal_accept_timeout_s, servo_state naming another fruit or none for arm_lost_grace_s: a new arm
process, no servo_state at all for arm_silent_timeout_s, a cancel nobody asked for) ends as ARM_LOST: logged,
not counted against max_attempts (max_arm_losses per fruit), and the fruit is tried again once the arm
reports at rest again. A goal lost while the fruit was held (detach, store, release) waits for that report:
an arm whose start-up recovery stored a held fruit (recover_* phases) picked it. A late OK of a lost goal
still counts. Only ripe tracks are ever sent (FruitMap.pickable). Tests: tests/unit/test_planning_harvest.py,
tests/unit/test_planning_liveness.py.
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
from picker_core.servo.pick_fsm import ARM_AT_REST, ARM_HOME, ARM_RECOVER_RELEASE, ARM_RECOVER_STORE, HELD_PHASES

# Results that do not count as an attempt: the planner itself cancelled (stop), the server was absent or would
# not take the goal, or the goal was lost with the arm.
NOT_AN_ATTEMPT = ("PLANNER_CANCELED", "SERVER_UNAVAILABLE", "REFUSED", "ARM_LOST")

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
    goal_id: str = ""  # the action goal's UUID (hex), once the node sent it
    t_accepted: float = math.nan  # when the server accepted it (NaN: not yet)
    t_named: float = math.nan  # latest arm/servo_state naming this fruit
    t_unnamed: float = math.nan  # first servo_state since then naming another fruit or none
    last_phase: str = ""  # the arm's phase in its latest report naming this fruit

    @property
    def accepted(self) -> bool:
        return math.isfinite(self.t_accepted)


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
        self.arm_losses: dict[str, int] = {}  # goals lost with the arm, per fruit
        self.refusals: dict[str, int] = {}  # goals refused by the server, per fruit
        self.lost_goals: dict[str, str] = {}  # goal id -> fruit of every goal given up as lost (late results)
        self.wait_arm_since: float | None = None  # a goal was lost then: send none before the arm is at rest
        self.held_lost: str | None = None  # a fruit whose goal was lost while held, until the arm is back
        self._t_recovery = -math.inf  # latest servo_state of a recovery storing a held fruit
        self._t_held_named = -math.inf  # when the arm last named the goal lost with its fruit held
        self._t_report = -math.inf  # latest arm/servo_state
        self._arm_names_goals = False  # the arm's servo_state names its goal's fruit (arm_servo does)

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
            lost = self.lost_reason(t_s)
            if lost is not None:
                self.lose(t_s, lost)
            return False
        if t_s < self._blocked_until or self.wait_arm_since is not None:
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
        if code == "CANCELED":
            if pend.cancel_reason:
                code = pend.cancel_reason
            else:  # nobody asked for it: the server ended the goal as it went down
                code, message = "ARM_LOST", f"canceled by the server ({message})"
        if code == "ARM_LOST":
            self._lost(t_s, pend, message)
            return None
        if code in NOT_AN_ATTEMPT:
            if code in ("SERVER_UNAVAILABLE", "REFUSED"):
                self._blocked_until = t_s + self.config.server_retry_s
                n = self.refusals[fruit_id] = self.refusals.get(fruit_id, 0) + int(code == "REFUSED")
                if n > self.config.max_refusals:
                    self._fail(t_s, fruit_id, "REJECTED", f"refused {n} times ({message})")
                else:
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

    # ------------------------------------------------------------------ liveness
    def goal_sent(self, fruit_id: str, goal_id: str) -> None:
        """The node sent the outstanding goal with this UUID (hex)."""
        if self.pending is not None and self.pending.fruit_id == fruit_id:
            self.pending.goal_id = goal_id

    def goal_accepted(self, t_s: float, fruit_id: str) -> None:
        if self.pending is not None and self.pending.fruit_id == fruit_id and not self.pending.accepted:
            self.pending.t_accepted = t_s

    def on_arm_report(self, t_s: float, phase: str, fruit_id: str) -> None:
        """One arm/servo_state: its phase and the fruit of the goal it runs ('' between goals)."""
        self._t_report = t_s
        self._arm_names_goals = self._arm_names_goals or bool(fruit_id)
        pend = self.pending
        if pend is not None:
            if fruit_id and fruit_id == pend.fruit_id:
                pend.t_named, pend.t_unnamed, pend.last_phase = t_s, math.nan, phase
            elif not math.isfinite(pend.t_unnamed):
                pend.t_unnamed = t_s
        if phase in (ARM_RECOVER_STORE, ARM_RECOVER_RELEASE):
            self._t_recovery = t_s
        if self.wait_arm_since is None or t_s <= self.wait_arm_since:
            return
        if phase in (ARM_HOME, ARM_AT_REST):
            self._arm_back(t_s)

    def lost_reason(self, t_s: float) -> str | None:
        """Why the outstanding goal is lost with the arm, None while it is not."""
        pend, c = self.pending, self.config
        if pend is None or pend.cancel_reason:
            return None  # a goal being canceled ends with its cancel
        if not pend.accepted:
            if t_s - pend.t_sent > c.goal_accept_timeout_s:
                return f"no answer to the goal within {c.goal_accept_timeout_s:.0f} s"
            return None
        if self._arm_names_goals and math.isfinite(pend.t_unnamed) and t_s - pend.t_unnamed > c.arm_lost_grace_s:
            return f"arm/servo_state no longer names it ({t_s - pend.t_unnamed:.1f} s): the arm restarted"
        silent = t_s - max(self._t_report, pend.t_accepted)
        if math.isfinite(self._t_report) and silent > c.arm_silent_timeout_s:  # an arm without servo_state: no rule
            return f"arm/servo_state silent for {silent:.1f} s"
        return None

    def lose(self, t_s: float, reason: str) -> None:
        """Give the outstanding goal up as lost with the arm."""
        pend = self.pending
        assert pend is not None
        self.pending = None
        self._lost(t_s, pend, reason)

    def _lost(self, t_s: float, pend: Pending, reason: str) -> None:
        if pend.goal_id:
            self.lost_goals[pend.goal_id] = pend.fruit_id
        self.wait_arm_since = t_s
        if pend.last_phase in HELD_PHASES:
            self._t_held_named = pend.t_named
            self.held_lost = pend.fruit_id  # settled when the arm is back: did its recovery store a fruit?
            self.tally.message = f"{pend.fruit_id}: goal lost during {pend.last_phase} ({reason}); waiting for the arm"
            return
        self._arm_lost(t_s, pend.fruit_id, reason)

    def _arm_lost(self, t_s: float, fruit_id: str, reason: str) -> None:
        n = self.arm_losses[fruit_id] = self.arm_losses.get(fruit_id, 0) + 1
        self.tally.attempts_log.append((t_s, fruit_id, "ARM_LOST", reason))
        if n >= self.config.max_arm_losses:
            self._fail(t_s, fruit_id, "ARM_LOST", f"lost with the arm {n} times ({reason})", log=False)
            return
        if fruit_id not in self.queue:
            self.queue.insert(0, fruit_id)
        self.tally.message = f"{fruit_id}: ARM_LOST ({reason}); tried again once the arm is back"

    def _fail(self, t_s: float, fruit_id: str, code: str, message: str, log: bool = True) -> None:
        tr = self.fruit_map[fruit_id]
        if tr.status == TrackStatus.PENDING:
            self.fruit_map.record_attempt(fruit_id, False, f"{code}: {message}", retryable=False)
            self.tally.failed(code)
        if log:
            self.tally.attempts_log.append((t_s, fruit_id, code, message))
        self.tally.message = f"{fruit_id}: {code} ({message})"

    def _arm_back(self, t_s: float) -> None:
        """The arm reports at rest after a loss: settle a fruit lost while held, send goals again."""
        self.wait_arm_since = None
        fid, self.held_lost = self.held_lost, None
        if fid is None or fid not in self.fruit_map or self.fruit_map[fid].status != TrackStatus.PENDING:
            return
        if self._t_recovery > self._t_held_named:  # a recovery stored a held fruit since: this one
            self.fruit_map.record_attempt(fid, True, "OK: stored by the arm's start-up recovery")
            self.tally.attempts_log.append((t_s, fid, "OK", "stored by the arm's start-up recovery"))
            self.tally.message = f"{fid}: stored by the arm's start-up recovery"
        else:
            self._arm_lost(t_s, fid, "the arm came back without the fruit it held")

    def late_result(self, t_s: float, goal_id: str, fruit_id: str, code: str, message: str) -> bool:
        """A result of a goal given up as lost: an OK still picked its fruit. True when it was applied."""
        if self.lost_goals.get(goal_id) != fruit_id or code != "OK" or fruit_id not in self.fruit_map:
            return False
        del self.lost_goals[goal_id]
        if self.pending is not None and self.pending.fruit_id == fruit_id:
            return False  # tried again already: that goal's own result decides
        if self.fruit_map[fruit_id].status != TrackStatus.PENDING:
            return False
        self.fruit_map.record_attempt(fruit_id, True, f"OK: {message} (late result of a lost goal)")
        self.tally.attempts_log.append((t_s, fruit_id, "OK", f"{message} (late result of a lost goal)"))
        self.queue = [f for f in self.queue if f != fruit_id]
        if self.held_lost == fruit_id:
            self.held_lost = None
        return True
