"""The harvest manager's configuration: its parameters, each defined once, and what the robot fixes.

`HarvestParams` holds every harvest parameter with its ROS metadata (description, range, choices):
the chassis_planner node declares it as is (picker_common.params.declare_params) and tests build it
like any dataclass. `HarvestConfig` extends it with what robot.yaml fixes (pick box, lift range, arm base,
joint speeds, the fixed camera's mount: picker_core.planning.robot_model fills them in) and a few
constants that are not parameters; its constructor checks the whole for consistency (PlanningConfigError).
The `dynamic` fields (time limits and observation ranges, read at every use) may change while the planner
runs (HarvestManager.retune); the geometry, the survey plan, the sources and the pick order are read once.
Units: metres, seconds, radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from picker_core.params import param
from picker_core.planning.errors import PlanningConfigError
from picker_core.planning.stop_rule import PickBox

SOURCES = ("stereo", "fixed")
GLOBAL_SOURCES = ("stereo", "fixed", "both")
PICK_CODES = ("OK", "UNREACHABLE", "LOST_TARGET", "TIMEOUT", "GRIP_FAILED", "DROPPED", "CANCELED", "REJECTED")


@dataclass(frozen=True)
class HarvestParams:
    """The harvest's parameters (ROS parameters of chassis_planner, same names)."""

    # ---- sources
    global_source: str = field(default="stereo", metadata=param(
        "global fruit source", choices=GLOBAL_SOURCES))
    fixed_ray_fusion: bool = field(default=True, metadata=param(
        "fuse fixed-camera detections along the camera's viewing ray (its robot.yaml mount): size-prior depth "
        "is off along the ray, not across it (false: an isotropic error, as for stereo)"))
    max_observation_range_m: float = field(default=2.6, metadata=param(
        "ignore detections farther ahead of the arm base (m); the fixed camera's, and the stereo's when "
        "stereo_max_observation_range_m is 0", range=(0.3, 10.0), dynamic=True))
    stereo_max_observation_range_m: float = field(default=3.0, metadata=param(
        "the same for the stereo pair (m); 0 = max_observation_range_m", range=(0.0, 10.0), dynamic=True))
    # ---- surveys (picker_core.planning.survey)
    survey_lifts: tuple[float, ...] = field(default=(0.35, 0.80, 1.20), metadata=param(
        "lift heights of a survey (m); the stereo camera is at 0.15 m + lift"))
    survey_spacing_m: float = field(default=0.75, metadata=param(
        "maximum travel between two surveys (m)", range=(0.05, 5.0)))
    fixed_survey_spacing_m: float = field(default=0.75, metadata=param(
        "maximum travel between two surveys when the fixed camera is a source (m)", range=(0.05, 5.0)))
    lift_tolerance_m: float = field(default=0.01, metadata=param(
        "survey lift height reached (m)", range=(0.001, 0.1)))
    lift_settle_s: float = field(default=0.3, metadata=param(
        "wait after the lift arrives (s)", range=(0.0, 5.0), dynamic=True))
    lift_timeout_s: float = field(default=6.0, metadata=param(
        "give up on a lift move (s)", range=(0.1, 60.0), dynamic=True))
    capture_while_lifting: bool = field(default=True, metadata=param(
        "capture a survey's middle views as the lift passes them, without stopping (false: stop, settle, "
        "capture at every height: a camera that blurs or is not synchronised with /tf)"))
    survey_timeout_s: float = field(default=4.0, metadata=param(
        "after a survey's last capture, wait at most this long for its arrays (s)", range=(0.1, 60.0), dynamic=True))
    decide_before_arrays: bool = field(default=True, metadata=param(
        "with on-demand cameras, decide once a survey's last view is captured; its arrays are fused when they "
        "come (false: wait for them, as with a streaming camera)"))
    late_array_timeout_s: float = field(default=15.0, metadata=param(
        "arrays of a finished survey are fused up to this long after it (s)", range=(0.5, 120.0), dynamic=True))
    survey_while_driving: bool = field(default=False, metadata=param(
        "take a due survey during the next drive: the lift sweeps the survey heights, each view captured as "
        "the lift passes it, each array placed with the odom pose at its stamp (on-demand cameras only; false: "
        "every survey at rest)"))
    moving_survey_lead_m: float = field(default=0.2, metadata=param(
        "with survey_while_driving, survey on a drive that starts this much short of the survey being due (m)",
        range=(0.0, 1.0)))
    max_sweeps_per_drive: int = field(default=1, metadata=param(
        "with survey_while_driving, a drive may run this many survey spacings: a survey that falls due on the way "
        "is swept as the chassis passes its point, without stopping there (1: every drive ends within one "
        "spacing of the last survey)", range=(1, 10)))
    # ---- stops (picker_core.planning.stops)
    window_margin_m: float = field(default=0.02, metadata=param(
        "shrink the pick box's x extent by this at both ends when planning (m)", range=(0.0, 0.15)))
    lateral_slack_m: float = field(default=0.03, metadata=param(
        "accept fruit this far outside the pick box's |y| range (m)", range=(0.0, 0.2)))
    stop_tolerance_m: float = field(default=0.01, metadata=param(
        "stop accuracy (m)", range=(0.002, 0.05)))
    look_back_m: float = field(default=0.0, metadata=param(
        "after picks at a stop, drive back this far and survey again (hidden fruit); 0 = never", range=(0.0, 5.0)))
    max_look_backs: int = field(default=1, metadata=param("look-backs per stop", range=(0, 10)))
    reposition_max_m: float = field(default=0.30, metadata=param(
        "a fruit out of the arm's reach from its stop gets a stop of its own at most this far along the aisle "
        "(m), where the reach check passes; 0 = fail it as UNREACHABLE", range=(0.0, 1.0)))
    reposition_margin_m: float = field(default=0.02, metadata=param(
        "that stop is this much further into the reachable side (stop and estimate error, m)", range=(0.0, 0.1)))
    odom_timeout_s: float = field(default=0.5, metadata=param(
        "odom older than this stops the chassis (s)", range=(0.05, 10.0), dynamic=True))
    # ---- the pick queue (picker_core.planning.picks)
    pick_order: str = field(default="shi", metadata=param(
        "order within a stop: Shi's A..B then D..C, or the shortest joint-space tour",
        choices=("shi", "optimised")))
    retry_codes: tuple[str, ...] = field(default=("LOST_TARGET", "TIMEOUT", "GRIP_FAILED", "DROPPED"),
                                         metadata=param("Pick result codes that allow another attempt"))
    pick_timeout_s: float = field(default=120.0, metadata=param(
        "cancel a Pick goal after this (s)", range=(1.0, 3600.0), dynamic=True))
    reach_check: bool = field(default=True, metadata=param(
        "check every goal with the arm IK before sending it (UNREACHABLE otherwise)"))
    # ---- liveness of the arm/pick server (picker_core.planning.picks)
    goal_accept_timeout_s: float = field(default=5.0, metadata=param(
        "a goal the server neither accepts nor refuses within this is lost (ARM_LOST, s)", range=(0.5, 120.0),
            dynamic=True))
    arm_lost_grace_s: float = field(default=3.0, metadata=param(
        "an accepted goal the arm's servo_state stops naming for this long is lost (ARM_LOST: the arm restarted; "
        "s)", range=(0.5, 60.0)))
    arm_silent_timeout_s: float = field(default=15.0, metadata=param(
        "no arm/servo_state at all for this long while a goal is out: the goal is lost (ARM_LOST, s); longer "
        "than a stall the arm rides through", range=(1.0, 600.0)))
    max_arm_losses: int = field(default=2, metadata=param(
        "goals of one fruit lost with the arm before it is failed as ARM_LOST (a loss is no attempt)",
        range=(1, 20)))
    max_refusals: int = field(default=20, metadata=param(
        "goals of one fruit the server refuses (busy: recovering) before it is failed as REJECTED",
        range=(1, 1000)))
    # ---- the arm (picker_core.planning.arm_gate)
    wait_for_arm_idle: bool = field(default=True, metadata=param(
        "move the lift or start a drive only once arm/servo_state says the arm is at rest ('idle'/'done')"))
    drive_while_stowing: bool = field(default=True, metadata=param(
        "a drive may start while the arm stows after a successful pick (phase 'retreat': above the robot)"))
    arm_idle_timeout_s: float = field(default=6.0, metadata=param(
        "after a pick result, wait at most this long for the arm to be at rest (s)", range=(0.1, 60.0), dynamic=True))
    premove_arm: bool = field(default=True, metadata=param(
        "while driving to planned picks, turn the folded arm's lift and waist to the first pick's pre-position "
        "(only when arm/servo_state says 'idle')"))


