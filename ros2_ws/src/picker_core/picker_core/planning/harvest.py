"""Harvest manager: the mission's phase machine (Shi §2), pure and clock-free.

Cycle per aisle: survey at the aisle start -> decide the next stop on the fruit map -> drive there -> pick
the window's fruit one by one -> survey -> decide ... ; at the aisle end drive the transfer leg to the
next aisle; after the last aisle DONE. The manager owns the phases, the drive and the robot's state; its
parts each do one job: `survey` (views, and which survey and pose each fruit array belongs to), `stops`
(the decision at rest, repositions), `picks` (order, the outstanding goal, results, retries), `arm_gate`
(when the lift and the chassis may move, from the arm's phase), `status` (counters, planner/status).

Inputs (times `t_s` in seconds of one clock, e.g. ROS time): `on_odom` (base_link pose in map; the odom
frame is taken as the map frame), `on_lift` (lift joint, m), `on_fruits` (one FruitArray, positions in
base_link or map), `on_pick_result`, `on_arm_phase` (arm/servo_state phase), `start`, `stop`. Output:
`step(t_s) -> Command` at the control rate. Open-ended (`open_ended`, a fleet robot): the legs come during
the run (`add_work`: an approach and an aisle handed out by a coordinator); past the last leg the manager
WAITs for more instead of finishing, until `finish`; `abandon` drops work taken away from it.
Perception estimates are the only fruit input; no simulator truth enters here. Tests:
tests/unit/test_planning_harvest.py (closed loop with a kinematic stand-in), test_planning_fleet.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from picker_core.planning.arm_gate import ARM_IDLE_PHASES, ArmGate
from picker_core.planning.chassis import DriveConfig, DriveController
from picker_core.planning.config import PICK_CODES, SOURCES, HarvestConfig, HarvestParams
from picker_core.planning.cruise import Leg, Polyline, Pose2D, wrap_angle
from picker_core.planning.errors import PlanningConfigError, PlanningError
from picker_core.planning.fruit_map import FruitMap, FusionConfig
from picker_core.planning.picks import NOT_AN_ATTEMPT, ArmPrePose, PickQueue, PickRequest, ReachCheck, Reposition
from picker_core.planning.pose_history import PoseHistory
from picker_core.planning.status import Tally, status_document
from picker_core.planning.stop_rule import JointMap
from picker_core.planning.stops import Action, StopPlanner
from picker_core.planning.survey import Surveys, observations
from picker_core.servo.pick_fsm import ARM_PHASES

__all__ = ["ARM_IDLE_PHASES", "NOT_AN_ATTEMPT", "PICK_CODES", "SOURCES", "ArmPrePose", "Command", "HarvestConfig",
           "HarvestManager", "HarvestParams", "Phase", "PickRequest", "ReachCheck"]

MAX_DECISIONS_PER_STEP = 8  # decisions chained within one step (survey done -> plan -> drive), capped
MAX_FRUITS_PER_ARRAY = 256  # a camera view holds a few dozen fruit: an array this long is garbage
ON_LINE_M = 0.05  # a robot this close to the first aisle's line, heading along it, backs up to its start


class Phase(Enum):
    IDLE = "idle"
    DRIVE = "drive"
    SURVEY = "survey"
    PICK = "pick"
    STOPPED = "stopped"
    WAIT = "wait"  # open-ended: every leg driven, waiting for more work
    DONE = "done"


@dataclass(frozen=True)
class Command:
    phase: Phase
    v: float = 0.0  # m/s
    w: float = 0.0  # rad/s
    lift_target: float | None = None  # m, for a survey or a pre-move; None = leave the lift alone
    waist_target: float | None = None  # rad, with lift_target during a pre-move (folded arm); None = leave it
    pick: PickRequest | None = None  # send this goal now (emitted once)
    cancel_pick: bool = False  # cancel the outstanding goal now (emitted once)
    stop_point: Pose2D | None = None  # current drive target (map)
    capture: tuple[str, ...] = ()  # global sources to trigger a frame from now (emitted once per view)


class HarvestManager:
    def __init__(self, legs: Sequence[Leg], config: HarvestConfig | None = None,
                 fusion: FusionConfig | None = None, drive: DriveConfig | None = None,
                 joint_map: JointMap | None = None, reach_check: ReachCheck | None = None,
                 arm_pre_pose: ArmPrePose | None = None, open_ended: bool = False) -> None:
        """`reach_check` is used only with config.reach_check; `joint_map` is needed by pick_order optimised;
        `open_ended`: legs may start empty and come later (add_work)."""
        self.open_ended = open_ended
        if not open_ended and not any(leg.aisle is not None for leg in legs):
            raise PlanningConfigError("the cruise path has no aisle leg")
        self.config = c = config if config is not None else HarvestConfig()
        if c.pick_order == "optimised" and joint_map is None:
            raise PlanningConfigError("pick_order 'optimised' needs a joint map (arm IK)")
        self.legs = list(legs)
        self.fruit_map = FruitMap(fusion)
        self.drive = DriveController(drive)
        self.tally = Tally(phase_time_s={p.value: 0.0 for p in Phase})
        self.arm = ArmGate(c)
        self.survey = Surveys(c, self.tally)
        check = reach_check if c.reach_check else None
        self.stop_planner = StopPlanner(c, self.fruit_map, self.legs, check)
        self.picks = PickQueue(c, self.fruit_map, self.tally, self.stop_planner, joint_map, check, arm_pre_pose)
        self.phase = Phase.IDLE
        self._leg = -1  # index into legs; -1 = the drive from wherever the robot is to the first leg
        self._start_leg: Leg | None = None
        self._pose: Pose2D | None = None
        self._t_odom: float | None = None  # when the latest odom came (the watchdog)
        self._t_pose = 0.0  # when the latest pose was measured (odom stamp)
        self._history = PoseHistory()
        self._lift: float | None = None
        self._waist: float | None = None
        self._t_last: float | None = None
        self._odom_ok = False
        self._needs_begin = False
        self._target_s: float | None = None
        self._picks_on_arrival: list[str] = []
        self._t_drive_start = 0.0
        self._drive_budget_s = math.inf
        self._drive_released = True  # the drive may move (the arm allowed it)
        self._premove: tuple[float, float] | None = None  # (lift m, waist rad) while driving to planned picks
        self._sweeps_this_drive = 0  # surveys taken during the current drive
        self._resume_survey = False  # restored mid-survey (persist.restore): survey again where it stands

    def retune(self, config: HarvestConfig | None = None, fusion: FusionConfig | None = None) -> None:
        """Run-time parameters: `config` / `fusion` replace the ones in use from the next step on. Only their
        `dynamic` fields may differ (time limits, observation ranges, fusion thresholds: every part reads
        them at use); the rest shaped the legs, stops and queue at construction."""
        if config is not None:
            self.config = self.arm.config = self.survey.config = config
            self.stop_planner.config = self.picks.config = config
        if fusion is not None:
            self.fruit_map.config = fusion

    # ------------------------------------------------------------------ state
    @property
    def current_leg(self) -> Leg | None:
        if self._leg == -1:
            return self._start_leg
        return self.legs[self._leg] if 0 <= self._leg < len(self.legs) else None

    @property
    def current_leg_index(self) -> int:
        """Index of the current leg in `legs` (-1: the drive to the first one)."""
        return self._leg

    @property
    def aisle_s(self) -> float | None:
        leg = self.current_leg
        if leg is None or self._pose is None:
            return None
        return leg.line.project(self._pose.x, self._pose.y).s

    @property
    def message(self) -> str:
        return self.tally.message

    @property
    def captures_on_demand(self) -> bool:
        """False once a camera turned out to stream (no capture service): every survey waits for its arrays."""
        return self.survey.on_demand

    @captures_on_demand.setter
    def captures_on_demand(self, value: bool) -> None:
        self.survey.on_demand = value

    # ---- the run's counters (planner/status)
    @property
    def stops(self) -> int:
        return self.tally.stops

    @property
    def surveys(self) -> int:
        return self.tally.surveys

    @property
    def moving_surveys(self) -> int:
        return self.tally.moving_surveys

    @property
    def late_arrays(self) -> int:
        return self.tally.late_arrays

    @property
    def repositions(self) -> int:
        return self.stop_planner.repositions

    @property
    def arm_wait_timeouts(self) -> int:
        return self.arm.timeouts

    @property
    def phase_time_s(self) -> dict[str, float]:
        return self.tally.phase_time_s

    @property
    def failed_by_reason(self) -> dict[str, int]:
        return self.tally.failed_by_reason

    @property
    def attempts_log(self) -> list[tuple[float, str, str, str]]:
        return self.tally.attempts_log

    def pose_at(self, stamp_s: float) -> Pose2D | None:
        """The odom pose at `stamp_s` (linear between samples); None outside the history."""
        return self._history.at(stamp_s)

    def status(self) -> dict[str, object]:
        return status_document(
            phase=self.phase.value, tally=self.tally, leg=self.current_leg, s=self.aisle_s, target_s=self._target_s,
            odom_ok=self._odom_ok, current_fruit=None if self.picks.pending is None else self.picks.pending.fruit_id,
            queue=self.picks.queue, repositions=self.stop_planner.repositions, arm_phase=self.arm.phase,
            arm_wait_timeouts=self.arm.timeouts, fruit_map=self.fruit_map,
            liveness={"arm_lost": self.picks.wait_arm_since is not None, "held_lost": self.picks.held_lost,
                      "arm_losses": sum(self.picks.arm_losses.values()),
                      "refusals": sum(self.picks.refusals.values())})

    # ------------------------------------------------------------------ inputs
    def start(self, t_s: float) -> tuple[bool, str]:
        """planner/start: begin (IDLE) or resume (STOPPED) where the robot stands."""
        if self.phase == Phase.DONE:
            return False, "harvest already complete"
        if self.phase not in (Phase.IDLE, Phase.STOPPED) or self._needs_begin:
            return False, f"already running ({self.phase.value})"
        resumed = self.phase == Phase.STOPPED
        self.phase = Phase.IDLE
        self._needs_begin = True
        self.tally.message = "starting: waiting for odom" if self._t_odom is None else "starting"
        return True, "harvest resumed" if resumed else "harvest started"

    def stop(self, t_s: float) -> tuple[bool, str]:
        """planner/stop: stand still, cancel the outstanding goal; start() resumes."""
        if self._needs_begin:
            self._needs_begin = False
            self.phase = Phase.STOPPED
            self.tally.message = "stopped before starting"
            return True, "harvest stopped"
        if self.phase in (Phase.IDLE, Phase.STOPPED, Phase.DONE):
            return True, f"not running ({self.phase.value})"
        resume, queued = self.picks.interrupt()
        # Fruit still to pick here are picked on resumption, after driving back to this target.
        self._picks_on_arrival = resume + queued + [f for f in self._picks_on_arrival if f not in resume]
        self.drive.halt(t_s)
        self.survey.abort()
        self.phase = Phase.STOPPED
        self.tally.message = "stopped by request"
        return True, "harvest stopped"

    def add_work(self, t_s: float, legs: Sequence[Leg]) -> int:
        """Open-ended: append `legs` (handed-out work); a manager that WAITs drives on at once. Returns the
        index of the first new leg."""
        if not self.open_ended:
            raise PlanningError("add_work needs an open-ended manager")
        if not legs:
            raise PlanningError("add_work needs at least one leg")
        first = len(self.legs)
        self.legs.extend(legs)
        self.stop_planner.legs.extend(legs)
        if self.phase == Phase.WAIT:
            self._enter_leg(t_s, self._leg + 1)
        return first

    def abandon(self, t_s: float, first: int, why: str) -> None:
        """Open-ended: drop the legs from index `first` on (work taken away); a robot working on one of them
        stops there (its outstanding goal cancelled) and WAITs."""
        if not self.open_ended:
            raise PlanningError("abandon needs an open-ended manager")
        if first >= len(self.legs):
            return
        on_dropped = self._leg >= first
        del self.legs[first:]
        del self.stop_planner.legs[first:]
        if on_dropped and self.phase not in (Phase.DONE,):
            self.picks.interrupt()
            self._picks_on_arrival = []
            self.survey.abort()
            self._leg = first - 1
            if self.phase == Phase.STOPPED:
                self._target_s = None
            else:
                self._wait(t_s)
        self.tally.message = why

    def finish(self, t_s: float, why: str) -> None:
        """Open-ended: no more work will come: a WAITing (or stopped) manager is DONE."""
        if self.phase in (Phase.WAIT, Phase.IDLE, Phase.STOPPED):
            self._finish(t_s)
            self.tally.message = why

    def on_odom(self, t_s: float, pose: Pose2D, stamp_s: float | None = None) -> None:
        """`t_s` when received (the odom watchdog), `stamp_s` when measured (None: as received)."""
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
            raise PlanningError(f"odom pose must be finite, got {pose}")
        self._pose = pose
        self._t_odom = t_s
        self._t_pose = t_s if stamp_s is None or not math.isfinite(stamp_s) else stamp_s
        self._history.add(self._t_pose, pose)

    def on_lift(self, t_s: float, lift_m: float, waist_rad: float | None = None) -> None:
        """Lift joint (m) and, when known, the arm's waist (rad): the pick tour starts from them."""
        if math.isfinite(lift_m):
            self._lift = float(lift_m)
        if waist_rad is not None and math.isfinite(waist_rad):
            self._waist = float(waist_rad)

    def on_fruits(self, t_s: float, source: str, stamp_s: float, in_map: bool,
                  positions: NDArray[np.float64], stages: Sequence[int], ripeness: Sequence[float],
                  confidence: Sequence[float], diameter: Sequence[float]) -> int:
        """One FruitArray: used during a survey when taken after its first view settled, and afterwards when
        stamped within a finished survey's capture window (placed with that survey's pose, up to
        late_array_timeout_s later); returns how many detections were ingested."""
        if source not in SOURCES:
            raise PlanningError(f"unknown fruit source {source!r}")
        if source not in self.config.sources or self._pose is None:
            return 0
        placed = self.survey.place(t_s, stamp_s, self.phase == Phase.SURVEY, self._pose, self._history.at)
        if placed is None:
            return 0
        pose, got, late = placed
        n = len(np.asarray(positions, dtype=float).reshape(-1, 3))
        if not (len(stages) == len(ripeness) == len(confidence) == len(diameter) == n):
            raise PlanningError("fruit array fields have different lengths")
        if n > MAX_FRUITS_PER_ARRAY:
            raise PlanningError(f"fruit array of {n} fruit (more than {MAX_FRUITS_PER_ARRAY}): not a camera view")
        obs = observations(self.config, source, pose, in_map, positions, stages, ripeness, confidence, diameter)
        report = self.fruit_map.ingest(t_s, obs)
        got[source] = got.get(source, 0) + 1
        self.tally.late_arrays += int(late)
        return len(report.created) + len(report.updated)

    def on_arm_phase(self, t_s: float, phase: str, fruit_id: str = "") -> None:
        """The arm's latest arm/servo_state: its phase and the fruit of the goal it runs ('' between goals);
        PlanningError for a phase the arm never says."""
        if phase not in ARM_PHASES:
            raise PlanningError(f"unknown arm phase {phase[:40]!r}")
        self.arm.on_phase(phase)
        self.picks.on_arm_report(t_s, phase, fruit_id)

    def goal_sent(self, fruit_id: str, goal_id: str) -> None:
        """The node sent the outstanding goal under this UUID (hex): a restarted planner asks for its result."""
        self.picks.goal_sent(fruit_id, goal_id)

    def goal_accepted(self, t_s: float, fruit_id: str) -> None:
        self.picks.goal_accepted(t_s, fruit_id)

    def on_pick_result(self, t_s: float, fruit_id: str, code: str, message: str, goal_id: str = "") -> None:
        """Result of the goal for `fruit_id`: a Pick result code name, or one of NOT_AN_ATTEMPT. A result of a
        goal given up as lost (`goal_id`) still counts when it is an OK; any other mismatch is a PlanningError."""
        pend = self.picks.pending
        if (pend is None or pend.fruit_id != fruit_id or (goal_id and pend.goal_id and goal_id != pend.goal_id)):
            if goal_id and self.picks.late_result(t_s, goal_id, fruit_id, code, message):
                self.survey.picked_since = True
                return
            self.picks.check_result(fruit_id)
            raise PlanningError(f"pick result of goal {goal_id} for {fruit_id!r}: not the outstanding goal")
        self.arm.on_result(t_s, code == "OK")
        if self.picks.on_result(t_s, fruit_id, code, message) == "OK":
            self.survey.picked_since = True

    # ------------------------------------------------------------------ the control step
    def step(self, t_s: float) -> Command:
        dt = 0.0 if self._t_last is None else max(0.0, t_s - self._t_last)
        self._t_last = t_s
        self.tally.phase_time_s[self.phase.value] += dt
        self._odom_ok = self._t_odom is not None and t_s - self._t_odom <= self.config.odom_timeout_s
        cancel = self.picks.take_cancel()
        self.arm.lost = self.picks.wait_arm_since is not None
        if self._needs_begin and self._odom_ok:
            self._needs_begin = False
            self._begin(t_s)
        if self.phase in (Phase.IDLE, Phase.DONE, Phase.STOPPED, Phase.WAIT):
            return Command(self.phase, cancel_pick=cancel)
        if not self._odom_ok:
            # odom silent: stand still, keep the plan, resume when it returns.
            self.drive.halt(t_s)
            self.tally.message = "odom silent: stopped"
            return Command(self.phase, cancel_pick=cancel)
        v = w = 0.0
        for _ in range(MAX_DECISIONS_PER_STEP):
            if self.phase == Phase.DRIVE:
                self._maybe_sweep_on_the_way(t_s)
                if self.survey.sweep is not None:
                    self.survey.sweep_step(t_s, self._lift, self.aisle_s, lambda: self.arm.ready(t_s))
                v, w, done = self._drive_step(t_s)
                if not done or self.phase != Phase.DRIVE:
                    break
                if self.survey.sweep is not None:  # arrived: the survey taken on the way ends standing
                    v = w = 0.0
                    break
                self._arrived(t_s)
                continue
            if self.phase == Phase.SURVEY:
                if not self._survey_step(t_s):
                    break
                continue
            if self.phase == Phase.PICK:
                if not self._pick_step(t_s):
                    break
                continue
            break
        pick = self.picks.take_request()
        capture = self.survey.take_capture()
        lift = waist = None
        if self.phase == Phase.SURVEY or (self.phase == Phase.DRIVE and self.survey.sweep is not None):
            lift = self.survey.lift_command
        elif self.phase == Phase.DRIVE and self._premove is not None and self._drive_released and self.arm.folded:
            lift, waist = self._premove
        return Command(self.phase, v, w, lift, waist, pick, cancel, self._stop_pose(), capture)

    # ------------------------------------------------------------------ phases
    def _begin(self, t_s: float) -> None:
        """Start or resume: re-drive to the current target, or to the first aisle."""
        assert self._pose is not None
        leg = self.current_leg
        if self._resume_survey and leg is not None and leg.aisle is not None:
            self._resume_survey = False  # it had arrived (and counted the stop) before the restart
            self._start_survey(t_s)
            return
        if self._target_s is not None and leg is not None:
            self._start_drive(t_s, self._target_s, self._picks_on_arrival)  # resume
            return
        if self.open_ended:  # the approach legs of handed-out work lead from wherever the robot stands
            self._enter_leg(t_s, max(self._leg + 1, 0))
            return
        first = self.legs[0].line
        pr = first.project(self._pose.x, self._pose.y)
        on_line = (abs(pr.lateral) <= ON_LINE_M and 0.0 <= pr.s <= first.length
                   and abs(wrap_angle(pr.heading - self._pose.yaw)) <= self.drive.config.rotate_threshold)
        away = math.dist((self._pose.x, self._pose.y), first.start) > self.config.stop_tolerance_m
        if away and not on_line:
            self._leg = -1
            self._start_leg = Leg(Polyline([(self._pose.x, self._pose.y), first.start]), None, "to start")
            self._start_drive(t_s, self._start_leg.line.length, [])
        else:
            self._enter_leg(t_s, 0)

    def _enter_leg(self, t_s: float, index: int) -> None:
        if index >= len(self.legs):
            if self.open_ended:
                self._wait(t_s)
            else:
                self._finish(t_s)
            return
        self._leg = index
        leg = self.legs[index]
        self.survey.last_s = None
        # Drive to the leg's start first (aligns the heading), then the leg itself.
        self._start_drive(t_s, 0.0 if leg.aisle is not None else leg.line.length, [])

    def _wait(self, t_s: float) -> None:
        self.phase = Phase.WAIT
        self._target_s = None
        self.drive.halt(t_s)
        self.tally.message = "every leg driven: waiting for work"

    def _finish(self, t_s: float) -> None:
        for tr in self.fruit_map.tracks():
            if self.fruit_map.pickable(tr):
                self.fruit_map.skip(tr.id, self.stop_planner.never_sent_reason(tr))
        self.phase = Phase.DONE
        self._target_s = None
        self.drive.halt(t_s)
        self.tally.message = "harvest complete"

    def _start_drive(self, t_s: float, target_s: float, picks: list[str], sweep: bool = False) -> None:
        """Drive to `target_s` on the current leg, then pick `picks`; `sweep`: survey on the way."""
        leg = self.current_leg
        assert leg is not None and self._pose is not None
        self._target_s = target_s
        self._picks_on_arrival = list(picks)
        self.drive.set_goal(leg.line, target_s, t_s)
        s_now = leg.line.project(self._pose.x, self._pose.y).s
        self._drive_budget_s = abs(target_s - s_now) / self.drive.config.max_speed + self.config.drive_timeout_margin_s
        self._t_drive_start = t_s
        self._drive_released = False
        self._premove = None
        if picks and self.config.premove_arm:
            self._premove = self.picks.premove(leg, target_s, picks, self._pose, self._lift, self._waist)
        self.survey.sweep = None
        self._sweeps_this_drive = 1 if sweep else 0
        if sweep:
            self.survey.start_sweep(t_s, self._lift)
        self.phase = Phase.DRIVE
        self.tally.message = f"driving to s={target_s:.3f} m on {leg.name}" + (" (survey on the way)" if sweep else "")

    def _maybe_sweep_on_the_way(self, t_s: float) -> None:
        """With max_sweeps_per_drive > 1: start the survey that falls due while the chassis drives on, once it
        passes the survey's point (and the drive has more than the lead left)."""
        c, sv = self.config, self.survey
        if (c.max_sweeps_per_drive <= 1 or sv.sweep is not None or not self._drive_released
                or self._sweeps_this_drive >= c.max_sweeps_per_drive or self._target_s is None):
            return
        s = self.aisle_s
        if s is None or sv.last_s is None or not sv.may_sweep():
            return
        if s >= sv.last_s + c.spacing_m - c.stop_tolerance_m and self._target_s - s > c.moving_survey_lead_m:
            sv.start_sweep(t_s, self._lift)
            self._sweeps_this_drive += 1
            self.tally.message = f"driving to s={self._target_s:.3f} m (survey on the way at s={s:.2f} m)"

    def _drive_step(self, t_s: float) -> tuple[float, float, bool]:
        assert self._pose is not None
        if not self._drive_released:
            if not self.arm.ready(t_s, driving=True):
                self._t_drive_start = t_s  # the drive's time budget starts when it may move
                self.tally.message = "waiting for the arm to stow before driving"
                return 0.0, 0.0, False
            self._drive_released = True
            goal = self.drive.goal
            if goal is not None:
                self.drive.set_goal(goal[0], goal[1], t_s)  # the limiter's clock restarts now
        if t_s - self._t_drive_start > self._drive_budget_s:
            self.drive.halt(t_s)
            self.phase = Phase.STOPPED
            self.tally.message = f"drive timeout after {t_s - self._t_drive_start:.1f} s (stuck?)"
            return 0.0, 0.0, False
        age = t_s - self._t_pose
        # A stamp from another clock (negative or stale age) is not extrapolated.
        cmd = self.drive.step(t_s, self._pose, age if 0.0 <= age <= self.config.odom_timeout_s else 0.0)
        return cmd.v, cmd.w, cmd.arrived

    def _arrived(self, t_s: float) -> None:
        leg = self.current_leg
        assert leg is not None
        if leg.aisle is None:
            self._target_s = None
            self._enter_leg(t_s, self._leg + 1)
            return
        self.tally.stops += 1
        self.picks.queue = self.picks.order(self._picks_on_arrival, self._pose, self._lift, self._waist)
        self._picks_on_arrival = []
        if self.picks.queue:
            self.phase = Phase.PICK
        else:
            self._decide(t_s)

    def _decide(self, t_s: float) -> None:
        """At rest on an aisle: carry out the stop planner's decision."""
        leg = self.current_leg
        assert leg is not None and leg.aisle is not None and self._pose is not None
        s = leg.line.project(self._pose.x, self._pose.y).s
        sv = self.survey
        d = self.stop_planner.decide(leg, self._leg, s, sv.last_s, sv.picked_since, sv.may_sweep())
        if d.action is Action.LOOK_BACK:
            sv.picked_since = False
            sv.last_s = None  # survey on arrival
            self._start_drive(t_s, d.target_s, [])
            self.tally.message = f"looking back {s - d.target_s:.2f} m for fruit the picked ones hid"
        elif d.action is Action.SURVEY:
            self._start_survey(t_s)
        elif d.action is Action.PICK:
            self.picks.queue = self.picks.order(list(d.picks), self._pose, self._lift, self._waist)
            self.phase = Phase.PICK
        elif d.action is Action.DRIVE:
            self._start_drive(t_s, d.target_s, list(d.picks), sweep=d.sweep)
        else:
            self._target_s = None
            self._enter_leg(t_s, self._leg + 1)

    def _start_survey(self, t_s: float) -> None:
        self.survey.start(t_s, self._lift, lambda: self.arm.ready(t_s))
        self.phase = Phase.SURVEY

    def _survey_step(self, t_s: float) -> bool:
        """Advance the survey; True when it finished and a decision was taken."""
        end = self.survey.step(t_s, self._lift, lambda: self.arm.ready(t_s))
        if end is None:
            return False
        sv, early = end
        if not self.survey.finish(sv, early, self._pose):
            # Perception silent: do not drive blind; survey again (the status says why).
            self._start_survey(t_s)
            self.tally.message = f"no fruit arrays from {', '.join(self.config.sources)}: surveying again"
            return False
        leg = self.current_leg
        assert leg is not None and self._pose is not None
        self.survey.last_s = leg.line.project(self._pose.x, self._pose.y).s
        self.tally.message = sv.summary(early)
        self._decide(t_s)
        return True

    def _pick_step(self, t_s: float) -> bool:
        """True when the queue is empty and a decision was taken."""
        assert self._pose is not None
        s_now = self.aisle_s
        out = self.picks.step(t_s, self._pose, self._lift, s_now, self.current_leg)
        if isinstance(out, Reposition):
            assert s_now is not None  # a reposition needs the robot's place on the aisle
            self._start_drive(t_s, s_now + out.shift, list(out.picks))
            self.tally.message = out.message
            return False
        if out:
            self._decide(t_s)
        return out

    def _stop_pose(self) -> Pose2D | None:
        leg = self.current_leg
        if leg is None or self._target_s is None:
            return None
        x, y = leg.line.point_at(self._target_s)
        return Pose2D(x, y, leg.line.heading_at(self._target_s))
