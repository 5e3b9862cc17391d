"""Chassis motion to a stop on a polyline: rotate in place to the path heading, then follow the line with
an acceleration-limited speed profile that brakes into the stop (target accuracy well under 1 cm).

Pure and clock-free: `step(t_s, pose)` returns a (v m/s, w rad/s) command for base_link. Units SI.
Speed profile: v = min(v_max, sqrt(2 a_b d + c^2) - c) with c = a_b / k_stop (a_b = brake_fraction *
max_accel), floored at `min_speed` until the along-path error d is within `position_tolerance`. It is
sqrt(2 a_b d) at speed and k_stop * d near the stop, and following it never takes more than a_b of
deceleration (min(sqrt(2 a_b d), k_stop d) asks 2 a_b where the two meet: the limiter lags and the robot
overshoots). d is measured from the pose predicted to now: odom `pose_age_s` old, moving at the last
command. |dv/dt| <= max_accel and |dw/dt| <= max_yaw_accel. Steering:
w = k_heading * wrap(heading_path + atan(-k_lateral * lateral) - yaw).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from picker_core.params import param
from picker_core.planning.cruise import Polyline, Pose2D, wrap_angle
from picker_core.planning.errors import PlanningConfigError

MAX_DT_S = 0.1  # a longer gap between steps (pause, late timer) is not credit for a big speed change
MAX_PREDICT_S = 0.2  # older odom is not extrapolated further (the odom watchdog stops the robot at 0.5 s)


@dataclass(frozen=True)
class DriveLimits:
    """The drive's parameters (chassis_planner declares them, same names); robot.yaml's chassis limits bound
    them (picker_core.planning.robot_model)."""

    max_speed: float = field(default=0.5, metadata=param("chassis speed limit (m/s)", range=(0.01, 5.0)))
    max_accel: float = field(default=0.5, metadata=param(
        "chassis acceleration limit (m/s^2)", range=(0.01, 10.0)))
    # Lower makes the last centimetres slow (speed = k_stop x distance); much higher overshoots with 0.1 s
    # of latency.
    k_stop: float = field(default=5.0, metadata=param(
        "final approach gain (1/s): speed = k_stop x distance near the stop", range=(0.5, 20.0)))
    max_yaw_rate: float = field(default=0.8, metadata=param("yaw rate limit (rad/s)", range=(0.01, 5.0)))
    max_yaw_accel: float = field(default=2.0, metadata=param("yaw acceleration limit (rad/s^2)",
                                                             range=(0.01, 20.0)))


@dataclass(frozen=True)
class DriveConfig(DriveLimits):
    """DriveLimits plus the controller's constants."""

    brake_fraction: float = 0.8  # plan braking at this fraction of max_accel (margin for latency)
    min_speed: float = 0.03  # m/s, floor so the robot creeps the last millimetres
    k_lateral: float = 2.0  # rad/m: heading correction per metre of cross-track error
    k_heading: float = 2.0  # 1/s
    position_tolerance: float = 0.004  # m along the path: arrived
    rotate_threshold: float = 0.35  # rad: larger heading errors are removed in place first
    heading_tolerance: float = 0.02  # rad: rotation in place done

    def __post_init__(self) -> None:
        for name in ("max_speed", "max_accel", "max_yaw_rate", "max_yaw_accel", "k_stop", "min_speed",
                     "k_lateral", "k_heading", "position_tolerance", "rotate_threshold", "heading_tolerance"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise PlanningConfigError(f"drive {name} must be finite and > 0, got {v}")
        if not 0.0 < self.brake_fraction <= 1.0:
            raise PlanningConfigError(f"brake_fraction must be in (0, 1], got {self.brake_fraction}")
        if self.min_speed >= self.max_speed:
            raise PlanningConfigError(f"min_speed {self.min_speed} must be < max_speed {self.max_speed}")
        if self.heading_tolerance >= self.rotate_threshold:
            raise PlanningConfigError("heading_tolerance must be smaller than rotate_threshold")


@dataclass(frozen=True)
class DriveCommand:
    v: float  # m/s along base_link x
    w: float  # rad/s about base_link z
    arrived: bool
    s: float  # robot arc length on the line (m)
    along_error: float  # target s - robot s (m)
    lateral: float  # cross-track error, left positive (m)
    mode: str  # "rotate" | "follow" | "arrived"


def _toward(current: float, target: float, max_step: float) -> float:
    return current + max(-max_step, min(max_step, target - current))


class DriveController:
    """Drives to arc length `s_target` of `line`; call `set_goal` then `step` at the control rate."""

    def __init__(self, config: DriveConfig | None = None) -> None:
        self.config = config if config is not None else DriveConfig()
        self._line: Polyline | None = None
        self._s_target = 0.0
        self._v = 0.0
        self._w = 0.0
        self._t: float | None = None
        self._rotating = False

    @property
    def goal(self) -> tuple[Polyline, float] | None:
        return None if self._line is None else (self._line, self._s_target)

    def set_goal(self, line: Polyline, s_target: float, t_s: float | None = None) -> None:
        """New target; `t_s` (now) restarts the acceleration limiter's clock after a pause."""
        if not math.isfinite(s_target):
            raise PlanningConfigError(f"drive target must be finite, got {s_target}")
        self._line = line
        self._s_target = float(s_target)
        self._rotating = False
        if t_s is not None:
            self._t = t_s

    def halt(self, t_s: float) -> None:
        """Forget the goal and the command history (after an emergency stop the robot is at rest)."""
        self._line = None
        self._v = self._w = 0.0
        self._t = t_s

    def step(self, t_s: float, pose: Pose2D, pose_age_s: float = 0.0) -> DriveCommand:
        """Command for now; `pose` was measured `pose_age_s` ago (odom stamp vs now)."""
        c = self.config
        dt = 0.0 if self._t is None else min(max(t_s - self._t, 0.0), MAX_DT_S)
        self._t = t_s
        if self._line is None:
            self._v = _toward(self._v, 0.0, c.max_accel * dt)
            self._w = _toward(self._w, 0.0, c.max_yaw_accel * dt)
            return DriveCommand(self._v, self._w, True, math.nan, 0.0, 0.0, "arrived")
        proj = self._line.project(pose.x, pose.y)
        # The robot kept moving at the last command since the pose was measured.
        ahead = self._v * min(max(pose_age_s, 0.0), MAX_PREDICT_S) if math.isfinite(pose_age_s) else 0.0
        d = self._s_target - (proj.s + ahead)
        direction = 1.0 if d >= 0 else -1.0
        heading_err = wrap_angle(proj.heading - pose.yaw)
        if abs(heading_err) > c.rotate_threshold:
            self._rotating = True
        if self._rotating and abs(heading_err) <= c.heading_tolerance:
            self._rotating = False
        if self._rotating:
            # Stop translating first, then turn on the spot with a braking profile.
            v_des = 0.0
            mag = min(c.max_yaw_rate, math.sqrt(2.0 * c.brake_fraction * c.max_yaw_accel * abs(heading_err)))
            w_des = math.copysign(mag, heading_err)
            mode = "rotate"
        elif abs(d) <= c.position_tolerance:
            v_des, w_des, mode = 0.0, 0.0, "arrived"
        else:
            a_b = c.brake_fraction * c.max_accel
            knee = a_b / c.k_stop
            mag = min(c.max_speed, math.sqrt(2.0 * a_b * abs(d) + knee * knee) - knee)
            v_des = direction * max(mag, c.min_speed)
            # Steer back onto the line; when reversing the correction mirrors.
            desired = proj.heading + math.atan(-c.k_lateral * proj.lateral * direction)
            w_des = max(-c.max_yaw_rate, min(c.max_yaw_rate, c.k_heading * wrap_angle(desired - pose.yaw)))
            mode = "follow"
        self._v = _toward(self._v, v_des, c.max_accel * dt)
        self._w = _toward(self._w, w_des, c.max_yaw_accel * dt)
        arrived = mode == "arrived" and abs(self._v) < 1e-9 and abs(self._w) < 1e-9
        return DriveCommand(self._v, self._w, arrived, proj.s, d, proj.lateral, mode)
