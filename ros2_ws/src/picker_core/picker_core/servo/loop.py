"""The servo phase of a pick, shared by the arm_servo node and the benchmark (pure, no rclpy).

Per control step: joint positions + the latest hand-camera features (from pixels) + the beam state ->
saturated joint velocities and a record for arm/servo_state. Phases:
- ROTATION (mehta_* only): point the optical axis at the global estimate (eq. 12-17 / eq. 11) until
  ||e_w|| <= rotation_tol; shi_p starts in SERVO (its pre-position is the rotation stage).
- SERVO: the law's translation stage on the hand-camera features. Missing or NaN features are ignored
  (zero velocity that step), and so are features older than max_feature_age (a slow camera); unseen
  for more than lost_timeout -> LOST (the caller re-runs the rotation stage once, then gives up with
  LOST_TARGET). When the fruit fills the view (its outline has left the
  image, the last centimetres) the arm keeps approaching straight along the optical axis (BLIND) for at
  most blind_timeout; so it does once the camera has passed the global estimate's depth
  (min_estimate_depth) with the fruit still in view (an estimate short in depth).
- Approach speed: a law's speed along the optical axis is capped by a braking profile (constant
  deceleration `approach_decel_mps2`) that comes down to blind_speed `approach_brake_margin_m` before the
  contact depth (fruit radius + beam distance), leaving room for `approach_latency_s` of travel at the
  commanded speed, so the arm arrives at the beam no faster than the blind approach however fast the law
  runs further out and however late the next command comes (0: no cap). The depth it brakes on is the nearer of the
  global estimate's and the fruit's apparent size in the hand image (Mehta eq. 6-7 with the goal's
  diameter): a short global estimate or a leaf that hides part of the fruit each only brake earlier.
- CONTACT when the photoelectric beam is blocked; TIMEOUT after servo_timeout.
Safety: hand camera silent for more than camera_timeout -> zero velocities; every command is speed- and
range-saturated (never above config/robot.yaml's limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.camera import PinholeCamera
from picker_core.kinematics import ArmGeometry, as_joint_vector, base_T_camera
from picker_core.params import param
from picker_core.servo.laws import ServoController
from picker_core.servo.mapping import MappingParams, command_joint_velocity, joint_velocity_for_twist
from picker_core.servo.rotation import pointing_error
from picker_core.servo.types import ImageFeatures, ServoCommand, ServoError, ServoObservation
from picker_core.transforms import invert

FloatArray = NDArray[np.float64]


class Phase(str, Enum):
    ROTATION = "rotation"
    SERVO = "servo"
    BLIND = "blind_approach"
    CONTACT = "contact"
    LOST = "lost"
    TIMEOUT = "timeout"


TERMINAL = (Phase.CONTACT, Phase.LOST, Phase.TIMEOUT)


@dataclass(frozen=True)
class LoopTimeouts:
    """The loop's time limits and approach speeds a deployment tunes; the arm_servo node declares them as its
    parameters."""

    camera_timeout_s: float = field(
        default=0.3, metadata=param("hand camera silence -> zero velocity (s)", range=(0.05, 5.0), dynamic=True)
    )
    lost_timeout_s: float = field(
        default=1.0, metadata=param("target unseen -> re-run rotation stage (s)", range=(0.1, 10.0), dynamic=True)
    )
    servo_timeout_s: float = field(
        default=20.0, metadata=param("servo stage time limit (s)", range=(1.0, 120.0), dynamic=True)
    )
    # The speed the arm meets the beam with: the stop (beam -> zero velocity) takes a few ms to tens of ms.
    blind_speed: float = field(
        default=0.05, metadata=param("approach speed once the fruit fills the hand view (m/s)",
                                     range=(0.005, 0.2), dynamic=True)
    )
    approach_decel_mps2: float = field(
        default=1.5, metadata=param("braking profile that caps the approach speed before contact (m/s^2; "
                                    "0 = no cap)", range=(0.0, 10.0), dynamic=True)
    )
    approach_brake_margin_m: float = field(
        default=0.01, metadata=param("the braking profile reaches blind_speed this far before the contact "
                                     "depth the global estimate predicts (m)", range=(0.0, 0.1), dynamic=True)
    )
    # A commanded speed runs on until the next command or the beam's stop lands: the joint reading the loop
    # acts on is tens of ms old and a starved node misses control periods. The cap leaves room for that.
    approach_latency_s: float = field(
        default=0.15, metadata=param("time a commanded approach speed may run before a later command or the "
                                     "beam stop takes effect; the braking cap covers it (s)",
                                     range=(0.0, 1.0), dynamic=True)
    )


@dataclass(frozen=True)
class LoopParams(LoopTimeouts):
    """LoopTimeouts plus the loop's fixed design values. Times in s, angles in rad, speeds in m/s."""

    rotation_tol_rad: float = 0.01
    rotation_timeout_s: float = 3.0
    max_feature_age_s: float = 0.1  # features older than this (their image stamp) do not move the arm
    blind_timeout_s: float = 2.0
    min_estimate_depth_m: float = 0.002  # the estimate this close (or behind the camera): blind approach
    mapping: MappingParams = field(default_factory=MappingParams)


