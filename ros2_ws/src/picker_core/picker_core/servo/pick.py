"""Joint-space poses of a pick around the servo (pure, no rclpy): pre-position, detach, store, home.

- Pre-position (the rotation stage of Shi's scheme): the global estimate on the horizontal, radial
  approach axis at `pre_standoff_m` in front of the palm, lift chosen by kinematics.plan_pick so the fruit
  is 0.15-0.45 m above the arm base; the contact pose (standoff = fruit radius + beam distance) must be
  reachable at the same lift, otherwise the goal is UNREACHABLE before anything moves.
- Detach: pull the palm straight back along the approach axis (the stem breaks under the pull) and bend
  the wrist; the arm cannot roll about the approach axis, so "twist" is a wrist pitch.
- Store: palm pointing down over one of the bin's release slots, on the fruit's side.
- Home: a tucked pose on the fruit's side.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.kinematics import (
    ArmGeometry,
    KinematicsError,
    PickPlan,
    UnreachableError,
    as_joint_vector,
    forward,
    plan_pick,
    planar_ik,
)
from picker_core.motion.profile import LineProfile
from picker_core.params import param

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PickTuning:
    """The pick poses a deployment tunes (m); the arm_servo node declares them as its parameters."""

    pre_standoff_m: float = field(
        default=0.10,
        metadata=param("fruit distance ahead of the palm after pre-positioning (m)", range=(0.06, 0.3)),
    )
    # Tried first: from farther back the hand camera still sees a fruit whose global estimate is 5 cm off;
    # pre_standoff_m where it is out of reach.
    pre_standoff_preferred_m: float = field(
        default=0.13,
        metadata=param("pre-positioning distance tried first (wider hand view; pre_standoff_m if out of reach)",
                       range=(0.06, 0.3)),
    )
    pre_standoff_stereo_m: float = field(
        default=0.13,
        metadata=param("pre-positioning distance tried first for a target with a stereo estimate (cm-accurate: "
                       "less to approach; fixed-camera-only targets keep pre_standoff_preferred_m)",
                       range=(0.06, 0.3)),
    )
    # Last resort for low fruit close to the waist (lift at its bottom, the elbow at its limit): the hand
    # camera sees little of the fruit from there and the servo hands over to the blind approach early.
    pre_standoff_min_m: float = field(
        default=0.08,
        metadata=param("last-resort pre-positioning distance (low fruit near the waist; >= pre_standoff_m: off)",
                       range=(0.05, 0.3)),
    )
    store_pose_least_time: bool = field(
        default=True,
        metadata=param("store pose: of the lift and palm heights that reach the bin slot, the one reached "
                       "soonest from the detach pose (false: the lift nearest where it is)"),
    )
    # The bin centre is informational: the release points are bin_slots_xy (test_pick_store.py).
    bin_x: float = field(default=-0.21, metadata=param("bin centre x in base_link (m)", range=(-1.0, 1.0)))
    bin_y: float = field(default=0.0, metadata=param("bin centre y in base_link (m)", range=(-1.0, 1.0)))


@dataclass(frozen=True)
class PickParams(PickTuning):
    """PickTuning plus the fixed pick geometry. Distances in m, angles in rad."""

    beam_distance_m: float = 0.01  # photoelectric trigger distance (Shi l = 1 cm)
    default_diameter_m: float = 0.07  # when the goal carries no diameter
    detach_pull_m: float = 0.07
    detach_wrist_bend_rad: float = 0.35
    # Release points over the bin (base_link x, |y|), used in turn so that fruit do not pile up under one
    # drop point; y takes the picked fruit's side (less waist travel). Slots the waist range cannot face
    # are clipped to its limit.
    # Six per side, >= 7 cm apart, the first three far apart: two layers in the 15 cm bin hold 12 per side.
    bin_slots_xy: tuple[tuple[float, float], ...] = (
        (-0.155, 0.155), (-0.29, 0.155), (-0.22, 0.035), (-0.225, 0.12), (-0.155, 0.08), (-0.29, 0.06),
    )
    store_min_palm_z_m: float = 0.60  # palm height over the bin (walls end at 0.45 m)
    home_shoulder_rad: float = math.radians(120.0)
    home_elbow_rad: float = math.radians(-120.0)

    def for_estimate(self, stereo: bool) -> PickParams:
        """The params for one target: a stereo estimate (cm-accurate) tries pre_standoff_stereo_m first."""
        return replace(self, pre_standoff_preferred_m=self.pre_standoff_stereo_m) if stereo else self


def contact_standoff(diameter_m: float, params: PickParams) -> float:
    d = diameter_m if math.isfinite(diameter_m) and diameter_m > 0 else params.default_diameter_m
    return 0.5 * d + params.beam_distance_m


def plan_for_target(
    geom: ArmGeometry, target_base: ArrayLike, diameter_m: float, params: PickParams
) -> PickPlan:
    """Pre-position and contact both reachable at one lift (the preferred, farther pre-position first);
    raises UnreachableError with the reason."""
    contact = contact_standoff(diameter_m, params)
    tries = [params.pre_standoff_m]
    if params.pre_standoff_preferred_m > params.pre_standoff_m:
        tries.insert(0, params.pre_standoff_preferred_m)
    if contact < params.pre_standoff_min_m < params.pre_standoff_m:
        tries.append(params.pre_standoff_min_m)
    for pre in tries[:-1]:
        try:
            return plan_pick(geom, target_base, [pre, contact])
        except UnreachableError:
            pass
    return plan_pick(geom, target_base, [tries[-1], contact])


def side_of(geom: ArmGeometry, target_base: ArrayLike) -> float:
    """+1 for a target on the left of the arm base (y > 0), -1 on the right."""
    p = np.asarray(target_base, dtype=float).reshape(3)
    return 1.0 if p[1] - geom.waist_axis_xy[1] >= 0.0 else -1.0


def detach_configuration(geom: ArmGeometry, q_contact: ArrayLike, params: PickParams) -> FloatArray:
    """Palm pulled back `detach_pull_m` along its approach axis (same pitch), wrist bent upwards."""
    q = as_joint_vector(q_contact)
    t = forward(geom, q)
    approach = t[:3, 2]
    pitch = math.asin(float(np.clip(approach[2], -1.0, 1.0)))
    p = t[:3, 3] - params.detach_pull_m * approach
    rel = p[:2] - geom.waist_axis_xy
    radial = float(rel @ np.array([math.cos(q[1]), math.sin(q[1])]))
    height = float(p[2] - geom.arm_base_z(float(q[0])))
    sol = planar_ik(geom, radial, height, pitch)
    if sol is None:
        raise KinematicsError(f"detach pose out of reach (radial {radial:.3f} m, height {height:.3f} m)")
    out = np.array([q[0], q[1], *sol])
    out[4] += params.detach_wrist_bend_rad
    return np.clip(out, geom.lower_array, geom.upper_array)


def move_time_s(geom: ArmGeometry, q_from: FloatArray, q_to: FloatArray) -> float:
    """Time (s) of the minimum-time straight joint-space move at the joints' limits (speed only when
    robot.yaml gives no accelerations)."""
    accels = geom.max_accel_array
    if accels is None:
        return float(np.max(np.abs(q_to - q_from) / geom.max_speed_array))
    return LineProfile.plan(q_from, q_to, geom.max_speed_array, accels).duration_s


def store_slot_xy(side: float, params: PickParams, slot: int) -> tuple[float, float]:
    """Release point (base_link x, y) of bin slot `slot` (cycled) on `side` (+1 left, -1 right)."""
    x, y = params.bin_slots_xy[slot % len(params.bin_slots_xy)]
    return x, math.copysign(abs(y), side)


def store_configuration(
    geom: ArmGeometry, side: float, params: PickParams, lift_now: float, slot: int = 0,
    q_from: ArrayLike | None = None,
) -> FloatArray:
    """Palm pointing down over bin slot `slot` (on the fruit's side), at one of the allowed palm heights.
    Among the lift heights and palm heights that reach it: with `q_from` (where the move starts) and
    `params.store_pose_least_time`, the one the minimum-time line profile reaches soonest from q_from (the
    next pick's pre-position usually returns to that side of the canopy, so the way back is short too; ties:
    the lift nearer `lift_now`); otherwise the lift as close to `lift_now` as the height constraint allows."""
    x, y = store_slot_xy(side, params, slot)
    rel = np.array([x, y]) - geom.waist_axis_xy
    waist = float(np.clip(math.atan2(rel[1], rel[0]), geom.lower[1] + 1e-3, geom.upper[1] - 1e-3))
    radial = float(np.hypot(rel[0], rel[1]))
    q0 = as_joint_vector(q_from) if q_from is not None and params.store_pose_least_time else None
    best: tuple[float, FloatArray] | None = None
    for lift in np.linspace(geom.lower[0], geom.upper[0], 49):
        for z_palm in (
            params.store_min_palm_z_m,
            params.store_min_palm_z_m + 0.05,
            params.store_min_palm_z_m + 0.1,
        ):
            sol = planar_ik(geom, radial, z_palm - geom.arm_base_z(float(lift)), -math.pi / 2)
            if sol is None:
                continue
            q = np.array([lift, waist, *sol])
            if np.any(q < geom.lower_array) or np.any(q > geom.upper_array):
                continue
            cost = abs(float(lift) - lift_now)
            if q0 is not None:
                cost = move_time_s(geom, q0, q) + 1e-3 * cost
            if best is None or cost < best[0]:
                best = (cost, q)
    if best is None:
        raise UnreachableError((x, y, params.store_min_palm_z_m), "no store pose over the bin")
    return best[1]


def home_configuration(geom: ArmGeometry, side: float, lift: float, params: PickParams) -> FloatArray:
    q = np.array([lift, side * math.pi / 2, params.home_shoulder_rad, params.home_elbow_rad, 0.0])
    return np.clip(q, geom.lower_array, geom.upper_array)
