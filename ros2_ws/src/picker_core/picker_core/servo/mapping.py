"""Camera twist -> end-effector twist (CiH extrinsics, Mehta eq. 11/28) -> joint velocities (5-DOF DLS).

The lift + 4-joint arm has rank 4 at most: its waist yaws the approach axis about the vertical waist axis,
the three parallel pitch joints (and the lift) move it in the arm's vertical plane, so the camera can
neither roll nor translate sideways without yawing. A commanded twist is therefore realised in the
least-squares sense, and the metric matters: the residual is measured on the velocity of the point of the
camera frame that sits at the target (on the ray of the measured pixel at the estimated depth) plus a
small weight on the angular velocity. The target's image motion depends only on that point's velocity
relative to the camera, so the image-plane dynamics the laws were designed for are reproduced to first
order while the unreachable part (yaw that comes with a sideways move) turns the optical axis towards the
target instead of away from it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.kinematics import (
    ArmGeometry,
    SaturationReport,
    damped_least_squares,
    forward,
    jacobian,
    saturate_joint_velocity,
    shift_twist_reference,
)
from picker_core.servo.rotation import skew
from picker_core.servo.types import ServoError

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MappingParams:
    """rot_weight (m): an angular-velocity residual of 1 rad/s costs like rot_weight m/s of point velocity.
    damping: DLS damping (joint units). limit_margin: keep joints this far inside their ranges."""

    rot_weight: float = 0.05
    damping: float = 0.02
    limit_margin: float = 0.01


def camera_to_tool_twist(twist_cam: ArrayLike, palm_T_camera: ArrayLike) -> FloatArray:
    """Body twist of the camera (camera frame) -> body twist of the palm centre (palm frame).

    Same content as Mehta eq. 11/28 (v_c = R_e v_r + [t_e]x R_e w_r, inverted): with R = palm_R_camera and
    t = camera origin in the palm frame, w_t = R w_c and v_t = R v_c + t x (R w_c).
    """
    tw = np.asarray(twist_cam, dtype=float).reshape(6)
    tc = np.asarray(palm_T_camera, dtype=float)
    r, t = tc[:3, :3], tc[:3, 3]
    w_t = r @ tw[3:]
    v_t = r @ tw[:3] + np.cross(t, w_t)
    return np.concatenate([v_t, w_t])


def joint_velocity_for_twist(
    geom: ArmGeometry,
    q: ArrayLike,
    twist_cam: ArrayLike,
    target_cam: ArrayLike | None,
    params: MappingParams,
) -> FloatArray:
    """Unsaturated joint velocities realising the camera body twist `twist_cam` [v (m/s); w (rad/s)].

    target_cam: the target point in the camera frame (m) used as the residual's reference point; None uses
    the camera origin.
    """
    tw = np.asarray(twist_cam, dtype=float).reshape(6)
    if not np.all(np.isfinite(tw)):
        raise ServoError(f"camera twist is not finite: {tw}")
    base_T_tool = forward(geom, q)
    tool_tw = camera_to_tool_twist(tw, geom.camera_T)
    r_bt = base_T_tool[:3, :3]
    v_b, w_b = r_bt @ tool_tw[:3], r_bt @ tool_tw[3:]
    jac = jacobian(geom, q)
    if target_cam is not None:
        p = np.asarray(target_cam, dtype=float).reshape(3)
        if not np.all(np.isfinite(p)):
            raise ServoError(f"target point is not finite: {p}")
        offset_b = base_T_tool[:3, :3] @ (geom.camera_T[:3, :3] @ p + geom.camera_T[:3, 3])
        jac = shift_twist_reference(jac, offset_b)
        v_b = v_b + skew(w_b) @ offset_b
    task = np.concatenate([v_b, w_b])
    weights = np.array([1.0, 1.0, 1.0] + [params.rot_weight**2] * 3)
    return damped_least_squares(jac, task, params.damping, weights)


def command_joint_velocity(
    geom: ArmGeometry,
    q: ArrayLike,
    qdot: ArrayLike,
    dt: float,
    params: MappingParams,
) -> tuple[FloatArray, SaturationReport]:
    """Speed- and range-saturated joint velocities (never above the limits in config/robot.yaml)."""
    return saturate_joint_velocity(geom, q, qdot, dt, params.limit_margin)


def achieved_camera_twist(geom: ArmGeometry, q: ArrayLike, qdot: ArrayLike) -> FloatArray:
    """Camera body twist produced by joint velocities `qdot` (for tests and diagnostics)."""
    base_T_tool = forward(geom, q)
    tw_b = jacobian(geom, q) @ np.asarray(qdot, dtype=float).reshape(5)
    r = base_T_tool[:3, :3]
    v_t, w_t = r.T @ tw_b[:3], r.T @ tw_b[3:]
    tc = geom.camera_T
    r_tc, t_tc = tc[:3, :3], tc[:3, 3]
    # Inverse of camera_to_tool_twist.
    w_c = r_tc.T @ w_t
    v_c = r_tc.T @ (v_t - np.cross(t_tc, w_t))
    return np.concatenate([v_c, w_c])


def is_finite_vector(x: ArrayLike) -> bool:
    a = np.asarray(x, dtype=float)
    return bool(a.size > 0 and np.all(np.isfinite(a))) and not math.isnan(float(a.sum()))