@dataclass(frozen=True)
class LoopStep:
    """One control step: what to command and what to publish on arm/servo_state."""

    t: float
    phase: Phase
    joint_velocity: FloatArray  # saturated, (lift, waist, shoulder, elbow, wrist)
    command: ServoCommand | None
    note: str  # "", camera_silent, no_features, nan_features, saturated_speed, joint_limit
    time_bound: float


class ServoLoop:
    """State of one servo run towards one fruit (global estimate `fruit_base`, m in base_link)."""

    def __init__(
        self,
        geom: ArmGeometry,
        camera: PinholeCamera,
        controller: ServoController,
        fruit_base: ArrayLike,
        params: LoopParams | None = None,
        contact_depth_m: float = 0.045,
        fruit_radius_m: float = 0.035,
    ) -> None:
        """`contact_depth_m`: the fruit centre's depth in the hand camera when the beam trips (its radius
        plus the beam distance), where the approach brake aims; `fruit_radius_m` ranges it by size."""
        self.geom = geom
        self.contact_depth_m = float(contact_depth_m)
        self.fruit_radius_m = float(fruit_radius_m)
        self.camera = camera
        self.controller = controller
        self.params = params or LoopParams()
        fb = np.asarray(fruit_base, dtype=float).reshape(3)
        if not np.all(np.isfinite(fb)):
            raise ServoError(f"the target estimate must be finite, got {fb}")
        self.fruit_base = fb
        self.phase = Phase.ROTATION
        self.t_start = math.nan
        self.t_phase = math.nan
        self.t_last_seen = math.nan
        self.last_features: ImageFeatures | None = None
        self.fills_view_seen = False
        self.reruns = 0
        self.rotation_bound = math.nan  # t'_w at the rotation start (s)
        self.translation_bound = math.nan  # max(t'_xy, t'_z) at the translation start (s)
        self.t_translation_start = math.nan

    # ---------------------------------------------------------------------------------------- control

    def start(self, t: float) -> None:
        """(Re)start at time t (s): the rotation stage for the mehta_* laws, else the servo stage."""
        if math.isfinite(self.t_start):
            self.reruns += 1
        self.t_start = t
        self.controller.reset()
        self.last_features = None
        self.fills_view_seen = False
        self.t_last_seen = t
        self._enter(Phase.ROTATION if self.controller.uses_rotation_stage else Phase.SERVO, t)

    def _enter(self, phase: Phase, t: float) -> None:
        self.phase = phase
        self.t_phase = t
        if phase == Phase.SERVO:
            self.t_translation_start = t
            self.translation_bound = math.nan

    def estimate_cam(self, q: ArrayLike) -> FloatArray:
        """The global estimate in the current hand-camera optical frame (eq. 12)."""
        cam_T_base = invert(base_T_camera(self.geom, q))
        return np.asarray(cam_T_base[:3, :3] @ self.fruit_base + cam_T_base[:3, 3], dtype=float)

    def predicted_uv(self, q: ArrayLike) -> tuple[float, float] | None:
        """Where the estimate should appear in the hand camera (None if behind it)."""
        p = self.estimate_cam(q)
        if p[2] <= 1e-3:
            return None
        uv = self.camera.project(p)[0]
        return (float(uv[0]), float(uv[1]))

    def step(
        self,
        t: float,
        q: ArrayLike,
        dt: float,
        features: ImageFeatures | None,
        last_image_t: float | None,
        beam_blocked: bool,
        fills_view: bool = False,
    ) -> LoopStep:
        """One control step at time t (s) with the period dt (s) used for range saturation."""
        if not math.isfinite(self.t_start):
            raise ServoError("ServoLoop.step before start()")
        qa = as_joint_vector(q)
        zero = np.zeros(5)
        if self.phase in TERMINAL:
            return LoopStep(t, self.phase, zero, None, "", math.nan)
        if beam_blocked:
            self._enter(Phase.CONTACT, t)
            return LoopStep(t, self.phase, zero, None, "beam_blocked", math.nan)
        if t - self.t_start > self.params.servo_timeout_s:
            self._enter(Phase.TIMEOUT, t)
            return LoopStep(t, self.phase, zero, None, "servo_timeout", math.nan)
        if last_image_t is None or t - last_image_t > self.params.camera_timeout_s:
            return LoopStep(t, self.phase, zero, None, "camera_silent", math.nan)
        est_cam = self.estimate_cam(qa)
        feats = features if features is not None and features.finite else None
        note = ""
        if features is not None and feats is None:
            note = "nan_features"
        if feats is not None:
            self.t_last_seen = t
            self.last_features = feats
        self.fills_view_seen = self.fills_view_seen or fills_view

        if self.phase == Phase.ROTATION:
            e_w = pointing_error(est_cam)
            if math.isnan(self.rotation_bound):
                self.rotation_bound = self.controller.rotation_bound(e_w)
            done = float(np.linalg.norm(e_w)) <= self.params.rotation_tol_rad
            if done or t - self.t_phase > self.params.rotation_timeout_s:
                self._enter(Phase.SERVO, t)
            else:
                cmd = self.controller.rotation_step(e_w, dt)
                return self._joint_step(t, qa, dt, cmd, est_cam, note)

        if self.phase == Phase.SERVO and feats is None and self.fills_view_seen:
            self._enter(Phase.BLIND, t)
        if (self.phase == Phase.SERVO and feats is not None and self.controller.needs_estimate_depth
                and est_cam[2] <= self.params.min_estimate_depth_m):
            # The camera has passed the global estimate's depth with the fruit still in view: the estimate
            # is short (size-prior depth is off by up to ~10 cm). The mehta_* laws need a positive depth; the
            # fruit is centred and ahead, so the approach goes on straight along the optical axis.
            self._enter(Phase.BLIND, t)
        if self.phase == Phase.BLIND:
            if t - self.t_phase > self.params.blind_timeout_s:
                self._enter(Phase.TIMEOUT, t)
                return LoopStep(t, self.phase, zero, None, "blind_timeout", math.nan)
            cmd = ServoCommand(
                camera_twist=np.array([0.0, 0.0, self.params.blind_speed, 0.0, 0.0, 0.0]),
                joint_velocity=None,
                depth_estimate=float(est_cam[2]),
            )
            return self._joint_step(t, qa, dt, cmd, None, note)

        # SERVO
        if feats is None:
            if t - self.t_last_seen > self.params.lost_timeout_s:
                self._enter(Phase.LOST, t)
            return LoopStep(t, self.phase, zero, None, note or "no_features", math.nan)
        if math.isfinite(feats.stamp_s) and t - feats.stamp_s > self.params.max_feature_age_s:
            # A slow camera: act on each image for a short while only, then wait for the next one, so the
            # law is not integrated on an old error (which overshoots).
            return LoopStep(t, self.phase, zero, None, "stale_features", math.nan)
        obs = ServoObservation(features=feats, estimate_cam=est_cam, q=qa)
        cmd = self.controller.translation_step(obs, dt)
        if math.isnan(self.translation_bound):
            self.translation_bound = cmd.time_bound
        target = None
        if cmd.camera_twist is not None:
            z = float(cmd.depth_estimate) if math.isfinite(cmd.depth_estimate) else float(est_cam[2])
            target = self.camera.ray(feats.uv)[0] * max(z, 1e-3)
            cmd = self._braked(cmd, min(float(est_cam[2]), self.size_depth(feats)))
        return self._joint_step(t, qa, dt, cmd, target, note)

    def size_depth(self, feats: ImageFeatures) -> float:
        """The fruit centre's depth (m) from its apparent size in the hand image (inf if unknown)."""
        if not (feats.area > 0.0 and self.fruit_radius_m > 0.0):
            return math.inf
        r_px = math.sqrt(feats.area / math.pi)
        return self.camera.fx * self.fruit_radius_m / r_px

    def approach_speed_cap(self, depth_m: float) -> float:
        """The fastest approach along the optical axis (m/s) with the global estimate `depth_m` ahead."""
        p = self.params
        if p.approach_decel_mps2 <= 0.0:
            return math.inf
        room = max(0.0, depth_m - self.contact_depth_m - p.approach_brake_margin_m)
        # The largest v with v * latency + (v^2 - blind^2) / (2 * decel) <= room, never below blind_speed.
        a, tau = p.approach_decel_mps2, p.approach_latency_s
        v = -a * tau + math.sqrt((a * tau) ** 2 + p.blind_speed**2 + 2.0 * a * room)
        return max(p.blind_speed, v)

    def _braked(self, cmd: ServoCommand, depth_m: float) -> ServoCommand:
        assert cmd.camera_twist is not None
        cap = self.approach_speed_cap(depth_m)
        if cmd.camera_twist[2] <= cap:
            return cmd
        twist = cmd.camera_twist.copy()
        twist[2] = cap
        return replace(cmd, camera_twist=twist)

    def _joint_step(
        self, t: float, q: FloatArray, dt: float, cmd: ServoCommand, target_cam: FloatArray | None, note: str
    ) -> LoopStep:
        if cmd.joint_velocity is not None:
            qd = np.asarray(cmd.joint_velocity, dtype=float)
        else:
            assert cmd.camera_twist is not None
            qd = joint_velocity_for_twist(self.geom, q, cmd.camera_twist, target_cam, self.params.mapping)
        qd_sat, rep = command_joint_velocity(self.geom, q, qd, dt, self.params.mapping)
        if rep.limited_by_joint_range:
            note = note or "joint_limit"
        elif rep.limited_by_speed:
            note = note or "saturated_speed"
        return LoopStep(t, self.phase, qd_sat, cmd, note, cmd.time_bound)
