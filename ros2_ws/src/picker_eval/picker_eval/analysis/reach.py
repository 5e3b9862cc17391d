"""True reach of a fruit: can the robot's own kinematics place the palm at it from a stop its planner could
choose along its path (evaluation only: the fruit's true position).

A fruit is in reach when, for some stop on a segment of the planner's path (planner/path; the chassis
track from odom when the bag has no path), both hold:
- the planner would consider it: its lateral offset from the arm base fits the pick box's |y| range with
  the planner's slack, and some lift height puts it in the box's z range (the planner's candidate filter,
  picker_core.planning.stop_rule.PickBox.lateral_ok and lift_interval);
- the arm can pick it from there: picker_core.servo.pick.plan_for_target finds one lift with the
  pre-position and the contact pose reachable within joint limits (the reach check the planner and
  arm_servo apply to every goal, picker_core.planning.robot_model.ArmModel.reach_check).
The stops tried are those that put the fruit inside the pick box's x extent or up to the planner's
reposition distance beyond it (a fruit out of reach from its window gets a stop of its own that far),
every REACH_STEP_M along the segment, nearest to the fruit first. Transfer legs between aisles are
segments of the path too; they run beyond the rows' ends and reach nothing in the scenarios we have.

The robot model is robot.yaml through picker_core.resources and the planner's and arm's default
parameters (HarvestParams, PickParams): a run with other values of lateral_slack_m or reposition_max_m is
judged by the defaults. A fruit that was picked is in reach by definition (callers add it).
Held by tests/unit/test_eval_reach.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from picker_core.planning.config import HarvestParams
from picker_core.planning.robot_model import ArmModel, PlannerRobot
from picker_core.planning.stop_rule import PickBox, lift_interval

REACH_STEP_M = 0.02  # spacing of the stops tried along a segment (m)
MIN_SEGMENT_M = 0.05  # path pieces shorter than this (corners, the odom track's jitter) are merged


@dataclass(frozen=True)
class ReachModel:
    """What the reach test needs of the robot and its planner (m)."""

    arm: ArmModel
    arm_base_xyz: tuple[float, float, float]  # at lift 0, in base_link
    box: PickBox
    lift_range: tuple[float, float]
    lateral_slack_m: float
    reposition_max_m: float

    @classmethod
    def load(cls, config_dir: str = "") -> ReachModel:
        """robot.yaml (picker_core.resources, or `config_dir`) with the planner's default parameters."""
        robot = PlannerRobot.load(config_dir)
        hp = HarvestParams()
        return cls(ArmModel(robot.arm), robot.arm_base_in_base_link, PickBox(),
                   (robot.arm.lower[0], robot.arm.upper[0]), hp.lateral_slack_m, hp.reposition_max_m)

    def band_reason(self, y_arm: float, z_arm0: float) -> str:
        """Why the planner never considers a fruit at lateral y and height z above the arm base at lift 0
        ('' when it does)."""
        if not self.box.lateral_ok(y_arm, self.lateral_slack_m):
            return "outside the pick box's lateral range"
        if lift_interval(z_arm0, self.box, self.lift_range) is None:
            return "outside the lift range"
        return ""


@dataclass(frozen=True)
class Segment:
    """A straight piece of the path in the truth frame: start, unit direction, length (m)."""

    start: NDArray[np.float64]
    direction: NDArray[np.float64]
    length: float


def segments(points: Sequence[tuple[float, float]]) -> list[Segment]:
    """Straight pieces of a polyline, pieces shorter than MIN_SEGMENT_M merged into the next."""
    pts = [np.asarray(p, dtype=np.float64) for p in points]
    out: list[Segment] = []
    if not pts:
        return out
    anchor = pts[0]
    for p in pts[1:]:
        d = p - anchor
        n = float(np.hypot(d[0], d[1]))
        if n < MIN_SEGMENT_M:
            continue
        out.append(Segment(anchor, d / n, n))
        anchor = p
    return out


def track_polyline(odom: Sequence[tuple[float, float, float, float]]) -> list[tuple[float, float]]:
    """The chassis track (odom x, y) thinned to points MIN_SEGMENT_M apart, its last point kept."""
    out: list[tuple[float, float]] = []
    for _t, x, y, _yaw in odom:
        if not out or math.hypot(x - out[-1][0], y - out[-1][1]) >= MIN_SEGMENT_M:
            out.append((x, y))
    if odom and out[-1] != (odom[-1][1], odom[-1][2]):
        out.append((odom[-1][1], odom[-1][2]))
    return out


@dataclass(frozen=True)
class ReachResult:
    in_reach: bool
    reason: str  # '' when in reach, else why not (the closest attempt's reason)
    stop_xy: tuple[float, float] | None = None  # a stop it can be picked from


def fruit_reach(model: ReachModel, segs: Sequence[Segment], position: NDArray[np.float64]) -> ReachResult:
    """Whether the arm can pick a fruit at `position` (truth frame, m) from a stop on `segs`."""
    ax, ay, az = model.arm_base_xyz
    reasons: list[tuple[float, str]] = []
    lo = model.box.x_min - model.reposition_max_m
    hi = model.box.x_max + model.reposition_max_m
    for seg in segs:
        rel = position[:2] - seg.start
        along = float(rel @ seg.direction)
        left = float(seg.direction[0] * rel[1] - seg.direction[1] * rel[0])
        why = model.band_reason(left - ay, float(position[2]) - az)
        if why:
            reasons.append((abs(left), why))
            continue
        # Stops s on [0, length] with the fruit at x = along - s - ax in [lo, hi], nearest x = 0 first.
        s_lo, s_hi = max(0.0, along - ax - hi), min(seg.length, along - ax - lo)
        if s_lo > s_hi:
            reasons.append((abs(left), "beyond the ends of the path"))
            continue
        s_best = min(max(along - ax, s_lo), s_hi)
        n = int(math.floor((s_hi - s_lo) / REACH_STEP_M)) + 1
        stops = sorted({round(s_lo + k * REACH_STEP_M, 6) for k in range(n)} | {s_best, s_hi},
                       key=lambda s: abs(s - s_best))
        first_why = ""
        for s in stops:
            x_base = along - s
            p_base = np.array([x_base, left, float(position[2])])
            why_not = model.arm.reach_check(p_base)
            if why_not is None:
                xy = seg.start + s * seg.direction
                return ReachResult(True, "", (float(xy[0]), float(xy[1])))
            first_why = first_why or why_not
        reasons.append((abs(left), f"arm: {first_why}"))
    if not reasons:
        return ReachResult(False, "no path")
    return ReachResult(False, min(reasons)[1])
