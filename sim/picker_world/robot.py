"""The robot in PyBullet: its multibody (URDF from robot.yaml), the kinematic chassis and the arm's drives.

Chassis: kinematic and acceleration-limited, odometry exact (the base is teleported each step, so
base_link in map is the odometry). Arm (lift, waist, shoulder, elbow, wrist; JOINT_NAMES order, values ==
Shi's D-H variables): a speed- and acceleration-limited setpoint generator whose output the joints' PD
motors track; modes hold | velocity | position. The gripper's fingers are in gripper.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import pybullet
from numpy.typing import ArrayLike, NDArray
from picker_core.robot_config import FINGER_JOINT_NAMES, JOINT_NAMES, ChassisConfig, RobotConfig
from picker_core.transforms import matrix_to_quaternion

from picker_world.engine import Engine, pose_to_T
from picker_world.errors import WorldCommandError
from picker_world.realism import ActuatorDials, stream
from picker_world.scenarios import RobotStart
from picker_world.urdf import robot_urdf

ARM_ACCEL_TIME_S = 0.15  # s from rest to the speed limit (setpoint acceleration limit)
MAX_ARM_LAG = np.array([0.05, 0.15, 0.15, 0.15, 0.15])  # setpoint may lead the joint by this much (m, rad)
ARM_MOTOR_FORCES = (3000.0, 300.0, 300.0, 300.0, 150.0)  # N (lift), N m (revolute joints)
ARM_POSITION_GAIN = 0.3
ARM_VELOCITY_GAIN = 1.0


class RobotBody:
    """The robot's multibody: joint and link indices, link poses, constraints that hold a body to a link."""

    def __init__(self, engine: Engine, cfg: RobotConfig, start: RobotStart) -> None:
        self.engine = engine
        p = engine.p
        urdf_path = engine.scratch / "picker.urdf"
        urdf_path.write_text(robot_urdf(cfg))
        self.id = p.loadURDF(
            str(urdf_path),
            basePosition=[start.x, start.y, 0.0],
            baseOrientation=p.getQuaternionFromEuler([0, 0, start.yaw]),
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        )
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {"base_link": -1}
        for j in range(p.getNumJoints(self.id)):
            info = p.getJointInfo(self.id, j)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
            p.changeDynamics(self.id, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
        self.arm_joints = [self.joint_index[n] for n in JOINT_NAMES]
        self.finger_joints = [self.joint_index[n] for n in FINGER_JOINT_NAMES]
        self.finger_links = [self.link_index["finger_left_link"], self.link_index["finger_right_link"]]
        self.tool = self.link_index["tool_link"]

    def set_base_pose(self, x: float, y: float, yaw: float) -> None:
        p = self.engine.p
        p.resetBasePositionAndOrientation(self.id, [x, y, 0.0], p.getQuaternionFromEuler([0, 0, yaw]))

    def base_T(self) -> NDArray[np.float64]:
        """world_T_base_link."""
        pos, quat = self.engine.p.getBasePositionAndOrientation(self.id)
        return pose_to_T(pos, quat)

    def link_T(self, link: int) -> NDArray[np.float64]:
        """world_T_link of a link index (forward kinematics of the current joint state)."""
        ls = self.engine.p.getLinkState(self.id, link, computeForwardKinematics=True)
        return pose_to_T(ls[4], ls[5])

    def links_T(self, links: Sequence[int]) -> list[NDArray[np.float64]]:
        """world_T_link of several link indices (one batched query)."""
        states = self.engine.p.getLinkStates(self.id, list(links), computeForwardKinematics=True) if links else []
        return [pose_to_T(s[4], s[5]) for s in states]

    def tool_T(self) -> NDArray[np.float64]:
        return self.link_T(self.tool)

    def joint_states(self, joints: Sequence[int]) -> list[tuple[float, float]]:
        """(position, velocity) per joint index."""
        return [(s[0], s[1]) for s in self.engine.p.getJointStates(self.id, joints)]

    def all_joint_states(self) -> tuple[tuple[float, float], ...]:
        p = self.engine.p
        return tuple(p.getJointState(self.id, j)[:2] for j in range(p.getNumJoints(self.id)))

    def reset_all_joints(self, states: Sequence[tuple[float, float]]) -> None:
        for j, (q, qd) in enumerate(states):
            self.engine.p.resetJointState(self.id, j, q, qd)

    def fix(self, parent_link: int, child: int, parent_T_child: NDArray[np.float64], max_force: float) -> int:
        """A fixed constraint holding body `child` at parent_T_child relative to a robot link (-1 = base)."""
        p = self.engine.p
        cid = p.createConstraint(
            self.id,
            parent_link,
            child,
            -1,
            pybullet.JOINT_FIXED,
            [0, 0, 0],
            parent_T_child[:3, 3].tolist(),
            [0, 0, 0],
            parentFrameOrientation=matrix_to_quaternion(parent_T_child[:3, :3]).tolist(),
        )
        p.changeConstraint(cid, maxForce=max_force)
        return cid


@dataclass
class ChassisState:
    """Pose (m, rad, map), commanded and actual twist (m/s, rad/s, base_link)."""

    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    v_cmd: float = 0.0
    w_cmd: float = 0.0
    v: float = 0.0
    w: float = 0.0
    odom: tuple[float, float, float] | None = None  # wheel odometry's (x, y, yaw) when it slips


class Chassis:
    """Differential chassis: twist commands ramped at the acceleration limit, pose integrated exactly.

    Wheel odometry is the true pose unless the actuator dials make the wheels slip: then it integrates the
    true motion scaled by a per-run error (wheel_slip_sd), with a random walk per metre driven
    (wheel_slip_noise) and a heading drift per metre (yaw_drift_sd); `odometry()` is what odom reports.
    """

    def __init__(
        self,
        body: RobotBody,
        cfg: ChassisConfig,
        time_step: float,
        start: RobotStart,
        dials: ActuatorDials | None = None,
        seed: int = 0,
    ) -> None:
        self.body, self.cfg, self.time_step = body, cfg, time_step
        self.state = ChassisState(x=start.x, y=start.y, yaw=start.yaw)
        d = dials or ActuatorDials()
        self.slips = d.wheel_slip_sd > 0 or d.wheel_slip_noise > 0 or d.yaw_drift_sd > 0
        self._rng = stream(seed, "actuators:odometry")
        self.scale_error = float(self._rng.normal(0.0, d.wheel_slip_sd)) if d.wheel_slip_sd > 0 else 0.0
        self.yaw_drift = float(self._rng.normal(0.0, d.yaw_drift_sd)) if d.yaw_drift_sd > 0 else 0.0
        self.slip_noise = d.wheel_slip_noise
        if self.slips:
            self.state.odom = (start.x, start.y, start.yaw)

    def pose(self) -> tuple[float, float, float]:
        s = self.state
        return (s.x, s.y, s.yaw)

    def odometry(self) -> tuple[float, float, float]:
        """Pose by wheel odometry (m, rad, odom frame = map at the start)."""
        return self.state.odom if self.state.odom is not None else self.pose()

    def odometry_twist(self) -> tuple[float, float]:
        """Twist as the wheel encoders see it (the slip's scale error included)."""
        return (self.state.v * (1.0 + self.scale_error), self.state.w * (1.0 + self.scale_error))

    def twist(self) -> tuple[float, float]:
        return (self.state.v, self.state.w)

    @property
    def moving(self) -> bool:
        return self.state.v != 0.0 or self.state.w != 0.0

    def set_twist(self, vx: float, wz: float) -> tuple[float, float]:
        """Command the twist (m/s, rad/s) in base_link, clamped to the limits; returns it clamped."""
        if not (math.isfinite(vx) and math.isfinite(wz)):
            raise WorldCommandError(f"chassis twist must be finite, got vx={vx} wz={wz}")
        ch = self.cfg
        self.state.v_cmd = float(np.clip(vx, -ch.max_linear_speed, ch.max_linear_speed))
        self.state.w_cmd = float(np.clip(wz, -ch.max_angular_speed, ch.max_angular_speed))
        return (self.state.v_cmd, self.state.w_cmd)

    def teleport(self, x: float, y: float, yaw: float) -> None:
        s = self.state
        s.x, s.y, s.yaw, s.v, s.w, s.v_cmd, s.w_cmd = float(x), float(y), float(yaw), 0.0, 0.0, 0.0, 0.0
        if self.slips:
            s.odom = (s.x, s.y, s.yaw)
        self.body.set_base_pose(s.x, s.y, s.yaw)

    def step(self) -> None:
        s, ch, dt = self.state, self.cfg, self.time_step
        if s.v == 0.0 and s.w == 0.0 and s.v_cmd == 0.0 and s.w_cmd == 0.0:
            return
        dv = ch.max_linear_accel * dt
        # No angular acceleration limit in robot.yaml: use the wheels' linear limit at the chassis half-width.
        dw = ch.max_linear_accel / (ch.width / 2.0) * dt
        s.v += float(np.clip(s.v_cmd - s.v, -dv, dv))
        s.w += float(np.clip(s.w_cmd - s.w, -dw, dw))
        s.x += s.v * math.cos(s.yaw + 0.5 * s.w * dt) * dt
        s.y += s.v * math.sin(s.yaw + 0.5 * s.w * dt) * dt
        s.yaw = math.atan2(math.sin(s.yaw + s.w * dt), math.cos(s.yaw + s.w * dt))
        self.body.set_base_pose(s.x, s.y, s.yaw)
        if s.odom is not None:
            ds = s.v * dt
            noise = self.slip_noise * math.sqrt(abs(ds)) * float(self._rng.standard_normal()) if ds else 0.0
            ds_o = ds * (1.0 + self.scale_error) + noise
            dyaw = s.w * dt * (1.0 + self.scale_error) + self.yaw_drift * abs(ds)
            ox, oy, oyaw = s.odom
            ox += ds_o * math.cos(oyaw + 0.5 * dyaw)
            oy += ds_o * math.sin(oyaw + 0.5 * dyaw)
            oyaw = math.atan2(math.sin(oyaw + dyaw), math.cos(oyaw + dyaw))
            s.odom = (ox, oy, oyaw)


def _zeros5() -> NDArray[np.float64]:
    return np.zeros(5)


@dataclass
class ArmState:
    """The setpoint generator's state: mode, setpoint (q_sp, qd_sp) and the command of the mode."""

    mode: str = "hold"  # hold | velocity | position
    q_sp: NDArray[np.float64] = field(default_factory=_zeros5)
    qd_cmd: NDArray[np.float64] = field(default_factory=_zeros5)
    q_target: NDArray[np.float64] = field(default_factory=_zeros5)
    qd_sp: NDArray[np.float64] = field(default_factory=_zeros5)
    q_servo: NDArray[np.float64] | None = None  # the lagging servo's own setpoint (tracking lag dial)
    q_gear: NDArray[np.float64] | None = None  # the gear output within the backlash (backlash dial)


def check_joint_vector(q: NDArray[np.float64], what: str) -> None:
    if q.shape != (5,):
        raise WorldCommandError(f"{what}: expected 5 values (lift, waist, shoulder, elbow, wrist), got {q.shape}")
    if not np.all(np.isfinite(q)):
        raise WorldCommandError(f"{what}: non-finite value in {q.tolist()}")


class Arm:
    """The five arm joints: commands (clamped to ranges and speed limits) and the setpoint generator.

    Actuator dials (ideal: none): the drives reach `speed_fraction` of robot.yaml's speed limits and their
    speed limit in `accel_time_s`; each servo follows the setpoint with a first-order lag
    (`tracking_time_constant_s`); the revolute joints' gears have a dead band (`backlash_rad`): the joint
    stays put until the drive has taken up the play. Commands are still clamped to robot.yaml's limits.
    """

    def __init__(
        self, body: RobotBody, cfg: RobotConfig, time_step: float, q0: ArrayLike, dials: ActuatorDials | None = None
    ) -> None:
        self.body, self.time_step = body, time_step
        self.lower = np.array(cfg.joint_lower)
        self.upper = np.array(cfg.joint_upper)
        self.speed_limits = np.array(cfg.arm.max_joint_speed)
        d = dials or ActuatorDials()
        self.drive_speed = self.speed_limits * d.speed_fraction if d.speed_fraction != 1.0 else self.speed_limits
        self.accel_time_s = d.accel_time_s if d.accel_time_s != ARM_ACCEL_TIME_S else ARM_ACCEL_TIME_S
        self.lag_s = d.tracking_time_constant_s
        self.backlash = np.array([0.0, *([d.backlash_rad] * 4)])  # revolute joints only
        self._forces = np.array(ARM_MOTOR_FORCES)
        self.state = ArmState()
        q = np.array(q0, dtype=float)
        check_joint_vector(q, "scenario robot start")
        self.reset_positions(np.clip(q, self.lower, self.upper))

    def positions(self) -> NDArray[np.float64]:
        return np.array([s[0] for s in self.body.engine.p.getJointStates(self.body.id, self.body.arm_joints)])

    def velocities(self) -> NDArray[np.float64]:
        return np.array([s[1] for s in self.body.engine.p.getJointStates(self.body.id, self.body.arm_joints)])

    def _enter(self, mode: str) -> None:
        """Switch mode; the setpoint starts from where the joints are (no jump)."""
        s = self.state
        if s.mode != mode:
            s.q_sp = self.positions()
        s.mode = mode

    def command_velocities(self, qd: ArrayLike) -> NDArray[np.float64]:
        """Velocity mode (m/s, rad/s). Clamped to the speed limits; returns the clamped command.

        NaN/inf or a wrong size raise WorldCommandError and leave the previous command in force.
        At a joint range limit the joint stops (the setpoint is clamped to the range).
        """
        v = np.asarray(qd, dtype=float).reshape(-1)
        check_joint_vector(v, "joint velocity command")
        clamped = np.clip(v, -self.speed_limits, self.speed_limits)
        self._enter("velocity")
        self.state.qd_cmd = clamped
        return clamped.copy()

    def command_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """Position target (m, rad), approached at the speed limits. Clamped to the ranges; returns it."""
        t = np.asarray(q, dtype=float).reshape(-1)
        check_joint_vector(t, "joint position command")
        clamped = np.clip(t, self.lower, self.upper)
        self._enter("position")
        self.state.q_target = clamped
        return clamped.copy()

    def hold(self) -> None:
        """Stop the arm where it is (the arm watchdog)."""
        self._enter("hold")
        self.state.qd_cmd = np.zeros(5)

    def reset_positions(self, q: ArrayLike) -> None:
        """Teleport the arm joints (zero velocity) and hold there. For tests and bench set-up."""
        qv = np.asarray(q, dtype=float).reshape(-1)
        check_joint_vector(qv, "joint reset")
        qv = np.clip(qv, self.lower, self.upper)
        for j, v in zip(self.body.arm_joints, qv):
            self.body.engine.p.resetJointState(self.body.id, j, float(v), 0.0)
        s = self.state
        s.q_sp, s.qd_sp, s.qd_cmd, s.mode = qv.copy(), np.zeros(5), np.zeros(5), "hold"
        s.q_servo = qv.copy() if self.lag_s > 0 else None
        s.q_gear = qv.copy() if np.any(self.backlash > 0) else None

    def _drive(self, q_sp: NDArray[np.float64], qd_sp: NDArray[np.float64]) -> tuple[
        NDArray[np.float64], NDArray[np.float64]
    ]:
        """The setpoint through the servo's lag and the gears' backlash: what the joint motors track."""
        s, dt = self.state, self.time_step
        q, qd = q_sp, qd_sp
        if self.lag_s > 0:
            prev = s.q_servo if s.q_servo is not None else q_sp.copy()
            q = prev + (q_sp - prev) * (1.0 - math.exp(-dt / self.lag_s))
            qd = (q - prev) / dt
            s.q_servo = q
        if s.q_gear is not None or np.any(self.backlash > 0):
            prev = s.q_gear if s.q_gear is not None else q.copy()
            half = self.backlash / 2.0
            out = np.clip(prev, q - half, q + half)
            qd = np.where(out == prev, 0.0, qd)
            s.q_gear = out
            q = out
        return q, qd

    def step(self) -> None:
        """Setpoint generator (speed- and acceleration-limited) + the joints' PD motors tracking it."""
        s, dt, qd_max = self.state, self.time_step, self.drive_speed
        acc = qd_max / self.accel_time_s
        if s.mode == "velocity":
            want = s.qd_cmd
        elif s.mode == "position":
            err = s.q_target - s.q_sp
            # Time-optimal braking: never faster than what still stops at the target.
            want = np.sign(err) * np.minimum(qd_max, np.sqrt(2.0 * acc * np.abs(err)))
        else:
            want = np.zeros(5)
        qd = np.clip(want, s.qd_sp - acc * dt, s.qd_sp + acc * dt)
        q_new = s.q_sp + qd * dt
        if s.mode == "position":
            # Snap onto the target once within one step (no limit cycle around it).
            close = np.abs(s.q_target - s.q_sp) <= np.abs(qd) * dt + 1e-9
            q_new = np.where(close, s.q_target, q_new)
            qd = np.where(close, 0.0, qd)
        q_new = np.clip(q_new, self.lower, self.upper)
        # Anti wind-up: a blocked joint must not accumulate a setpoint far ahead of it.
        q_now = self.positions()
        q_new = np.clip(q_new, q_now - MAX_ARM_LAG, q_now + MAX_ARM_LAG)
        qd = np.where(q_new == s.q_sp + qd * dt, qd, (q_new - s.q_sp) / dt)
        s.q_sp, s.qd_sp = q_new, qd
        if self.lag_s > 0 or s.q_gear is not None:
            q_new, qd = self._drive(q_new, qd)
        self.body.engine.p.setJointMotorControlArray(
            self.body.id,
            self.body.arm_joints,
            pybullet.POSITION_CONTROL,
            targetPositions=q_new.tolist(),
            targetVelocities=qd.tolist(),
            forces=self._forces.tolist(),
            positionGains=[ARM_POSITION_GAIN] * 5,
            velocityGains=[ARM_VELOCITY_GAIN] * 5,
        )
