"""The kinematic lower bound of a pick and of an aisle: the least time the robot's own limits allow for the
sequence of moves a pick makes (pure, no rclpy).

A pick's moves (picker_core.servo.pick_fsm): pre-position (from where the arm rests: over the bin after the
previous pick, or folded after a drive) -> approach from the standoff to contact -> grasp (fingers close)
-> detach (pull back) -> store (over the bin) -> release (fingers open); the return to the folded pose
happens while the chassis drives on. The bound takes every axis at its speed and acceleration limit
(config/robot.yaml), each joint on its own time-optimal profile (not synchronised), and lets motions
overlap where the geometry allows:
- the chassis drive carries the folded arm's lift and waist to the first pick's pre-position and the
  return (stow) after the last pick: the first pick of a stop pays only its shoulder, elbow and wrist;
- detach and store are one motion: a joint passes the detach pose without stopping unless it reverses
  there (`joint_path_time`).
The arm is at rest where the task needs it: at the pre-position (the approach starts from the standoff),
at contact (the fingers close) and over the bin (they open). Fingers: their speed limit over the travel
from the open gap to the fruit's diameter.
An aisle: its length driven from rest to rest at the chassis limits (one trapezoid; every stop on the
way only adds time). The chassis stands while the arm works, so a run takes at least the sum of the
aisles' drive bounds and the picks' bounds.
Tests: tests/unit/test_motion_bound.py; against recorded bags: tests/unit/test_bound_vs_bags.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.motion.profile import MotionError, trapezoid_time
from picker_core.robot_config import RobotConfig

FloatArray = NDArray[np.float64]
N_JOINTS = 5
LIFT, WAIST = 0, 1
FOLDED_ARM_JOINTS = (2, 3, 4)  # shoulder, elbow, wrist: what unfolds after a drive


@dataclass(frozen=True)
class MotionLimits:
    """The robot's motion limits (robot.yaml): joints in JOINT_NAMES order (m or rad, per s, per s^2),
    the chassis along the aisle, the fingers."""

    joint_speed: tuple[float, ...]
    joint_accel: tuple[float, ...]
    chassis_speed: float
    chassis_accel: float
    finger_speed: float
    finger_open_gap: float

    def __post_init__(self) -> None:
        if len(self.joint_speed) != N_JOINTS or len(self.joint_accel) != N_JOINTS:
            raise MotionError("joint_speed and joint_accel need 5 values (lift, waist, shoulder, elbow, wrist)")
        vals = (*self.joint_speed, *self.joint_accel, self.chassis_speed, self.chassis_accel, self.finger_speed)
        if not all(math.isfinite(v) and v > 0 for v in vals):
            raise MotionError(f"motion limits must be finite and > 0, got {vals}")

    @classmethod
    def from_robot(cls, robot: RobotConfig) -> MotionLimits:
        return cls(joint_speed=tuple(robot.arm.max_joint_speed), joint_accel=tuple(robot.arm.max_joint_accel),
                   chassis_speed=robot.chassis.max_linear_speed, chassis_accel=robot.chassis.max_linear_accel,
                   finger_speed=robot.gripper.finger_speed, finger_open_gap=robot.gripper.open_gap)

    @property
    def speed_array(self) -> FloatArray:
        return np.asarray(self.joint_speed, dtype=float)

    @property
    def accel_array(self) -> FloatArray:
        return np.asarray(self.joint_accel, dtype=float)


def joint_path_time(values: Sequence[float], v_max: float, a_max: float) -> float:
    """Least time (s) for one axis to pass `values` in order, at rest at the first and the last: it passes
    a waypoint at speed while its motion keeps its direction and stops where it reverses, so the time is
    the sum of the trapezoids of its monotone runs."""
    pts = [float(v) for v in values]
    if not all(math.isfinite(v) for v in pts):
        raise MotionError(f"waypoints must be finite, got {pts}")
    total, run, direction = 0.0, 0.0, 0.0
    for a, b in zip(pts, pts[1:]):
        step = b - a
        if step == 0.0:
            continue
        sign = math.copysign(1.0, step)
        if direction and sign != direction:
            total += trapezoid_time(run, v_max, a_max)
            run = 0.0
        direction = sign
        run += abs(step)
    return total + (trapezoid_time(run, v_max, a_max) if run > 0.0 else 0.0)


def segment_time(waypoints: Sequence[ArrayLike], limits: MotionLimits,
                 joints: Sequence[int] = tuple(range(N_JOINTS))) -> float:
    """Least time (s) of a move through joint-space `waypoints`, at rest at both ends: the slowest of
    `joints`, each on its own time-optimal path (joint_path_time)."""
    qs = np.array([np.asarray(w, dtype=float).reshape(N_JOINTS) for w in waypoints])
    if len(qs) < 2:
        return 0.0
    v, a = limits.speed_array, limits.accel_array
    return max((joint_path_time(qs[:, j].tolist(), float(v[j]), float(a[j])) for j in joints), default=0.0)


def finger_time(diameter_m: float, limits: MotionLimits) -> float:
    """Least time (s) for the fingers to travel between the open gap and a fruit of `diameter_m` (each
    finger covers half the difference at its speed limit); 0 when the diameter is unknown."""
    if not (math.isfinite(diameter_m) and diameter_m > 0):
        return 0.0
    return max(0.0, 0.5 * (limits.finger_open_gap - diameter_m)) / limits.finger_speed


def drive_time(distance_m: float, limits: MotionLimits) -> float:
    """Least time (s) to drive `distance_m` along the aisle from rest to rest at the chassis limits."""
    return trapezoid_time(distance_m, limits.chassis_speed, limits.chassis_accel)


@dataclass(frozen=True)
class PickPoses:
    """The joint vectors of one pick's moves (JOINT_NAMES order): where the arm rests before it, the
    pre-position, contact, the end of the detach pull and the store pose over the bin."""

    start: tuple[float, ...]
    pre: tuple[float, ...]
    contact: tuple[float, ...]
    detach: tuple[float, ...]
    store: tuple[float, ...]
    after_drive: bool = False  # the first pick of a stop: lift and waist moved during the drive
    diameter_m: float = math.nan

    @classmethod
    def of(cls, start: ArrayLike, pre: ArrayLike, contact: ArrayLike, detach: ArrayLike, store: ArrayLike,
           after_drive: bool = False, diameter_m: float = math.nan) -> PickPoses:
        def vec(x: ArrayLike, name: str) -> tuple[float, ...]:
            a = np.asarray(x, dtype=float).reshape(-1)
            if a.shape != (N_JOINTS,) or not np.all(np.isfinite(a)):
                raise MotionError(f"{name} needs 5 finite joint values, got {a.tolist()}")
            return tuple(float(v) for v in a)

        return cls(vec(start, "start"), vec(pre, "pre"), vec(contact, "contact"), vec(detach, "detach"),
                   vec(store, "store"), bool(after_drive), float(diameter_m))


@dataclass(frozen=True)
class PickBound:
    """The least time of each of a pick's moves (s)."""

    pre_position_s: float
    approach_s: float
    grasp_s: float
    detach_store_s: float
    release_s: float
    phases: dict[str, float] = field(default_factory=dict)  # the same, by pick_fsm phase name

    @property
    def total_s(self) -> float:
        return self.pre_position_s + self.approach_s + self.grasp_s + self.detach_store_s + self.release_s


