"""Harvest manager: the mission state machine of the chassis planner (Shi §2), pure and clock-free.

Cycle per aisle: survey at the aisle start (lift sweep so the stereo camera on the lift platform sees every
fruit height ahead; one capture for the fixed camera) -> plan the next stop with Shi's rule on the fruit
map -> drive there (never further than `survey_spacing_m` past the last survey, so the surveys' reliable
views overlap) -> pick the window's fruit one by one -> survey -> plan ... ; at the aisle end drive the
transfer leg to the next aisle; after the last aisle DONE. With `survey_while_driving` the surveys after an
aisle's first are lift sweeps during the next drive (views captured as the lift passes each height, arrays
placed with the odom pose at their stamp, `pose_at`).

Inputs (times `t_s` in seconds of one clock, e.g. ROS time): `on_odom` (base_link pose in map; the odom
frame is taken as the map frame), `on_lift` (lift joint, m), `on_fruits` (one FruitArray, positions in
base_link or map), `on_pick_result`, `on_arm_phase` (arm/servo_state phase), `start`, `stop`. Output:
`step(t_s) -> Command` at the control rate.
The arm may end a pick over the bin and stow itself afterwards (arm_servo `stow_after_pick`): the lift is
moved (survey, pre-move) only once it says "idle"; a drive may start while it stows after a successful pick
(the arm moves above the robot), not after a failed one (the arm may still be in the canopy).
Perception estimates are the only fruit input; no simulator truth enters here.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from picker_core.planning.chassis import DriveConfig, DriveController
from picker_core.planning.cruise import Leg, Polyline, Pose2D, wrap_angle
from picker_core.planning.errors import PlanningConfigError, PlanningError
from picker_core.planning.fruit_map import RIPE, FruitMap, FusionConfig, Observation, Track, TrackStatus
from picker_core.planning.stop_rule import (
    Candidate,
    JointMap,
    PickBox,
    choose_lift,
    lift_interval,
    optimised_order,
    plan_next_stop,
    window_at,
)
from picker_core.servo.pick_fsm import ARM_AT_REST, ARM_HOME, ARM_STOWING

SOURCES = ("stereo", "fixed")
PICK_CODES = ("OK", "UNREACHABLE", "LOST_TARGET", "TIMEOUT", "GRIP_FAILED", "DROPPED", "CANCELED", "REJECTED")
# Results that do not count as an attempt: the planner itself cancelled (stop), or the server was absent.
NOT_AN_ATTEMPT = ("PLANNER_CANCELED", "SERVER_UNAVAILABLE")
# A fruit the arm cannot reach from a stop is left for the next one only if that stop can bring it this much
# closer to the pick box's rear edge (m).
DEFER_MIN_AHEAD_M = 0.05
MAX_DECISIONS_PER_STEP = 8  # decide() chains (survey done -> plan -> drive) within one step, capped
ON_LINE_M = 0.05  # a robot this close to the first aisle's line, heading along it, backs up to its start
POSE_HISTORY = 2000  # odom samples kept for placing arrays of views taken while driving (40 s at 50 Hz)
POSE_EXTRAPOLATE_S = 0.1  # an array stamped this far past the newest odom sample takes that sample
# Arrays stamped up to this long after a capture request taken while driving belong to it (the simulator
# renders at its next tick; there is no other capture in between).
MOVING_CAPTURE_WINDOW_S = 0.25

ReachCheck = Callable[[NDArray[np.float64]], "str | None"]
# base_link target -> the joint vector the arm will pre-position to (lift, waist, ...), None if unreachable
ArmPrePose = Callable[[NDArray[np.float64]], "NDArray[np.float64] | None"]
ARM_IDLE_PHASES = (ARM_HOME, ARM_AT_REST)  # arm/servo_state phases of an arm at rest (done: also an arm
# that retreats inside its Pick)


class Phase(Enum):
    IDLE = "idle"
    DRIVE = "drive"
    SURVEY = "survey"
    PICK = "pick"
    STOPPED = "stopped"
    DONE = "done"


@dataclass(frozen=True)
class HarvestConfig:
    box: PickBox = PickBox()
    lift_range: tuple[float, float] = (0.0, 1.2)  # m
    arm_base_in_base_link: tuple[float, float, float] = (0.0, 0.0, 0.15)  # at lift = 0 (robot.yaml)
    survey_lifts: tuple[float, ...] = (0.35, 0.80, 1.20)  # m; stereo camera at 0.15 + lift
    sources: tuple[str, ...] = ("stereo",)  # global sources to wait for (global_source)
    lift_sources: tuple[str, ...] = ("stereo",)  # sources whose camera rides on the lift platform
    # Camera position in base_link (m) of the sources whose depth comes from a size prior along the viewing
    # ray (the fixed camera, robot.yaml): their detections are fused with that ray (picker_core.planning.
    # fruit_map); sources not listed have an isotropic error.
    ray_origins_in_base_link: tuple[tuple[str, tuple[float, float, float]], ...] = ()
    survey_spacing_m: float = 0.75  # max travel between two surveys
    # ... when the fixed camera is a source: one view per survey, size-prior depth, so its fruit need more views
    # (citrus seed 0, 2026-12-17: 0.733 at 1.1 m, 0.80 at 0.75 m, one run each).
    fixed_survey_spacing_m: float = 0.75
    # After fruit were picked at a stop, drive back this far and survey again: the forward-looking camera
    # could not see fruit hidden behind the picked ones (0 = never). At most max_look_backs per stop.
    look_back_m: float = 0.0
    max_look_backs: int = 1
    # A fruit the arm cannot reach from its stop (and that no later stop brings to the box's rear edge) gets
    # one stop of its own, at most this far along the aisle, where the reach check passes and still passes
    # reposition_margin_m short of it: low fruit close to the row are out of reach inside the box (elbow limit
    # with a horizontal approach) but reachable from 0.24 m behind or ahead of the arm base. 0 = off.
    reposition_max_m: float = 0.30
    reposition_margin_m: float = 0.02
    max_observation_range_m: float = 2.6  # ignore detections farther ahead of the arm base (m)
    stereo_max_observation_range_m: float = 3.0  # the same for the stereo pair (see chassis_planner.yaml)
    lateral_slack_m: float = 0.03  # accept fruit this far outside the box's |y| range (estimate error)
    # Plan windows on the pick box shrunk by this much in x at both ends, so that a fruit that Shi's rule
    # puts exactly on the box edge (A at start) stays inside it despite estimate and stop errors.
    window_margin_m: float = 0.02
    lift_tolerance_m: float = 0.01
    lift_settle_s: float = 0.3
    lift_timeout_s: float = 6.0
    survey_timeout_s: float = 4.0  # after the last capture, waiting for the survey's arrays
    # After a capture request the lift moves on to the next view once this much sim time has passed (the
    # simulator renders at its next tick; perception ranges each frame with /tf at its stamp, so the
    # detections do not have to be back before the lift moves: they are collected after the last view).
    capture_hold_s: float = 0.1
    # Views between a survey's first and last are captured as the lift passes them, without stopping (one
    # continuous move to the last height): the cameras render at the request's tick and perception looks /tf up
    # at the image stamp, so the view is placed right. For a camera that blurs or whose frames are not
    # synchronised with /tf, set it false (stop, settle, capture at every height).
    capture_while_lifting: bool = True
    # Decide as soon as the last view is captured (on-demand cameras), not when its arrays are back: the
    # next stop's window was seen by the surveys before (in the greenhouse runs no picked fruit was first
    # seen by the survey just before its pick); arrays that come later are fused with the pose of the survey
    # that captured them while the robot drives or picks, up to late_array_timeout_s after it. Only once the
    # previous survey got arrays from every source (perception alive): else the survey waits, as before.
    decide_before_arrays: bool = True
    late_array_timeout_s: float = 15.0
    odom_timeout_s: float = 0.5
    stop_tolerance_m: float = 0.01
    pick_order: str = "shi"  # "shi" | "optimised"
    retry_codes: tuple[str, ...] = ("LOST_TARGET", "TIMEOUT", "GRIP_FAILED", "DROPPED")
    pick_timeout_s: float = 120.0
    server_retry_s: float = 2.0
    drive_timeout_margin_s: float = 30.0
    lift_keep_band_m: float = 0.05
    arm_start: tuple[float, ...] = (0.4, 0.0, 2.2, -2.2, 0.0)  # joint vector the tour starts from
    arm_via: tuple[float, ...] = ()  # e.g. over the bin (NaN = keep), empty = direct moves
    joint_max_speed: tuple[float, ...] = (0.5, 1.5, 1.2, 1.5, 2.0)
    # Wait for the arm to be at rest (arm_phase in ARM_IDLE_PHASES) before moving the lift or driving, at
    # most arm_idle_timeout_s after a pick result (then go on and count it in the status).
    wait_for_arm_idle: bool = True
    drive_while_stowing: bool = True  # a drive may start while the arm stows after a successful pick
    arm_idle_timeout_s: float = 6.0
    # While driving to a stop with picks planned, move the lift and the waist of the folded arm to the first
    # pick's pre-position (arm at rest): the pick then only unfolds the arm. Folded (home), the palm stays
    # within 0.26 m of the waist axis whatever the waist angle, inside the robot's footprint but for 4 cm.
    premove_arm: bool = True
    # Survey while driving: once a survey is due (or due within moving_survey_lead_m), the next drive sweeps
    # the lift through survey_lifts and captures each view as the lift passes it, the chassis moving; each
    # array is placed with the odom pose at its stamp. The next survey is due survey_spacing_m after the
    # sweep's first view. Only for surveys that sweep the lift, with on-demand cameras, once the previous
    # survey got arrays from every source (else a survey at rest, as before). A camera that blurs or whose
    # frames are not synchronised with /tf and odom: false.
    survey_while_driving: bool = False
    moving_survey_lead_m: float = 0.2

    @property
    def spacing_m(self) -> float:
        """The survey spacing in effect for these sources (m)."""
        if "fixed" in self.sources:
            return min(self.survey_spacing_m, self.fixed_survey_spacing_m)
        return self.survey_spacing_m

    @property
    def planning_box(self) -> PickBox:
        """The pick box with x shrunk by window_margin_m: the window Shi's rule is applied to."""
        b, m = self.box, self.window_margin_m
        return PickBox(b.x_min + m, b.x_max - m, b.y_min, b.y_max, b.z_min, b.z_max)

    def __post_init__(self) -> None:
        if not self.sources or any(s not in SOURCES for s in self.sources):
            raise PlanningConfigError(f"sources must be a non-empty subset of {SOURCES}, got {self.sources}")
        if any(s not in SOURCES for s in self.lift_sources):
            raise PlanningConfigError(f"lift_sources must be a subset of {SOURCES}, got {self.lift_sources}")
        for src, xyz in self.ray_origins_in_base_link:
            ok = len(xyz) == 3 and all(math.isfinite(v) for v in xyz)
            if src not in SOURCES or src in self.lift_sources or not ok:
                raise PlanningConfigError(
                    f"ray_origins_in_base_link: {src!r} must be a source not on the lift, with 3 finite "
                    f"coordinates, got {xyz}")
        lo, hi = self.lift_range
        if not lo < hi:
            raise PlanningConfigError(f"lift_range must be increasing, got {self.lift_range}")
        if not self.survey_lifts or any(not lo <= h <= hi for h in self.survey_lifts):
            raise PlanningConfigError(
                f"survey_lifts {self.survey_lifts} must lie in lift_range {self.lift_range}")
        if self.pick_order not in ("shi", "optimised"):
            raise PlanningConfigError(f"pick_order must be 'shi' or 'optimised', got {self.pick_order!r}")
        if any(c not in PICK_CODES for c in self.retry_codes):
            raise PlanningConfigError(
                f"retry_codes {self.retry_codes} must be Pick result codes {PICK_CODES}")
        if not 0.0 < self.stop_tolerance_m <= 0.05:
            raise PlanningConfigError(f"stop_tolerance_m must be in (0, 0.05], got {self.stop_tolerance_m}")
        if not 0.0 <= self.window_margin_m < 0.5 * (self.box.x_max - self.box.x_min):
            raise PlanningConfigError(
                f"window_margin_m {self.window_margin_m} must be >= 0 and leave a window")
        if not min(self.survey_spacing_m, self.fixed_survey_spacing_m) > self.stop_tolerance_m:
            raise PlanningConfigError("survey_spacing_m and fixed_survey_spacing_m must exceed stop_tolerance_m")
        if not (math.isfinite(self.reposition_max_m) and 0.0 <= self.reposition_max_m <= 1.0
                and math.isfinite(self.reposition_margin_m) and 0.0 <= self.reposition_margin_m <= 0.1):
            raise PlanningConfigError(
                f"reposition_max_m must be in [0, 1] and reposition_margin_m in [0, 0.1], got "
                f"{self.reposition_max_m}, {self.reposition_margin_m}")
        if not (math.isfinite(self.look_back_m) and 0.0 <= self.look_back_m <= 5.0) or self.max_look_backs < 0:
            raise PlanningConfigError(
                f"look_back_m must be in [0, 5] and max_look_backs >= 0, got {self.look_back_m}, {self.max_look_backs}")
        for name in ("max_observation_range_m", "stereo_max_observation_range_m", "lift_tolerance_m",
                     "lift_timeout_s", "survey_timeout_s", "odom_timeout_s", "pick_timeout_s", "server_retry_s",
                     "drive_timeout_margin_s", "late_array_timeout_s", "arm_idle_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise PlanningConfigError(f"{name} must be finite and > 0, got {v}")
        if len(self.arm_start) != 5 or len(self.joint_max_speed) != 5 or len(self.arm_via) not in (0, 5):
            raise PlanningConfigError("arm_start and joint_max_speed need 5 values, arm_via 0 or 5")
        if not 0.0 <= self.moving_survey_lead_m < self.spacing_m:
            raise PlanningConfigError(f"moving_survey_lead_m must lie in [0, the survey spacing {self.spacing_m} m), "
                                      f"got {self.moving_survey_lead_m}")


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


@dataclass
class _Survey:
    heights: list[float | None]
    index: int = 0
    stage: str = "lift"  # per view: lift -> settle -> capture; after the last view: collect
    t_stage: float = 0.0
    fresh_after: float | None = None  # the first capture: arrays stamped before it are not this survey's
    t_last_capture: float = math.inf  # end of the last view's capture hold: later frames may be moving
    got: dict[str, int] = field(default_factory=dict)  # arrays per source
    warnings: list[str] = field(default_factory=list)


@dataclass
class _Sweep:
    """A survey taken while driving: the lift sweeps `heights`, each view captured as the lift passes it."""

    heights: list[float]
    index: int = 0
    t_stage: float = 0.0  # when the current view's lift move began (its timeout)
    s_first: float | None = None  # aisle s of the first view (m): the next survey is due from there
    record: _SurveyRecord | None = None  # created at the first capture
    warnings: list[str] = field(default_factory=list)


@dataclass
class _SurveyRecord:
    """A survey: arrays stamped within [t_from, t_to] are its views, taken at `pose` (map; None: taken
    while driving, each array placed with the odom pose at its stamp)."""

    t_from: float
    t_to: float
    pose: Pose2D | None
    got: dict[str, int]


@dataclass
class _Pending:
    fruit_id: str
    t_sent: float
    cancel_reason: str = ""  # set when the planner cancels (stop or timeout)
    cancel_sent: bool = False


class HarvestManager:
    def __init__(self, legs: Sequence[Leg], config: HarvestConfig | None = None,
                 fusion: FusionConfig | None = None, drive: DriveConfig | None = None,
                 joint_map: JointMap | None = None, reach_check: ReachCheck | None = None,
                 arm_pre_pose: ArmPrePose | None = None) -> None:
        if not any(leg.aisle is not None for leg in legs):
            raise PlanningConfigError("the cruise path has no aisle leg")
        self.config = config if config is not None else HarvestConfig()
        if self.config.pick_order == "optimised" and joint_map is None:
            raise PlanningConfigError("pick_order 'optimised' needs a joint map (arm IK)")
        self.legs = list(legs)
        self.fruit_map = FruitMap(fusion)
        self.drive = DriveController(drive)
        self._joint_map = joint_map
        self._reach_check = reach_check
        self._arm_pre_pose = arm_pre_pose
        self._arm_phase: str | None = None  # latest arm/servo_state phase (None: never heard)
        self._t_result: float | None = None  # latest pick result, and whether it was OK
        self._result_ok = False
        self._arm_wait_timed_out = False
        self.arm_wait_timeouts = 0
        self._drive_released = True  # the drive may move (the arm allowed it)
        self._premove: tuple[float, float] | None = None  # (lift m, waist rad) while driving to planned picks
        self.phase = Phase.IDLE
        self._leg = -1  # index into legs; -1 = the drive from wherever the robot is to the first leg
        self._start_leg: Leg | None = None
        self._pose: Pose2D | None = None
        self._t_odom: float | None = None
        self._t_pose = 0.0  # when the latest pose was measured (odom stamp)
        self._lift: float | None = None
        self._waist: float | None = None
        self._t_last: float | None = None
        self._last_survey_s: float | None = None
        self._target_s: float | None = None
        self._picks_on_arrival: list[str] = []
        self._queue: list[str] = []
        self._pending: _Pending | None = None
        self._pick_blocked_until = 0.0
        self._emit_pick: PickRequest | None = None
        self._emit_capture: tuple[str, ...] = ()
        self._picked_since_survey = False
        self._look_backs: dict[tuple[int, int], int] = {}  # (leg, stop s in cm) -> look-backs done
        self._repositioned: set[str] = set()  # tracks given a stop of their own once (reposition_max_m)
        self._deferred: set[str] = set()  # tracks left once for a stop that puts them at the box's rear
        self._survey: _Survey | None = None
        self._sweep: _Sweep | None = None  # a survey taken during the current drive
        self.moving_surveys = 0
        self._odom_t: list[float] = []  # odom stamps (s) and poses, for arrays of views taken while driving
        self._odom_pose: list[Pose2D] = []
        self._past_surveys: list[_SurveyRecord] = []  # the last few, for arrays that come after the decision
        # Cleared by the node when a camera has no capture service (a streaming camera): then every survey
        # waits for its arrays, since the frame of the last view may come after the lift has moved on.
        self.captures_on_demand = True
        self.late_arrays = 0
        self._lift_command: float | None = None
        self._t_drive_start = 0.0
        self._drive_budget_s = math.inf
        self._odom_ok = False
        self._needs_begin = False
        self.message = "waiting for start"
        self.stops = 0
        self.surveys = 0
        self.phase_time_s: dict[str, float] = {p.value: 0.0 for p in Phase}
        self.failed_by_reason: dict[str, int] = {}
        self.attempts_log: list[tuple[float, str, str, str]] = []  # (t, fruit, code, message)

    # ------------------------------------------------------------------ properties
    @property
    def current_leg(self) -> Leg | None:
        if self._leg == -1:
            return self._start_leg
        return self.legs[self._leg] if 0 <= self._leg < len(self.legs) else None

    @property
    def repositions(self) -> int:
        """Stops of their own given to fruit out of reach from theirs (reposition_max_m)."""
        return len(self._repositioned)

    @property
    def aisle_s(self) -> float | None:
        leg = self.current_leg
        if leg is None or self._pose is None:
            return None
        return leg.line.project(self._pose.x, self._pose.y).s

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
        self.message = "starting: waiting for odom" if self._t_odom is None else "starting"
        return True, "harvest resumed" if resumed else "harvest started"

    def stop(self, t_s: float) -> tuple[bool, str]:
        """planner/stop: stand still, cancel the outstanding goal; start() resumes."""
        if self._needs_begin:
            self._needs_begin = False
            self.phase = Phase.STOPPED
            self.message = "stopped before starting"
            return True, "harvest stopped"
        if self.phase in (Phase.IDLE, Phase.STOPPED, Phase.DONE):
            return True, f"not running ({self.phase.value})"
        resume = [] if self._pending is None else [self._pending.fruit_id]
        if self._pending is not None and not self._pending.cancel_reason:
            self._pending.cancel_reason = "PLANNER_CANCELED"
        # Fruit still to pick here are picked on resumption, after driving back to this target.
        self._picks_on_arrival = resume + self._queue + [f for f in self._picks_on_arrival if f not in resume]
        self._queue = []
        self.drive.halt(t_s)
        self._survey = None
        self._sweep = None
        self.phase = Phase.STOPPED
        self.message = "stopped by request"
        return True, "harvest stopped"

    def on_odom(self, t_s: float, pose: Pose2D, stamp_s: float | None = None) -> None:
        """`t_s` when received (the odom watchdog), `stamp_s` when measured (None: as received)."""
        if not all(math.isfinite(v) for v in (pose.x, pose.y, pose.yaw)):
            raise PlanningError(f"odom pose must be finite, got {pose}")
        self._pose = pose
        self._t_odom = t_s
        self._t_pose = t_s if stamp_s is None or not math.isfinite(stamp_s) else stamp_s
        if self._odom_t and self._t_pose <= self._odom_t[-1]:
            if self._t_pose < self._odom_t[-1]:  # another clock (a reset, a replay): start the history again
                self._odom_t.clear()
                self._odom_pose.clear()
            else:
                self._odom_pose[-1] = pose
                return
        self._odom_t.append(self._t_pose)
        self._odom_pose.append(pose)
        if len(self._odom_t) > 2 * POSE_HISTORY:
            del self._odom_t[:-POSE_HISTORY]
            del self._odom_pose[:-POSE_HISTORY]

    def pose_at(self, stamp_s: float) -> Pose2D | None:
        """The odom pose at `stamp_s` (linear between samples); None outside the history."""
        ts = self._odom_t
        if not ts or not math.isfinite(stamp_s) or stamp_s < ts[0] or stamp_s > ts[-1] + POSE_EXTRAPOLATE_S:
            return None
        i = bisect.bisect_left(ts, stamp_s)
        if i >= len(ts):
            return self._odom_pose[-1]
        if ts[i] == stamp_s or i == 0:
            return self._odom_pose[i]
        a, b = self._odom_pose[i - 1], self._odom_pose[i]
        f = (stamp_s - ts[i - 1]) / (ts[i] - ts[i - 1])
        return Pose2D(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), wrap_angle(a.yaw + f * wrap_angle(b.yaw - a.yaw)))

    def on_lift(self, t_s: float, lift_m: float, waist_rad: float | None = None) -> None:
        """Lift joint (m) and, when known, the arm's waist (rad): the pick tour starts from them."""
        if math.isfinite(lift_m):
            self._lift = float(lift_m)
        if waist_rad is not None and math.isfinite(waist_rad):
            self._waist = float(waist_rad)

    def on_fruits(self, t_s: float, source: str, stamp_s: float, in_map: bool,
                  positions: NDArray[np.float64], stages: Sequence[int], ripeness: Sequence[float],
                  confidence: Sequence[float], diameter: Sequence[float]) -> int:
        """One FruitArray: used during a survey when taken after its first view settled (stamp >=
        fresh_after), and afterwards when stamped within a finished survey's capture window (placed with
        that survey's pose, up to late_array_timeout_s later); returns how many detections were ingested."""
        sv = self._survey
        if source not in SOURCES:
            raise PlanningError(f"unknown fruit source {source!r}")
        if source not in self.config.sources or self._pose is None:
            return 0
        late = False
        if self.phase == Phase.SURVEY and sv is not None and sv.fresh_after is not None and stamp_s >= sv.fresh_after:
            pose, got = self._pose, sv.got  # the chassis stands still during a survey
        else:
            record = next((r for r in reversed(self._past_surveys) if r.t_from <= stamp_s <= r.t_to), None)
            if record is None or t_s - record.t_to > self.config.late_array_timeout_s:
                return 0
            # A survey taken while driving has no pose of its own: the odom pose at the array's stamp.
            at = record.pose if record.pose is not None else self.pose_at(stamp_s)
            if at is None:
                return 0
            pose, got, late = at, record.got, record.pose is not None
        p = np.asarray(positions, dtype=float).reshape(-1, 3)
        n = len(p)
        if not (len(stages) == len(ripeness) == len(confidence) == len(diameter) == n):
            raise PlanningError("fruit array fields have different lengths")
        c, s = math.cos(pose.yaw), math.sin(pose.yaw)
        if in_map:
            p_map = p
            d = p[:, :2] - np.array([pose.x, pose.y])
            p_base = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], p[:, 2]])
        else:
            p_base = p
            p_map = np.column_stack([pose.x + c * p[:, 0] - s * p[:, 1],
                                     pose.y + s * p[:, 0] + c * p[:, 1], p[:, 2]])
        ax, ay, az = self.config.arm_base_in_base_link
        limit = (self.config.stereo_max_observation_range_m if source == "stereo"
                 else self.config.max_observation_range_m)
        cam = dict(self.config.ray_origins_in_base_link).get(source)
        origin = None if cam is None else (pose.x + c * cam[0] - s * cam[1], pose.y + s * cam[0] + c * cam[1],
                                           float(cam[2]))
        obs: list[Observation] = []
        for i in range(n):
            ahead = p_base[i, 0] - ax
            if not math.isfinite(ahead) or ahead > limit:
                continue
            rng = float(np.linalg.norm(p_base[i] - np.array([ax, ay, az])))
            obs.append(Observation(position=(float(p_map[i, 0]), float(p_map[i, 1]), float(p_map[i, 2])),
                                   stage=int(stages[i]), ripeness=float(ripeness[i]),
                                   confidence=float(confidence[i]), diameter=float(diameter[i]),
                                   source=source, range_m=rng, ahead_m=float(ahead), origin=origin))
        report = self.fruit_map.ingest(t_s, obs)
        got[source] = got.get(source, 0) + 1
        self.late_arrays += int(late)
        return len(report.created) + len(report.updated)

    def on_arm_phase(self, t_s: float, phase: str) -> None:
        """The arm's latest arm/servo_state phase."""
        self._arm_phase = phase

    def arm_ready(self, t_s: float, driving: bool = False) -> bool:
        """May the lift move (driving False) or the chassis start a drive (driving True)?"""
        c = self.config
        if not c.wait_for_arm_idle or self._arm_phase is None or self._arm_phase in ARM_IDLE_PHASES:
            return True
        if driving and c.drive_while_stowing and self._result_ok and self._arm_phase == ARM_STOWING:
            return True
        if self._t_result is not None and t_s - self._t_result > c.arm_idle_timeout_s:
            if not self._arm_wait_timed_out:
                self._arm_wait_timed_out = True
                self.arm_wait_timeouts += 1
            return True
        return False

    def on_pick_result(self, t_s: float, fruit_id: str, code: str, message: str) -> None:
        """Result of the goal for `fruit_id`: a Pick result code name, or one of NOT_AN_ATTEMPT."""
        pend = self._pending
        if pend is None or pend.fruit_id != fruit_id:
            raise PlanningError(f"pick result for {fruit_id!r} but the outstanding goal is "
                                f"{None if pend is None else pend.fruit_id!r}")
        self._pending = None
        self._t_result, self._result_ok, self._arm_wait_timed_out = t_s, code == "OK", False
        if code == "CANCELED" and pend.cancel_reason:
            code = pend.cancel_reason
        if code in NOT_AN_ATTEMPT:
            if code == "SERVER_UNAVAILABLE":
                self._pick_blocked_until = t_s + self.config.server_retry_s
                self._queue.insert(0, fruit_id)
            self.message = f"{fruit_id}: {code} ({message})"
            return
        if code not in PICK_CODES:
            raise PlanningError(f"unknown pick result code {code!r}")
        self.attempts_log.append((t_s, fruit_id, code, message))
        self._picked_since_survey = self._picked_since_survey or code == "OK"
        status = self.fruit_map.record_attempt(fruit_id, code == "OK", f"{code}: {message}",
                                               retryable=code in self.config.retry_codes)
        if status == TrackStatus.PENDING:
            self._queue.insert(0, fruit_id)  # retry at once, from the same stop
        elif status == TrackStatus.FAILED:
            self.failed_by_reason[code] = self.failed_by_reason.get(code, 0) + 1
        self.message = f"{fruit_id}: {code} ({message})"

    # ------------------------------------------------------------------ the control step
    def step(self, t_s: float) -> Command:
        dt = 0.0 if self._t_last is None else max(0.0, t_s - self._t_last)
        self._t_last = t_s
        self.phase_time_s[self.phase.value] += dt
        self._odom_ok = self._t_odom is not None and t_s - self._t_odom <= self.config.odom_timeout_s
        cancel = False
        if self._pending is not None and self._pending.cancel_reason and not self._pending.cancel_sent:
            self._pending.cancel_sent = True
            cancel = True
        if self._needs_begin and self._odom_ok:
            self._needs_begin = False
            self._begin(t_s)
        if self.phase in (Phase.IDLE, Phase.DONE, Phase.STOPPED):
            return Command(self.phase, cancel_pick=cancel)
        if not self._odom_ok:
            # odom silent: stand still, keep the plan, resume when it returns.
            self.drive.halt(t_s)
            self.message = "odom silent: stopped"
            return Command(self.phase, cancel_pick=cancel)
        v = w = 0.0
        for _ in range(MAX_DECISIONS_PER_STEP):
            if self.phase == Phase.DRIVE:
                if self._sweep is not None:
                    self._sweep_step(t_s)
                v, w, done = self._drive_step(t_s)
                if not done or self.phase != Phase.DRIVE:
                    break
                if self._sweep is not None:  # arrived: the survey taken on the way ends standing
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
        pick, self._emit_pick = self._emit_pick, None
        capture, self._emit_capture = self._emit_capture, ()
        lift = waist = None
        if self.phase == Phase.SURVEY or (self.phase == Phase.DRIVE and self._sweep is not None):
            lift = self._lift_command
        elif self.phase == Phase.DRIVE and self._premove is not None and self._drive_released \
                and self._arm_phase == ARM_HOME:
            # Only an arm that says it is folded at home ("idle") is moved: not "done" (an arm that retreats
            # itself, or one a cancel left where it stopped, perhaps in the canopy).
            lift, waist = self._premove
        return Command(self.phase, v, w, lift, waist, pick, cancel, self._stop_pose(), capture)

    # ------------------------------------------------------------------ phases
    def _begin(self, t_s: float) -> None:
        """Start or resume: re-drive to the current target, or to the first aisle."""
        assert self._pose is not None
        if self._target_s is not None and self.current_leg is not None:
            self._start_drive(t_s, self._target_s, self._picks_on_arrival)  # resume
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
            self._finish(t_s)
            return
        self._leg = index
        leg = self.legs[index]
        self._last_survey_s = None
        # Drive to the leg's start first (aligns the heading), then the leg itself.
        target = 0.0 if leg.aisle is not None else leg.line.length
        self._start_drive(t_s, target, [])

    def _finish(self, t_s: float) -> None:
        for tr in self.fruit_map.tracks():
            if self.fruit_map.pickable(tr):
                self.fruit_map.skip(tr.id, self._never_sent_reason(tr))
        self.phase = Phase.DONE
        self._target_s = None
        self.drive.halt(t_s)
        self.message = "harvest complete"

    def _start_drive(self, t_s: float, target_s: float, picks: list[str], sweep: bool = False) -> None:
        """Drive to `target_s` on the current leg, then pick `picks`; `sweep`: survey on the way."""
        leg = self.current_leg
        assert leg is not None and self._pose is not None
        self._target_s = target_s
        self._picks_on_arrival = list(picks)
        self.drive.set_goal(leg.line, target_s, t_s)
        s_now = leg.line.project(self._pose.x, self._pose.y).s
        v_max = self.drive.config.max_speed
        self._drive_budget_s = abs(target_s - s_now) / v_max + self.config.drive_timeout_margin_s
        self._t_drive_start = t_s
        self._drive_released = False
        self._premove = self._premove_target(leg, target_s, picks) if picks and self.config.premove_arm else None
        self._sweep = None
        if sweep:
            self._sweep = _Sweep(list(self._survey_heights()), t_stage=t_s)
            self._lift_command = None
            self._picked_since_survey = False
            self.surveys += 1
            self.moving_surveys += 1
        self.phase = Phase.DRIVE
        self.message = f"driving to s={target_s:.3f} m on {leg.name}" + (" (survey on the way)" if sweep else "")

    def _lift_survey(self) -> bool:
        """Does a survey sweep the lift (a source's camera rides on it)?"""
        return any(src in self.config.lift_sources for src in self.config.sources)

    def _survey_heights(self) -> list[float]:
        """The survey's lift heights in sweep order: from the end nearer the lift (less travel)."""
        heights = sorted(self.config.survey_lifts)
        if self._lift is not None and abs(self._lift - heights[-1]) < abs(self._lift - heights[0]):
            heights.reverse()
        return heights

    def _premove_target(self, leg: Leg, target_s: float, picks: list[str]) -> tuple[float, float] | None:
        """(lift m, waist rad) of the first pick's pre-position at the stop at `target_s` (None: unknown)."""
        if self._arm_pre_pose is None:
            return None
        x, y = leg.line.point_at(target_s)
        at_stop = Pose2D(x, y, leg.line.heading_at(target_s))
        ids = [f for f in picks if f in self.fruit_map]
        if not ids:
            return None
        first = self._order(ids, at_stop)[0]
        q = self._arm_pre_pose(self._base_position(self.fruit_map[first], at_stop))
        if q is None or len(q) < 2 or not all(math.isfinite(float(v)) for v in q[:2]):
            return None
        lo, hi = self.config.lift_range
        return min(hi, max(lo, float(q[0]))), float(q[1])

    def _drive_step(self, t_s: float) -> tuple[float, float, bool]:
        assert self._pose is not None
        if not self._drive_released:
            if not self.arm_ready(t_s, driving=True):
                self._t_drive_start = t_s  # the drive's time budget starts when it may move
                self.message = "waiting for the arm to stow before driving"
                return 0.0, 0.0, False
            self._drive_released = True
            goal = self.drive.goal
            if goal is not None:
                self.drive.set_goal(goal[0], goal[1], t_s)  # the limiter's clock restarts now
        if t_s - self._t_drive_start > self._drive_budget_s:
            self.drive.halt(t_s)
            self.phase = Phase.STOPPED
            self.message = f"drive timeout after {t_s - self._t_drive_start:.1f} s (stuck?)"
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
        self.stops += 1
        self._queue = self._order(self._picks_on_arrival)
        self._picks_on_arrival = []
        if self._queue:
            self.phase = Phase.PICK
        else:
            self._decide(t_s)

    def _decide(self, t_s: float) -> None:
        """At rest on an aisle: survey, pick here, drive to the next stop, or leave the aisle."""
        leg = self.current_leg
        assert leg is not None and leg.aisle is not None and self._pose is not None
        c = self.config
        s = leg.line.project(self._pose.x, self._pose.y).s
        end = leg.line.length
        if c.look_back_m > 0 and self._picked_since_survey:
            key = (self._leg, int(round(s * 100)))
            back = max(0.0, s - c.look_back_m)
            if self._look_backs.get(key, 0) < c.max_look_backs and back < s - c.stop_tolerance_m:
                self._look_backs[key] = self._look_backs.get(key, 0) + 1
                self._picked_since_survey = False
                self._last_survey_s = None  # survey on arrival
                self._start_drive(t_s, back, [])
                self.message = f"looking back {s - back:.2f} m for fruit the picked ones hid"
                return
        due = self._last_survey_s is None or s >= self._last_survey_s + c.spacing_m - c.stop_tolerance_m
        may_sweep = self._may_survey_while_driving()
        if due and not may_sweep:
            self._start_survey(t_s)
            return
        assert self._last_survey_s is not None
        # Survey on the next drive: when due, or due within the lead (the sweep's later views come further on).
        sweep = may_sweep and s >= self._last_survey_s + c.spacing_m - max(c.moving_survey_lead_m, c.stop_tolerance_m)
        cands = self.candidates(leg, s)
        box = c.planning_box
        plan = plan_next_stop(cands, box)
        survey_limit = s + c.spacing_m if sweep else self._last_survey_s + c.spacing_m
        if plan is not None:
            stop_abs = s + plan.stop_x
            window = plan
            if stop_abs > max(end, s):  # clamp to the aisle end (or here, beyond it)
                stop_abs = max(end, s)
                window = window_at(cands, stop_abs - s, box)
            elif stop_abs < s:  # A lies in the margin behind the planning box: pick it from here
                stop_abs = s
                window = window_at(cands, 0.0, c.box, c.stop_tolerance_m)
            if abs(stop_abs - s) <= c.stop_tolerance_m:
                self._queue = self._order(list(window.shi_order))
                if self._queue:
                    self.phase = Phase.PICK
                    return
                # Clamped at the aisle end with nothing in reach: as if there were no plan.
            else:
                target = min(stop_abs, survey_limit)
                if target <= s + c.stop_tolerance_m:
                    self._start_survey(t_s)
                    return
                self._start_drive(t_s, target, list(window.shi_order) if target == stop_abs else [], sweep=sweep)
                return
        # No fruit to plan for: advance by the survey spacing, or leave the aisle.
        if s >= end - c.stop_tolerance_m:
            self._target_s = None
            self._enter_leg(t_s, self._leg + 1)
            return
        target = min(s + c.spacing_m, survey_limit, end)
        if target > s + c.stop_tolerance_m:
            self._start_drive(t_s, target, [], sweep=sweep)
        else:
            self._start_survey(t_s)

    def candidates(self, leg: Leg, s_robot: float) -> list[Candidate]:
        """Pickable tracks in the current aisle's pick band, ahead of the pick box's rear edge, in the arm
        base frame at the robot's current s (x along the aisle, y left, z above the arm base at lift 0)."""
        c = self.config
        ax, ay, az = c.arm_base_in_base_link
        out: list[Candidate] = []
        for tr in self.fruit_map.tracks():
            if not self.fruit_map.pickable(tr):
                continue
            pr = leg.line.project(float(tr.position[0]), float(tr.position[1]))
            x, y, z = pr.s - s_robot - ax, pr.lateral - ay, float(tr.position[2]) - az
            if self._outside_pick_band(y, z):
                continue
            if x < c.box.x_min - c.stop_tolerance_m or pr.s > leg.line.length + c.box.x_max:
                continue  # passed, or beyond the aisle end
            out.append(Candidate(tr.id, x, y, z))
        return out

    def _outside_pick_band(self, y: float, z: float) -> str:
        """Why a fruit at lateral y and height z above the arm base at lift 0 (m) can never be in a pick
        window ('' when it can)."""
        c = self.config
        if not c.box.lateral_ok(y, c.lateral_slack_m):
            return f"lateral {abs(y):.2f} m from the arm base: outside the pick box"
        if lift_interval(z, c.box, c.lift_range) is None:
            return f"height {z:.2f} m above the arm base at lift 0: outside the lift range"
        return ""

    def _never_sent_reason(self, tr: Track) -> str:
        """At the end of the harvest, why a pickable track was never sent."""
        ax, ay, az = self.config.arm_base_in_base_link
        aisles = [leg for leg in self.legs if leg.aisle is not None]
        if aisles:
            pr = min((leg.line.project(float(tr.position[0]), float(tr.position[1])) for leg in aisles),
                     key=lambda p: abs(p.lateral))
            why = self._outside_pick_band(pr.lateral - ay, float(tr.position[2]) - az)
            if why:
                return why
        return "never inside a pick window"

    def _order(self, ids: list[str], pose: Pose2D | None = None) -> list[str]:
        """Pick order of `ids` from `pose` (default: where the robot is)."""
        if self.config.pick_order == "shi" or len(ids) < 2:
            return ids
        assert self._joint_map is not None and self._pose is not None
        configs: list[NDArray[np.float64]] = []
        reachable: list[str] = []
        unreachable: list[str] = []
        for fid in ids:
            q = self._joint_map(self._base_position(self.fruit_map[fid], pose))
            if q is None:
                unreachable.append(fid)
            else:
                reachable.append(fid)
                configs.append(np.asarray(q, dtype=float))
        via = np.asarray(self.config.arm_via, dtype=float) if self.config.arm_via else None
        start = np.asarray(self.config.arm_start, dtype=float)
        if self._lift is not None:
            start[0] = self._lift  # the tour starts where the arm is: a side switch costs ~3 s of waist travel
        if self._waist is not None:
            start[1] = self._waist
        idx = optimised_order(configs, start, np.asarray(self.config.joint_max_speed), via)
        # Unreachable ones go last: the reach check before sending records why.
        return [reachable[i] for i in idx] + unreachable

    # ------------------------------------------------------------------ survey
    def _start_survey(self, t_s: float) -> None:
        if self._lift_survey():
            hs: list[float | None] = list(self._survey_heights())
        else:
            hs = [None]
        self._survey = _Survey(hs, t_stage=t_s)
        self._lift_command = hs[0] if self.arm_ready(t_s) else None
        self.phase = Phase.SURVEY
        self._picked_since_survey = False
        self.surveys += 1
        self.message = f"survey {self.surveys}: {len(hs)} view(s)"

    def _survey_step(self, t_s: float) -> bool:
        """Advance the survey; True when it finished and a decision was taken."""
        sv = self._survey
        c = self.config
        assert sv is not None
        h = sv.heights[sv.index] if sv.index < len(sv.heights) else None
        if sv.stage == "lift":
            if not self.arm_ready(t_s):
                # The arm still stows: the lift (which carries it) must not move, and it would be in view.
                self._lift_command = None
                sv.t_stage = t_s
                return False
            last = sv.heights[-1]
            if c.capture_while_lifting and h is not None and last is not None and 0 < sv.index < len(sv.heights) - 1:
                self._lift_command = last  # keep moving: capture as the lift passes h
                up = 1.0 if last >= h else -1.0
                passed = self._lift is not None and (self._lift - h) * up >= -c.lift_tolerance_m
                if passed or t_s - sv.t_stage > c.lift_timeout_s:
                    if not passed:
                        sv.warnings.append(f"lift did not pass {h:.2f} m (at {self._lift})")
                    self._emit_capture = tuple(c.sources)
                    sv.index += 1
                    sv.t_stage = t_s
                return False
            self._lift_command = h
            if h is None or (self._lift is not None and abs(self._lift - h) <= c.lift_tolerance_m):
                sv.stage, sv.t_stage = "settle", t_s
            elif t_s - sv.t_stage > c.lift_timeout_s:
                sv.warnings.append(f"lift did not reach {h:.2f} m (at {self._lift})")
                sv.stage, sv.t_stage = "settle", t_s
            return False
        if sv.stage == "settle":
            if t_s - sv.t_stage >= (c.lift_settle_s if h is not None else 0.0):
                sv.stage, sv.t_stage = "capture", t_s
                if sv.fresh_after is None:
                    sv.fresh_after = t_s
                self._emit_capture = tuple(c.sources)
            return False
        if sv.stage == "capture":
            if t_s - sv.t_stage < c.capture_hold_s:
                return False
            sv.index += 1
            if sv.index < len(sv.heights):
                sv.stage, sv.t_stage = "lift", t_s
                self._lift_command = sv.heights[sv.index]
                return False
            sv.stage, sv.t_stage = "collect", t_s
            sv.t_last_capture = t_s
            if self._may_decide_before_arrays():
                return self._end_survey(t_s, sv, early=True)
        # collect: one array per view and source, or what came within survey_timeout_s of the last capture
        views = len(sv.heights)
        if all(sv.got.get(src, 0) >= views for src in c.sources) or t_s - sv.t_stage > c.survey_timeout_s:
            short = [f"{src} {sv.got.get(src, 0)}/{views}" for src in c.sources if sv.got.get(src, 0) < views]
            if short:
                sv.warnings.append(f"arrays missing: {', '.join(short)}")
            return self._end_survey(t_s, sv, early=False)
        return False

    def _may_survey_while_driving(self) -> bool:
        c = self.config
        return (c.survey_while_driving and self._lift_survey() and self._last_survey_s is not None
                and self._may_decide_before_arrays())

    def _sweep_step(self, t_s: float) -> None:
        """Advance the survey taken while driving (self._sweep is None once its last view is captured)."""
        sw = self._sweep
        c = self.config
        assert sw is not None
        if not self.arm_ready(t_s):
            # The arm still stows: the lift must not move yet.
            self._lift_command = None
            sw.t_stage = t_s
            return
        h, last = sw.heights[sw.index], sw.heights[-1]
        up = 1.0 if last >= sw.heights[0] else -1.0
        lift = self._lift
        if sw.index == 0:
            # Reach the first height; a lift short of it in the sweep's direction captures it on the way.
            before = lift is not None and (h - lift) * up > c.lift_tolerance_m
            self._lift_command = last if before else h
            at = lift is not None and abs(lift - h) <= c.lift_tolerance_m
        else:
            self._lift_command = last
            at = lift is not None and (lift - h) * up >= -c.lift_tolerance_m
        if not at:
            if t_s - sw.t_stage <= c.lift_timeout_s:
                return
            sw.warnings.append(f"lift did not pass {h:.2f} m (at {lift})")
        self._emit_capture = tuple(c.sources)
        if sw.record is None:
            sw.s_first = self.aisle_s
            sw.record = _SurveyRecord(t_s, t_s + MOVING_CAPTURE_WINDOW_S, None, {})
            self._past_surveys.append(sw.record)
            del self._past_surveys[:-4]
        sw.record.t_to = t_s + MOVING_CAPTURE_WINDOW_S
        sw.index += 1
        sw.t_stage = t_s
        if sw.index < len(sw.heights):
            return
        self._sweep = None
        self._lift_command = None
        if sw.s_first is not None:
            self._last_survey_s = sw.s_first
        self.message = "survey on the way captured" + (f" ({'; '.join(sw.warnings)})" if sw.warnings else "")

    def _may_decide_before_arrays(self) -> bool:
        c = self.config
        if not (c.decide_before_arrays and self.captures_on_demand and self._past_surveys):
            return False
        prev = self._past_surveys[-1]
        return all(prev.got.get(src, 0) > 0 for src in c.sources)

    def _end_survey(self, t_s: float, sv: _Survey, early: bool) -> bool:
        """The survey is over (all arrays in, timed out, or, early, its last view captured): decide."""
        c = self.config
        if sv.fresh_after is not None and self._pose is not None:
            self._past_surveys.append(_SurveyRecord(sv.fresh_after, sv.t_last_capture, self._pose, sv.got))
            del self._past_surveys[:-4]
        self._survey = None
        if not sv.got and not early:
            # Perception silent: do not drive blind; survey again (the status says why).
            self._start_survey(t_s)
            self.message = f"no fruit arrays from {', '.join(c.sources)}: surveying again"
            return False
        leg = self.current_leg
        assert leg is not None and self._pose is not None
        self._last_survey_s = leg.line.project(self._pose.x, self._pose.y).s
        done = "survey captured (arrays still coming)" if early else "survey done"
        self.message = done + (f" ({'; '.join(sv.warnings)})" if sv.warnings else "")
        self._decide(t_s)
        return True

    # ------------------------------------------------------------------ picking
    def _base_position(self, tr: Track, pose: Pose2D | None = None) -> NDArray[np.float64]:
        """The track in base_link of `pose` (default: where the robot is)."""
        p = pose if pose is not None else self._pose
        assert p is not None
        dx, dy = float(tr.position[0]) - p.x, float(tr.position[1]) - p.y
        c, s = math.cos(p.yaw), math.sin(p.yaw)
        return np.array([c * dx + s * dy, -s * dx + c * dy, float(tr.position[2])])

    def _pick_step(self, t_s: float) -> bool:
        """True when the queue is empty and a decision was taken."""
        c = self.config
        if self._pending is not None:
            if t_s - self._pending.t_sent > c.pick_timeout_s and not self._pending.cancel_reason:
                self._pending.cancel_reason = "TIMEOUT"
            return False
        if t_s < self._pick_blocked_until:
            return False
        while self._queue:
            fid = self._queue.pop(0)
            tr = self.fruit_map[fid]
            if not self.fruit_map.pickable(tr):
                continue
            p_base = self._base_position(tr)
            if self._reach_check is not None:
                why = self._reach_check(p_base)
                if why is not None:
                    ahead_of_rear = p_base[0] - c.arm_base_in_base_link[0] - c.planning_box.x_min
                    if fid not in self._deferred and ahead_of_rear > DEFER_MIN_AHEAD_M:
                        # Often reachable from a stop further on, with the fruit at the box's rear edge (low
                        # fruit near the waist: the arm folds less there); the stop rule puts it there next.
                        self._deferred.add(fid)
                        self.message = f"{fid}: not reachable from this stop ({why}); left for the next one"
                        continue
                    s_now = self.aisle_s
                    shift = None if fid in self._repositioned or s_now is None else self._reach_shift(p_base, s_now)
                    if shift is not None and s_now is not None:
                        self._repositioned.add(fid)
                        rest = [f for f in self._queue if f != fid]
                        self._queue = []
                        self._start_drive(t_s, s_now + shift, [fid, *rest])
                        self.message = f"{fid}: not reachable from this stop ({why}); moving {shift:+.2f} m to pick it"
                        return False
                    self.fruit_map.record_attempt(fid, False, f"UNREACHABLE: {why}", retryable=False)
                    self.failed_by_reason["UNREACHABLE"] = self.failed_by_reason.get("UNREACHABLE", 0) + 1
                    self.attempts_log.append((t_s, fid, "UNREACHABLE", f"not sent: {why}"))
                    continue
            ax, ay, az = c.arm_base_in_base_link
            lift = choose_lift(float(p_base[2]) - az, c.box, c.lift_range, self._lift, c.lift_keep_band_m)
            self._pending = _Pending(fid, t_s)
            self._emit_pick = PickRequest(
                fruit_id=fid, position_base=(float(p_base[0]), float(p_base[1]), float(p_base[2])),
                lift_hint=lift, diameter=tr.diameter, ripeness=tr.ripeness, confidence=tr.confidence,
                source="+".join(sorted(tr.sources)), attempt=tr.attempts + 1,
            )
            assert tr.stage == RIPE  # pickable() guarantees it; unripe fruit are never sent
            self.message = f"picking {fid} (attempt {tr.attempts + 1})"
            return False
        self._decide(t_s)
        return True

    def _reach_shift(self, p_base: NDArray[np.float64], s_now: float) -> float | None:
        """The smallest move along the aisle (m, + = forward) from `s_now` within reposition_max_m, inside the
        aisle, from which the reach check passes for a target at `p_base` (base_link, m), and still passes
        reposition_margin_m short of it (a stop or estimate error back toward where it failed); None if there is
        none."""
        c = self.config
        leg = self.current_leg
        if self._reach_check is None or c.reposition_max_m <= 0 or leg is None:
            return None
        check = self._reach_check
        step = 0.01
        reachable: dict[int, bool] = {}  # per move in steps: each candidate is also the "short" of a later one

        def ok(k: int) -> bool:
            if k not in reachable:
                # Moving the robot by +d along its heading moves the target by -d in base_link x.
                reachable[k] = check(p_base - np.array([k * step, 0.0, 0.0])) is None
            return reachable[k]

        margin = int(round(c.reposition_margin_m / step))
        for k in range(1, int(round(c.reposition_max_m / step)) + 1):  # bounded: nearest first, both ways
            for sign in (1, -1):
                if not 0.0 <= s_now + sign * k * step <= leg.line.length:
                    continue
                if ok(sign * k) and ok(sign * max(k - margin, 0)):
                    return sign * k * step
        return None

    # ------------------------------------------------------------------ status
    def _stop_pose(self) -> Pose2D | None:
        leg = self.current_leg
        if leg is None or self._target_s is None:
            return None
        x, y = leg.line.point_at(self._target_s)
        return Pose2D(x, y, leg.line.heading_at(self._target_s))

    def status(self) -> dict[str, object]:
        counts = self.fruit_map.counts()
        leg = self.current_leg
        total = sum(self.phase_time_s.values())
        return {
            "phase": self.phase.value,
            "message": self.message,
            "leg": None if leg is None else leg.name,
            "aisle": None if leg is None else leg.aisle,
            "s": self.aisle_s,
            "target_s": self._target_s,
            "odom_ok": self._odom_ok,
            "current_fruit": None if self._pending is None else self._pending.fruit_id,
            "queue": list(self._queue),
            "stops": self.stops,
            "surveys": self.surveys,
            "moving_surveys": self.moving_surveys,
            "repositions": self.repositions,
            "late_arrays": self.late_arrays,
            "arm_phase": self._arm_phase,
            "arm_wait_timeouts": self.arm_wait_timeouts,
            "tracks": counts["tracks"],
            "ripe_seen": counts["ripe_seen"],
            "unripe_seen": counts["unripe_seen"],
            "picked": counts[TrackStatus.PICKED.value],
            "failed": counts[TrackStatus.FAILED.value],
            "skipped": counts[TrackStatus.SKIPPED.value],
            "pending_ripe": sum(1 for tr in self.fruit_map.tracks() if self.fruit_map.pickable(tr)),
            "attempts": len(self.attempts_log),
            "failed_by_reason": dict(self.failed_by_reason),
            "phase_time_s": {k: round(v, 3) for k, v in self.phase_time_s.items()},
            "driving_share": (self.phase_time_s[Phase.DRIVE.value] / total) if total > 0 else 0.0,
        }

