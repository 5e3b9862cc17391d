"""Kinematics of the lift + 4-joint arm (Shi et al. 2020, Table 1 D-H), pure and typed (no rclpy).

Joint vector `q` (this order everywhere, as in joint_states): lift (m, prismatic along base_link z),
waist theta1, shoulder theta2, elbow theta3, wrist theta4 (rad, the D-H angles of Shi Table 1).

Frames
- base_link: chassis centre on the ground, x forward, y left, z up.
- arm_base_link = D-H frame {0}: at `lift_origin + [0, 0, lift] + arm_base_offset` in base_link, axes
  aligned with base_link. Waist zero points along +x, +90 deg along +y (left).
- D-H frames {1}..{4} by eq. 1-2 (rod 1: a=0, alpha=90 deg, d=d1; rods 2-4: a2, a3, a4, alpha=0).
  Palm position (eq. 3 with eq. 6's y-row typo fixed): x = c1 r, y = s1 r,
  z = d1 + a2 s2 + a3 s23 + a4 s234, r = a2 c2 + a3 c23 + a4 c234.
- tool_link (as in the URDF, sim/picker_world/urdf.py): D-H frame {4} moved by palm_offset along x4, so
  +x = the approach axis (direction of the last link), +z = the joint axes, origin = palm centre.
- palm frame (what `forward` returns; z = approach axis): the same origin with camera-optical axes:
  z_palm = x4 (approach), x_palm = z4 (the joint axes: image right when the arm faces forward),
  y_palm = -y4 (image down when the approach is horizontal); tool_link_R_palm = TOOL_LINK_R_PALM. The hand
  camera sits at the palm centre looking along the approach axis, so palm_T_hand_camera_optical is the
  identity unless the camera is mounted off-centre (`ArmGeometry.palm_T_camera`).

Twists are [v (m/s); w (rad/s)] of the palm centre, expressed in base_link unless a name says otherwise.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray

JOINT_NAMES: tuple[str, ...] = ("lift_joint", "waist_joint", "shoulder_joint", "elbow_joint", "wrist_joint")
N_JOINTS = 5

if TYPE_CHECKING:
    from picker_core.robot_config import RobotConfig

FloatArray = NDArray[np.float64]


class KinematicsError(ValueError):
    """Inconsistent geometry, a malformed joint vector, or an impossible kinematic request."""


class UnreachableError(KinematicsError):
    """The IK found no configuration within joint limits; `reason` says which constraint failed."""

    def __init__(self, target: Sequence[float], reason: str) -> None:
        t = ", ".join(f"{v:.3f}" for v in target)
        super().__init__(f"target ({t}) m in base_link is unreachable: {reason}")
        self.target = tuple(float(v) for v in target)
        self.reason = reason


@dataclass(frozen=True)
class ArmGeometry:
    """Everything the kinematics needs, in SI units; build it with `from_config` (or `from_robot_config`
    from a parsed mapping)."""

    lift_origin_xyz: tuple[float, float, float]
    arm_base_offset_xyz: tuple[float, float, float]
    d1: float
    a2: float
    a3: float
    a4: float
    lower: tuple[float, float, float, float, float]
    upper: tuple[float, float, float, float, float]
    max_speed: tuple[float, float, float, float, float]
    palm_offset: float = 0.0
    # Hand camera optical frame in the palm frame (identity: camera at the palm centre, along the approach).
    palm_T_camera: tuple[tuple[float, ...], ...] = field(
        default=((1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0))
    )

    def __post_init__(self) -> None:
        for name in ("d1", "a2", "a3", "a4"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise KinematicsError(f"arm.{name} must be finite and >= 0, got {v}")
        if len(self.lower) != N_JOINTS or len(self.upper) != N_JOINTS or len(self.max_speed) != N_JOINTS:
            raise KinematicsError(
                "joint limits and speeds need 5 values (lift, waist, shoulder, elbow, wrist)"
            )
        for name, lo, hi, vmax in zip(JOINT_NAMES, self.lower, self.upper, self.max_speed):
            if not lo < hi:
                raise KinematicsError(f"{name}: empty range [{lo}, {hi}]")
            if not vmax > 0.0:
                raise KinematicsError(f"{name}: max speed must be > 0, got {vmax}")
        t = np.asarray(self.palm_T_camera, dtype=float)
        if t.shape != (4, 4) or not np.allclose(t[:3, :3] @ t[:3, :3].T, np.eye(3), atol=1e-6):
            raise KinematicsError("palm_T_camera must be a 4x4 rigid transform")

    @classmethod
    def from_robot_config(cls, data: Mapping[str, Any]) -> ArmGeometry:
        """From the parsed mapping of config/robot.yaml (sections lift, arm, gripper)."""
        try:
            lift, arm, grip = data["lift"], data["arm"], data["gripper"]
            lower = (
                lift["range"][0],
                arm["waist_range"][0],
                arm["shoulder_range"][0],
                arm["elbow_range"][0],
                arm["wrist_range"][0],
            )
            upper = (
                lift["range"][1],
                arm["waist_range"][1],
                arm["shoulder_range"][1],
                arm["elbow_range"][1],
                arm["wrist_range"][1],
            )
            speeds = tuple(float(v) for v in arm["max_joint_speed"])
            if len(speeds) != N_JOINTS:
                raise KinematicsError(f"arm.max_joint_speed needs 5 values, got {len(speeds)}")
            return cls(
                lift_origin_xyz=_vec3(lift["origin_xyz"], "lift.origin_xyz"),
                arm_base_offset_xyz=_vec3(arm["base_offset_xyz"], "arm.base_offset_xyz"),
                d1=float(arm["d1"]),
                a2=float(arm["a2"]),
                a3=float(arm["a3"]),
                a4=float(arm["a4"]),
                lower=tuple(float(v) for v in lower),  # type: ignore[arg-type]
                upper=tuple(float(v) for v in upper),  # type: ignore[arg-type]
                max_speed=speeds,  # type: ignore[arg-type]
                palm_offset=float(grip.get("palm_offset", 0.0)),
            )
        except KeyError as exc:
            raise KinematicsError(f"robot config is missing key {exc}") from exc

    @classmethod
    def from_config(cls, robot: RobotConfig) -> ArmGeometry:
        """From robot.yaml as loaded by picker_core.robot_config (the nodes' one route to the geometry)."""
        lift, arm = robot.lift, robot.arm
        return cls(
            lift_origin_xyz=lift.origin_xyz,
            arm_base_offset_xyz=arm.base_offset_xyz,
            d1=arm.d1,
            a2=arm.a2,
            a3=arm.a3,
            a4=arm.a4,
            lower=robot.joint_lower,  # type: ignore[arg-type]
            upper=robot.joint_upper,  # type: ignore[arg-type]
            max_speed=arm.max_joint_speed,
            palm_offset=robot.gripper.palm_offset,
        )

    @classmethod
    def from_yaml(cls, path: str | Path) -> ArmGeometry:
        p = Path(path)
        try:
            data = yaml.safe_load(p.read_text())
        except (OSError, yaml.YAMLError) as exc:
            raise KinematicsError(f"cannot read robot config {p}: {exc}") from exc
        if not isinstance(data, dict):
            raise KinematicsError(f"{p} must hold a mapping")
        return cls.from_robot_config(data)

    @property
    def lower_array(self) -> FloatArray:
        return np.asarray(self.lower, dtype=float)

    @property
    def upper_array(self) -> FloatArray:
        return np.asarray(self.upper, dtype=float)

    @property
    def max_speed_array(self) -> FloatArray:
        return np.asarray(self.max_speed, dtype=float)

    @property
    def camera_T(self) -> FloatArray:
        """palm_T_camera as an array."""
        return np.asarray(self.palm_T_camera, dtype=float)

    def arm_base_z(self, lift: float) -> float:
        """Height of arm_base_link (D-H frame {0}) above base_link (m)."""
        return self.lift_origin_xyz[2] + lift + self.arm_base_offset_xyz[2]

    @property
    def waist_axis_xy(self) -> FloatArray:
        """(x, y) of the vertical waist axis in base_link (m)."""
        return np.array(
            [
                self.lift_origin_xyz[0] + self.arm_base_offset_xyz[0],
                self.lift_origin_xyz[1] + self.arm_base_offset_xyz[1],
            ]
        )

    def mid_configuration(self) -> FloatArray:
        return 0.5 * (self.lower_array + self.upper_array)


def _vec3(v: Any, key: str) -> tuple[float, float, float]:
    seq = [float(x) for x in v]
    if len(seq) != 3:
        raise KinematicsError(f"{key} needs 3 numbers, got {len(seq)}")
    return (seq[0], seq[1], seq[2])


def as_joint_vector(q: ArrayLike) -> FloatArray:
    arr = np.asarray(q, dtype=float).reshape(-1)
    if arr.shape != (N_JOINTS,):
        raise KinematicsError(
            f"joint vector needs 5 values (lift, waist, shoulder, elbow, wrist), got {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise KinematicsError(f"joint vector is not finite: {arr}")
    return arr


def joint_vector(names: Sequence[str], positions: Sequence[float]) -> FloatArray | None:
    """The arm's joint positions (JOINT_NAMES order) from a joint_states name/position pair; None when a
    joint is missing, positions are short, or a value is not finite (the message is not the arm's)."""
    idx = {n: i for i, n in enumerate(names)}
    if not all(n in idx for n in JOINT_NAMES) or len(positions) < len(names):
        return None
    q = np.array([positions[idx[n]] for n in JOINT_NAMES], dtype=float)
    return q if np.all(np.isfinite(q)) else None


def dh_matrix(theta: float, d: float, a: float, alpha: float) -> FloatArray:
    """Shi eq. 1: A_i^{i-1} for the standard D-H convention."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


# Palm-frame axes in D-H frame {4} (= tool_link axes): columns x_palm = z4, y_palm = -y4, z_palm = x4.
TOOL_LINK_R_PALM = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])


def base_T_arm_base(geom: ArmGeometry, lift: float) -> FloatArray:
    t = np.eye(4)
    t[0, 3] = geom.lift_origin_xyz[0] + geom.arm_base_offset_xyz[0]
    t[1, 3] = geom.lift_origin_xyz[1] + geom.arm_base_offset_xyz[1]
    t[2, 3] = geom.arm_base_z(lift)
    return t


def dh_frames(geom: ArmGeometry, q: ArrayLike) -> list[FloatArray]:
    """[base_T_frame0, base_T_frame1, ..., base_T_frame4] for joint vector q."""
    qa = as_joint_vector(q)
    frames = [base_T_arm_base(geom, float(qa[0]))]
    params = [
        (qa[1], geom.d1, 0.0, math.pi / 2),
        (qa[2], 0.0, geom.a2, 0.0),
        (qa[3], 0.0, geom.a3, 0.0),
        (qa[4], 0.0, geom.a4, 0.0),
    ]
    for theta, d, a, alpha in params:
        frames.append(frames[-1] @ dh_matrix(float(theta), d, a, alpha))
    return frames


def palm_from_frame4(geom: ArmGeometry, base_T_4: FloatArray) -> FloatArray:
    t = np.eye(4)
    t[:3, :3] = base_T_4[:3, :3] @ TOOL_LINK_R_PALM
    t[:3, 3] = base_T_4[:3, 3] + geom.palm_offset * base_T_4[:3, 0]
    return t


def forward(geom: ArmGeometry, q: ArrayLike) -> FloatArray:
    """base_T_palm: the palm-centre frame with z = approach axis (camera-optical axes), in base_link."""
    return palm_from_frame4(geom, dh_frames(geom, q)[-1])


def base_T_tool_link(geom: ArmGeometry, q: ArrayLike) -> FloatArray:
    """base_T_tool_link as in the URDF: palm centre, x = approach axis."""
    t = dh_frames(geom, q)[-1].copy()
    t[:3, 3] = t[:3, 3] + geom.palm_offset * t[:3, 0]
    return t


def base_T_camera(geom: ArmGeometry, q: ArrayLike) -> FloatArray:
    """base_T_hand_camera_optical."""
    return forward(geom, q) @ geom.camera_T


def palm_position_closed_form(geom: ArmGeometry, q: ArrayLike) -> FloatArray:
    """Shi eq. 3/6 (y row fixed) in base_link, palm_offset included; used to cross-check `forward`."""
    qa = as_joint_vector(q)
    lift, t1, t2, t3, t4 = qa
    reach = geom.a4 + geom.palm_offset
    r = geom.a2 * math.cos(t2) + geom.a3 * math.cos(t2 + t3) + reach * math.cos(t2 + t3 + t4)
    z = geom.d1 + geom.a2 * math.sin(t2) + geom.a3 * math.sin(t2 + t3) + reach * math.sin(t2 + t3 + t4)
    base = base_T_arm_base(geom, float(lift))[:3, 3]
    return base + np.array([math.cos(t1) * r, math.sin(t1) * r, z])


def jacobian(geom: ArmGeometry, q: ArrayLike) -> FloatArray:
    """6x5 geometric Jacobian of the palm centre in base_link: [v; w] = J @ qdot.

    Columns: lift (prismatic along base z), waist (about z0), shoulder (z1), elbow (z2), wrist (z3).
    """
    frames = dh_frames(geom, q)
    p_tool = palm_from_frame4(geom, frames[-1])[:3, 3]
    jac = np.zeros((6, N_JOINTS))
    jac[2, 0] = 1.0
    for i in range(4):
        z_axis = frames[i][:3, 2]
        origin = frames[i][:3, 3]
        jac[:3, i + 1] = np.cross(z_axis, p_tool - origin)
        jac[3:, i + 1] = z_axis
    return jac


def shift_twist_reference(jac_or_twist: FloatArray, offset_base: ArrayLike) -> FloatArray:
    """Move the reference point of a twist (or of a Jacobian's rows) by `offset_base` (m, base_link).

    v_p = v_o + w x (p - o): the linear velocity of a point rigidly attached to the palm at o + offset.
    """
    m = np.array(jac_or_twist, dtype=float)
    r = np.asarray(offset_base, dtype=float).reshape(3)
    skew = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    if m.ndim == 1:
        m[:3] = m[:3] - skew @ m[3:]
    else:
        m[:3, :] = m[:3, :] - skew @ m[3:, :]
    return m


def damped_least_squares(
    jac: FloatArray, task: FloatArray, damping: float, weights: ArrayLike | None = None
) -> FloatArray:
    """qdot minimising ||W^(1/2) (J qdot - task)||^2 + damping^2 ||qdot||^2 (Nakamura / Wampler DLS)."""
    if not (math.isfinite(damping) and damping >= 0.0):
        raise KinematicsError(f"damping must be finite and >= 0, got {damping}")
    j = np.asarray(jac, dtype=float)
    x = np.asarray(task, dtype=float).reshape(-1)
    if j.shape[0] != x.shape[0]:
        raise KinematicsError(f"task has {x.shape[0]} rows, Jacobian {j.shape[0]}")
    w = np.ones(j.shape[0]) if weights is None else np.asarray(weights, dtype=float).reshape(-1)
    if w.shape[0] != j.shape[0] or np.any(w < 0):
        raise KinematicsError("weights must be one non-negative value per task row")
    jw = j.T * w
    lhs = jw @ j + (damping**2) * np.eye(j.shape[1])
    return np.asarray(np.linalg.solve(lhs, jw @ x), dtype=float)


@dataclass(frozen=True)
class SaturationReport:
    limited_by_speed: bool
    limited_by_joint_range: tuple[int, ...]


def saturate_joint_velocity(
    geom: ArmGeometry, q: ArrayLike, qdot: ArrayLike, dt: float, margin: float = 0.0
) -> tuple[FloatArray, SaturationReport]:
    """Clamp qdot so one step of `dt` s stays `margin` inside the joint range, then scale the whole vector
    (keeping its direction) so no joint exceeds its max speed. Non-finite entries are set to zero."""
    if not (math.isfinite(dt) and dt > 0.0):
        raise KinematicsError(f"dt must be finite and > 0, got {dt}")
    qa = as_joint_vector(q)
    v = np.asarray(qdot, dtype=float).reshape(-1).copy()
    if v.shape != (N_JOINTS,):
        raise KinematicsError(f"qdot needs 5 values, got {v.shape}")
    v[~np.isfinite(v)] = 0.0
    lo = geom.lower_array + margin
    hi = geom.upper_array - margin
    limited: list[int] = []
    for i in range(N_JOINTS):
        nxt = qa[i] + v[i] * dt
        if v[i] > 0.0 and nxt > hi[i]:
            v[i] = max(0.0, (hi[i] - qa[i]) / dt)
            limited.append(i)
        elif v[i] < 0.0 and nxt < lo[i]:
            v[i] = min(0.0, (lo[i] - qa[i]) / dt)
            limited.append(i)
    ratio = float(np.max(np.abs(v) / geom.max_speed_array))
    by_speed = ratio > 1.0
    if by_speed:
        v = v / ratio
    return v, SaturationReport(limited_by_speed=by_speed, limited_by_joint_range=tuple(limited))


# ----------------------------------------------------------------------------------------------------------
# Inverse kinematics for a horizontal, radial approach (the pick pose and the pre-position pose).


@dataclass(frozen=True)
class ApproachSolution:
    """Joint vector that puts the target on the (horizontal, radial) approach axis at `standoff` m."""

    q: tuple[float, float, float, float, float]
    standoff: float
    min_margin_rad: float  # smallest distance of a revolute joint to its limit


@dataclass(frozen=True)
class PickPlan:
    """One lift height for which every requested standoff is reachable."""

    lift: float
    height_above_arm_base: float  # target z above arm_base_link (m)
    solutions: tuple[ApproachSolution, ...]

    @property
    def min_margin_rad(self) -> float:
        return min(s.min_margin_rad for s in self.solutions)


def planar_ik(
    geom: ArmGeometry, radial: float, height: float, pitch: float
) -> tuple[float, float, float] | None:
    """(theta2, theta3, theta4) with the palm at (radial, height) m from the waist axis / arm base and the
    last link pitched `pitch` rad above horizontal; elbow branch theta3 < 0 (Table 1); None out of reach."""
    reach = geom.a4 + geom.palm_offset
    wr = radial - reach * math.cos(pitch)
    wz = height - geom.d1 - reach * math.sin(pitch)
    c3 = (wr * wr + wz * wz - geom.a2**2 - geom.a3**2) / (2.0 * geom.a2 * geom.a3)
    if not -1.0 <= c3 <= 1.0:
        return None
    t3 = -math.acos(c3)
    t2 = math.atan2(wz, wr) - math.atan2(geom.a3 * math.sin(t3), geom.a2 + geom.a3 * math.cos(t3))
    t4 = pitch - t2 - t3
    return t2, t3, t4


def _wrap(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


def solve_approach(
    geom: ArmGeometry, target_base: ArrayLike, standoff: float, lift: float
) -> ApproachSolution | str:
    """Joint vector with the target on the horizontal approach axis at `standoff` m from the palm, at a
    given lift; or a string saying which constraint failed."""
    p = np.asarray(target_base, dtype=float).reshape(3)
    if not (geom.lower[0] <= lift <= geom.upper[0]):
        return f"lift {lift:.3f} m outside [{geom.lower[0]}, {geom.upper[0]}]"
    d = p[:2] - geom.waist_axis_xy
    rho = float(np.hypot(d[0], d[1]))
    if rho < 1e-6:
        return "target on the waist axis"
    t1 = math.atan2(d[1], d[0])
    if not (geom.lower[1] <= t1 <= geom.upper[1]):
        return f"waist angle {math.degrees(t1):.1f} deg outside the waist range"
    height = float(p[2]) - geom.arm_base_z(lift)
    sol = planar_ik(geom, rho - standoff, height, 0.0)
    if sol is None:
        return f"radial distance {rho:.3f} m / height {height:.3f} m out of the arm's reach"
    q = np.array([lift, t1, *sol])
    q[4] = _wrap(float(q[4]))
    lo, hi = geom.lower_array, geom.upper_array
    bad = [JOINT_NAMES[i] for i in range(1, N_JOINTS) if not (lo[i] <= q[i] <= hi[i])]
    if bad:
        vals = ", ".join(f"{JOINT_NAMES[i]}={math.degrees(q[i]):.1f} deg" for i in range(1, N_JOINTS))
        return f"joint limits violated ({', '.join(bad)}; {vals})"
    margin = float(np.min(np.minimum(q[1:] - lo[1:], hi[1:] - q[1:])))
    qt = (float(q[0]), float(q[1]), float(q[2]), float(q[3]), float(q[4]))
    return ApproachSolution(q=qt, standoff=standoff, min_margin_rad=margin)


def plan_pick(
    geom: ArmGeometry,
    target_base: ArrayLike,
    standoffs: Sequence[float],
    height_range: tuple[float, float] = (0.15, 0.45),
    n_heights: int = 31,
) -> PickPlan:
    """Choose the lift so the target is `height_range` m above the arm base (Shi eq. 7) and every standoff
    (e.g. pre-position and contact) is reachable with a horizontal radial approach; among the feasible
    heights keep the one with the largest joint-limit margin. Raises UnreachableError with the reason."""
    p = np.asarray(target_base, dtype=float).reshape(3)
    if not np.all(np.isfinite(p)):
        raise UnreachableError(tuple(p), "target position is not finite")
    if not standoffs:
        raise KinematicsError("plan_pick needs at least one standoff")
    best: PickPlan | None = None
    reasons: list[str] = []
    for h in np.linspace(height_range[0], height_range[1], max(2, n_heights)):
        lift = float(p[2] - geom.arm_base_z(0.0) - h)
        sols: list[ApproachSolution] = []
        for s in standoffs:
            r = solve_approach(geom, p, float(s), lift)
            if isinstance(r, str):
                reasons.append(f"h={h:.2f}: {r}")
                break
            sols.append(r)
        else:
            plan = PickPlan(lift=lift, height_above_arm_base=float(h), solutions=tuple(sols))
            if best is None or plan.min_margin_rad > best.min_margin_rad:
                best = plan
    if best is None:
        # The most informative reason is the one for the middle height.
        raise UnreachableError(tuple(p), reasons[len(reasons) // 2] if reasons else "no feasible height")
    return best


def workspace_monte_carlo(
    geom: ArmGeometry,
    rng: np.random.Generator,
    n: int = 4000,
    waist_range: tuple[float, float] | None = None,
) -> FloatArray:
    """Shi Fig. 13: palm positions (n, 3) in arm_base_link for joint angles drawn uniformly in their ranges
    (lift fixed at 0). `waist_range` overrides the configured range (Table 1 uses [-80, 80] deg)."""
    lo, hi = geom.lower_array.copy(), geom.upper_array.copy()
    if waist_range is not None:
        lo[1], hi[1] = waist_range
    u = rng.random((n, 4))
    t = lo[1:] + u * (hi[1:] - lo[1:])
    reach = geom.a4 + geom.palm_offset
    t2, t23, t234 = t[:, 1], t[:, 1] + t[:, 2], t[:, 1] + t[:, 2] + t[:, 3]
    r = geom.a2 * np.cos(t2) + geom.a3 * np.cos(t23) + reach * np.cos(t234)
    z = geom.d1 + geom.a2 * np.sin(t2) + geom.a3 * np.sin(t23) + reach * np.sin(t234)
    return np.stack([np.cos(t[:, 0]) * r, np.sin(t[:, 0]) * r, z], axis=1)