def pick_bound(poses: PickPoses, limits: MotionLimits) -> PickBound:
    """The kinematic lower bound of one pick (see the module docstring for what overlaps)."""
    pre_joints = FOLDED_ARM_JOINTS if poses.after_drive else tuple(range(N_JOINTS))
    pre = segment_time([poses.start, poses.pre], limits, pre_joints)
    approach = segment_time([poses.pre, poses.contact], limits)
    fingers = finger_time(poses.diameter_m, limits)
    carry = segment_time([poses.contact, poses.detach, poses.store], limits)
    phases = {"pre_position": pre, "approach": approach, "grasp": fingers, "detach+store": carry,
              "release": fingers}
    return PickBound(pre, approach, fingers, carry, fingers, phases)


@dataclass(frozen=True)
class RunBound:
    """The bound of a run: its picks' and its aisles' drives (s)."""

    picks_s: tuple[float, ...]
    aisles_s: tuple[float, ...]

    @property
    def total_s(self) -> float:
        return sum(self.picks_s) + sum(self.aisles_s)

    def per_fruit_s(self) -> float | None:
        """The run's bound over its picks (the figure cycle_over_bound divides by); None without picks."""
        return self.total_s / len(self.picks_s) if self.picks_s else None


def run_bound(picks: Sequence[PickPoses], aisle_lengths_m: Sequence[float], limits: MotionLimits) -> RunBound:
    return RunBound(tuple(pick_bound(p, limits).total_s for p in picks),
                    tuple(drive_time(d, limits) for d in aisle_lengths_m))