@dataclass(frozen=True)
class HarvestConfig(HarvestParams):
    """HarvestParams plus what the robot fixes and the constants below; checked for consistency."""

    # ---- from robot.yaml (robot_model.harvest_config)
    box: PickBox = PickBox()
    lift_range: tuple[float, float] = (0.0, 1.2)
    arm_base_in_base_link: tuple[float, float, float] = (0.0, 0.0, 0.15)  # at lift = 0
    joint_max_speed: tuple[float, ...] = (0.5, 1.5, 1.2, 1.5, 2.0)
    # The fixed camera in base_link: with fixed_ray_fusion its detections are fused along its viewing ray
    # (picker_core.planning.fruit_map); None = an isotropic error.
    fixed_camera_xyz: tuple[float, float, float] | None = None
    # ---- constants
    lift_sources: tuple[str, ...] = ("stereo",)  # sources whose camera rides on the lift platform
    # After a capture request the lift moves on once this much time has passed: the simulator renders at its
    # next tick and perception ranges each frame with /tf at its stamp, so the detections need not be back
    # before the lift moves (they are collected after the last view).
    capture_hold_s: float = 0.1
    server_retry_s: float = 2.0  # arm/pick absent: try again after this
    drive_timeout_margin_s: float = 30.0  # a drive may take distance / max_speed + this
    lift_keep_band_m: float = 0.05  # keep the current lift when it is this close to the best one
    arm_start: tuple[float, ...] = (0.4, 0.0, 2.2, -2.2, 0.0)  # joint vector an optimised tour starts from
    arm_via: tuple[float, ...] = ()  # joint vector every move passes (NaN = keep), e.g. over the bin

    @property
    def sources(self) -> tuple[str, ...]:
        """The global sources that global_source selects, in SOURCES order."""
        return SOURCES if self.global_source == "both" else (self.global_source,)

    @property
    def stereo_range_m(self) -> float:
        """The stereo pair's observation range in effect (m)."""
        return self.stereo_max_observation_range_m or self.max_observation_range_m

    @property
    def ray_origins_in_base_link(self) -> tuple[tuple[str, tuple[float, float, float]], ...]:
        """Camera position in base_link of each source fused along its viewing ray (size-prior depth)."""
        if self.fixed_ray_fusion and self.fixed_camera_xyz is not None and "fixed" in self.sources:
            return (("fixed", self.fixed_camera_xyz),)
        return ()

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
        if self.global_source not in GLOBAL_SOURCES:
            raise PlanningConfigError(
                f"global_source must be one of {', '.join(GLOBAL_SOURCES)}, got {self.global_source!r}")
        if any(s not in SOURCES for s in self.lift_sources):
            raise PlanningConfigError(f"lift_sources must be a subset of {SOURCES}, got {self.lift_sources}")
        xyz = self.fixed_camera_xyz
        if xyz is not None and (len(xyz) != 3 or not all(math.isfinite(v) for v in xyz)
                                or "fixed" in self.lift_sources):
            raise PlanningConfigError(
                f"fixed_camera_xyz: the fixed camera must not ride on the lift and needs 3 finite coordinates, "
                f"got {xyz}")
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
        if not (math.isfinite(self.stereo_max_observation_range_m) and self.stereo_max_observation_range_m >= 0):
            raise PlanningConfigError(
                f"stereo_max_observation_range_m must be >= 0, got {self.stereo_max_observation_range_m}")
        for name in ("max_observation_range_m", "lift_tolerance_m", "lift_timeout_s", "survey_timeout_s",
                     "odom_timeout_s", "pick_timeout_s", "server_retry_s", "drive_timeout_margin_s",
                     "late_array_timeout_s", "arm_idle_timeout_s", "goal_accept_timeout_s", "arm_lost_grace_s",
                     "arm_silent_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise PlanningConfigError(f"{name} must be finite and > 0, got {v}")
        if len(self.arm_start) != 5 or len(self.joint_max_speed) != 5 or len(self.arm_via) not in (0, 5):
            raise PlanningConfigError("arm_start and joint_max_speed need 5 values, arm_via 0 or 5")
        if not 0.0 <= self.moving_survey_lead_m < self.spacing_m:
            raise PlanningConfigError(f"moving_survey_lead_m must lie in [0, the survey spacing {self.spacing_m} m), "
                                      f"got {self.moving_survey_lead_m}")
