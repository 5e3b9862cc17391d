"""arm_servo's start-up: find the arm and the gripper as they are and make them safe (pure, clock-free).

A node that starts (again) cannot assume the arm is home: it may have died mid-pick, in the canopy, with a
fruit in the closed gripper. `StartupRecovery` waits (up to `wait_s`) for the joints and the gripper's
state, then:
- a fruit held (gripper HOLDING or CLOSING, or, with no gripper state, the beam blocked): if the palm is in
  the canopy, back out along the approach axis first; then store it over the bin (on the side the arm faces),
  release it, and stow home;
- no fruit, the palm in the canopy: back out, then stow home;
- no fruit, elsewhere: stow home (nothing to do when it is already there).
Every move is one joint trajectory (pick_fsm.JointMove: resent after a stall, bounded by a timeout). The
arm/servo_state phases it reports are pick_fsm's ARM_RECOVER_* ("recover_retreat", "recover_store",
"recover_release"); `finished` says how it ended. Tests: tests/unit/test_servo_recovery.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.kinematics import ArmGeometry, KinematicsError, as_joint_vector, forward, planar_ik
from picker_core.servo.pick import home_configuration, store_configuration
from picker_core.servo.pick_fsm import (
    ARM_RECOVER_RELEASE,
    ARM_RECOVER_RETREAT,
    ARM_RECOVER_STORE,
    G_CLOSING,
    G_HOLDING,
    G_OPEN,
    JointMove,
    JointPath,
    SequencerParams,
)

FloatArray = NDArray[np.float64]

CANOPY_RADIUS_M = 0.30  # palm farther than this from the waist axis (horizontally): in or near a plant row
RETREAT_PULL_M = 0.12  # back out this far along the approach axis (more than a detach's pull)
HOME_TOLERANCE_RAD = 0.05  # joints this close to the home pose: already stowed
RELEASE_RETRY_S = 1.0  # request the release again this often until the gripper says OPEN
RELEASE_WAIT_S = 6.0  # then give up waiting for OPEN (a gripper that never answers) and stow anyway


@dataclass(frozen=True)
class RecoveryStep:
    phase: str | None  # servo_state phase to publish (None: still waiting for the inputs)
    trajectory: JointPath | None = None
    release_gripper: bool = False


def side_of_waist(q: FloatArray) -> float:
    """+1 when the arm faces left (waist >= 0), -1 right."""
    return 1.0 if float(q[1]) >= 0.0 else -1.0


def palm_radius(geom: ArmGeometry, q: FloatArray) -> float:
    """Horizontal distance of the palm from the waist axis (m)."""
    p = forward(geom, q)[:3, 3]
    return float(np.hypot(*(p[:2] - geom.waist_axis_xy)))


def retreat_configuration(geom: ArmGeometry, q: FloatArray, pull_m: float = RETREAT_PULL_M) -> FloatArray | None:
    """The palm pulled back `pull_m` along its approach axis, pitch kept; None when out of reach."""
    t = forward(geom, q)
    approach = t[:3, 2]
    pitch = math.asin(float(np.clip(approach[2], -1.0, 1.0)))
    p = t[:3, 3] - pull_m * approach
    rel = p[:2] - geom.waist_axis_xy
    radial = float(rel @ np.array([math.cos(q[1]), math.sin(q[1])]))
    sol = planar_ik(geom, radial, float(p[2] - geom.arm_base_z(float(q[0]))), pitch)
    if sol is None:
        return None
    return np.clip(np.array([q[0], q[1], *sol]), geom.lower_array, geom.upper_array)


class StartupRecovery:
    def __init__(self, geom: ArmGeometry, params: SequencerParams, t0: float, wait_s: float = 5.0,
                 store_slot: int = 0) -> None:
        self.geom = geom
        self.params = params
        self.wait_s = wait_s
        self.store_slot = store_slot
        self._t0 = t0
        self._plan: list[str] = []  # remaining stages: "retreat", "store", "release", "home"
        self._move: JointMove | None = None
        self._t_release = -math.inf
        self._t_release_start = math.nan
        self.held: bool | None = None  # decided: a fruit was found in the gripper
        self._side = 1.0  # the side the arm faces (decided with `held`)
        self._lift = 0.0
        self.finished: str | None = None  # "home" | "timeout" | "no joint states"
        self.message = "waiting for joint_states and gripper/state"

    def step(self, t: float, q: ArrayLike | None, gripper_state: int | None, beam_blocked: bool | None) -> RecoveryStep:
        """One control step at time t (s)."""
        if self.finished is not None:
            return RecoveryStep(None)
        if self.held is None:
            if q is None or (gripper_state is None and t - self._t0 < self.wait_s):
                if q is None and t - self._t0 >= 3 * self.wait_s:
                    self.finished, self.message = "no joint states", "no joint_states: the arm's pose is unknown"
                return RecoveryStep(None)
            self._decide(as_joint_vector(q), gripper_state, beam_blocked)
        assert q is not None
        qv = as_joint_vector(q)
        while self._plan:
            stage = self._plan[0]
            if stage == "release":
                return self._release(t, gripper_state)
            target = self._target(stage, qv)
            if target is None:  # nothing to do for this stage (out of reach, already there)
                self._plan.pop(0)
                continue
            phase = {"retreat": ARM_RECOVER_RETREAT, "store": ARM_RECOVER_STORE}.get(stage, ARM_RECOVER_RETREAT)
            if self._move is None:
                self._move = JointMove(self.geom, self.params)
                return RecoveryStep(phase, self._move.start(t, qv, target))
            state, again = self._move.update(t, qv)
            if state == "moving":
                return RecoveryStep(phase, again)
            self._move = None
            self._plan.pop(0)
            if state == "timeout":
                self.finished, self.message = "timeout", f"recovery {stage}: the joints did not reach the target"
                return RecoveryStep(phase)
        self.finished = "home"
        return RecoveryStep(None)

    def _decide(self, q: FloatArray, gripper_state: int | None, beam_blocked: bool | None) -> None:
        if gripper_state is not None:
            self.held = gripper_state in (G_HOLDING, G_CLOSING)
        else:
            self.held = bool(beam_blocked)  # no gripper node: a fruit between the fingers blocks the beam
        in_canopy = palm_radius(self.geom, q) > CANOPY_RADIUS_M
        self._plan = (["retreat"] if in_canopy else []) + (["store", "release"] if self.held else []) + ["home"]
        what = "a fruit held" if self.held else "no fruit"
        where = "the palm in the canopy" if in_canopy else "the palm clear of the rows"
        self.message = f"found {what}, {where}: {' -> '.join(self._plan)}"
        self._side = side_of_waist(q)
        self._lift = float(q[0])

    def _target(self, stage: str, q: FloatArray) -> FloatArray | None:
        if self._move is not None and self._move.target is not None:
            return self._move.target
        try:
            if stage == "retreat":
                return retreat_configuration(self.geom, q)
            if stage == "store":
                return store_configuration(self.geom, self._side, self.params.pick, self._lift, self.store_slot)
        except KinematicsError:
            return None
        home = home_configuration(self.geom, self._side, float(q[0]), self.params.pick)
        return None if float(np.max(np.abs(q - home))) <= HOME_TOLERANCE_RAD else home

    def _release(self, t: float, gripper_state: int | None) -> RecoveryStep:
        if not math.isfinite(self._t_release_start):
            self._t_release_start = t
        if gripper_state == G_OPEN or t - self._t_release_start > RELEASE_WAIT_S:
            if gripper_state != G_OPEN:
                self.message += "; the gripper never said OPEN after the release"
            self._plan.pop(0)
            return RecoveryStep(ARM_RECOVER_RELEASE)
        again = t - self._t_release >= RELEASE_RETRY_S
        if again:
            self._t_release = t
        return RecoveryStep(ARM_RECOVER_RELEASE, release_gripper=again)
