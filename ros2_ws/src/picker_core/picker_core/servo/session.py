"""The arm_servo node's state across goals (pure, no rclpy): the running pick, the stow after it, the
action feedback and what arm/servo_state reports.

- `goal_problem`: why a Pick goal is rejected (non-finite target, a frame other than the arm's, busy).
- `PickRun`: one accepted goal: its PickSequencer (the configuration of its target's estimate source),
  the hand-camera HandTracker and the latest control step.
- `ArmRest`: the arm outside a pick. A pick that ended (over the bin, or failed) is followed by a stow to
  the home pose, unless the client canceled: a cancel holds the arm where it stopped. A pick that failed
  inside (a servo step error) stows like any other failure, since an arm left in the canopy drags fruit
  up with the next lift sweep. Between picks arm/servo_state says "retreat" while stowing, then "idle"
  (home) or "done" (at rest elsewhere) every IDLE_PERIOD_S. It also counts the fruit stored per side:
  the next bin release slot.
- `FeedbackThrottle`, `ServoReport`: the action feedback and the arm/servo_state content of a step.
Nothing here is thread-safe: the node serialises the calls (tests: test_servo_session.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.camera import PinholeCamera
from picker_core.kinematics import ArmGeometry, KinematicsError
from picker_core.servo.arm_config import ArmConfig
from picker_core.servo.pick import side_of
from picker_core.servo.pick_fsm import (
    ARM_AT_REST,
    ARM_HOME,
    ARM_STOWING,
    CANCELED,
    OK,
    PickInputs,
    PickOutputs,
    PickPhase,
    PickSequencer,
    StowMove,
)
from picker_core.servo.tracking import FeatureRequest, HandTracker
from picker_core.servo.types import ServoError

FloatArray = NDArray[np.float64]

IDLE_PERIOD_S = 0.2  # servo_state "idle"/"done" at 5 Hz while no pick or stow runs
FEEDBACK_PERIOD_S = 0.2  # action feedback at most 5 Hz (plus every phase change)
SERVOING = (PickPhase.ROTATION, PickPhase.SERVO)


def goal_problem(position: tuple[float, float, float], frame: str, base_frame: str, busy: bool) -> str | None:
    """Why a goal is rejected, None to accept it. An empty frame means `base_frame`."""
    if not all(math.isfinite(v) for v in position):
        return "non-finite target position"
    frame = frame or base_frame
    if frame != base_frame:
        return f"target frame {frame!r} is not {base_frame!r}"
    if busy:
        return "another pick is running"
    return None


class PickRun:
    """One Pick goal from acceptance to its result."""

    def __init__(self, seq: PickSequencer, tracker: HandTracker, fruit_id: str) -> None:
        self.seq = seq
        self.tracker = tracker
        self.fruit_id = fruit_id
        self.out: PickOutputs | None = None  # the latest control step

    @classmethod
    def start(
        cls, geom: ArmGeometry, config: ArmConfig, camera: PinholeCamera, target: ArrayLike, diameter_m: float,
        source: str, fruit_id: str, store_slot: int,
    ) -> PickRun:
        """Plan the pick (raises UnreachableError before anything moves). `source` is the planner's
        estimate source: 'fixed' = the fixed camera's only (sources of a track are joined with '+')."""
        fixed_only = source == "fixed"
        seq = PickSequencer(
            geom, camera, config.law.make(camera), target, float(diameter_m),
            config.sequencer_params(stereo=not fixed_only), store_slot=store_slot,
        )
        features = config.feature_params()
        tracker = HandTracker(features, config.track.acquire_params(features, fixed_only), float(diameter_m))
        return cls(seq, tracker, fruit_id)

    @property
    def servoing(self) -> bool:
        """The rotation or servo stage runs: hand-camera images are segmented."""
        return self.out is not None and self.out.phase in SERVOING

    def image_request(self, t: float, q: FloatArray | None, camera: PinholeCamera) -> FeatureRequest | None:
        """A hand-camera image arrived at time t (s): what to look for in it, None outside the servo
        phases (the camera's liveness still counts)."""
        self.tracker.last_image_t = t
        if not self.servoing:
            self.tracker.forget()
            return None
        return self.tracker.request(self.seq.loop, q, camera)

    def step(self, t: float, inp: PickInputs) -> tuple[PickOutputs, str | None]:
        """One control step at time t (s): (its outputs, None), or, when the step fails inside
        (ServoError, KinematicsError), the pick canceled for it: (the cancel's outputs, the error)."""
        try:
            return self.seq.tick(t, inp), None
        except (ServoError, KinematicsError) as exc:
            return self.seq.cancel(), str(exc)

    def inputs(self, q: FloatArray | None, beam_blocked: bool, gripper_state: int | None) -> PickInputs:
        t = self.tracker
        return PickInputs(q=q, features=t.features, last_image_t=t.last_image_t, fills_view=t.fills_view,
                          beam_blocked=beam_blocked, gripper_state=gripper_state)


@dataclass(frozen=True)
class IdleStep:
    """One control step without a pick: a stow trajectory to send, the servo_state phase to publish."""

    trajectory: tuple[FloatArray, float] | None = None
    phase: str | None = None  # None: publish nothing this step
    stow_timed_out: bool = False


class ArmRest:
    """The arm outside a pick: the stow, whether it is home, and the bin slots used."""

    def __init__(self, geom: ArmGeometry, stow_after_pick: bool) -> None:
        self.geom = geom
        self.stow_after_pick = stow_after_pick
        self.stow: StowMove | None = None
        self.stowed = True  # folded at home (the simulator and a parked robot start folded)
        self._t_idle_published = -math.inf
        self._stored = {1.0: 0, -1.0: 0}  # fruit stored per side

    def store_slot(self, target: ArrayLike) -> int:
        """The bin release slot of the next fruit on the target's side."""
        return self._stored[side_of(self.geom, target)]

    def pick_started(self) -> None:
        """A running stow is dropped: the pre-position trajectory replaces it, from where the arm is."""
        self.stow = None

    def pick_finished(self, run: PickRun, code: int) -> None:
        if code == OK:
            self._stored[run.seq.side] += 1

    def held(self) -> None:
        """A client's cancel stopped the arm where it was."""
        self.stowed = False

    def after_result(self, run: PickRun, failed: bool, q: FloatArray | None) -> bool:
        """The step that produced the pick's result; True when the stow starts with it (so that no "done"
        state is published before it)."""
        assert run.out is not None and run.out.result is not None
        code = run.out.result[0]
        stow = self.stow_after_pick and (code != CANCELED or failed) and q is not None
        if stow:
            assert q is not None
            self.stow = StowMove(self.geom, run.seq.side, q, run.seq.params)
        # Without the stow the arm is home only if the Pick itself retreated (OK).
        self.stowed = False if stow else (code == OK and not self.stow_after_pick)
        return stow

    def step(self, t: float, q: FloatArray | None) -> IdleStep:
        """No pick runs: advance the stow, or say "idle"/"done" now and then."""
        stow, traj, timed_out = self.stow, None, False
        if stow is not None:
            traj = stow.tick(t, q)
            if stow.finished is None:
                return IdleStep(traj, ARM_STOWING)
            timed_out = stow.finished != "home"
            self.stow = None
            self.stowed = stow.finished == "home"
        if t - self._t_idle_published >= IDLE_PERIOD_S or stow is not None:
            self._t_idle_published = t
            return IdleStep(traj, ARM_HOME if self.stowed else ARM_AT_REST, timed_out)
        return IdleStep(traj, None, timed_out)


@dataclass
class PickFeedback:
    """The Pick action feedback fields (the latest values seen; 0 before the first command)."""

    phase: str = ""
    pixel_error: float = 0.0
    depth_estimate: float = 0.0
    time_bound: float = 0.0


@dataclass
class FeedbackThrottle:
    """Action feedback of one pick: on every phase change, else at most every `period_s` (wall clock)."""

    period_s: float = FEEDBACK_PERIOD_S
    fields: PickFeedback = field(default_factory=PickFeedback)
    _last_phase: str = ""
    _last_t: float = -math.inf

    def update(self, out: PickOutputs | None, now: float) -> PickFeedback | None:
        """The feedback to publish after the step `out` (None: nothing now)."""
        if out is None or (out.phase.value == self._last_phase and out.servo is None):
            return None
        f = self.fields
        f.phase = out.phase.value
        if out.servo is not None and out.servo.command is not None:
            f.pixel_error = float(out.servo.command.pixel_error)
            f.depth_estimate = float(out.servo.command.depth_estimate)
            f.time_bound = float(out.servo.time_bound)
        changed = out.phase.value != self._last_phase
        self._last_phase = out.phase.value
        if changed or now - self._last_t >= self.period_s:
            self._last_t = now
            return replace(f)
        return None


@dataclass(frozen=True)
class ServoReport:
    """The content of one arm/servo_state message (NaN / empty where the step computed no command)."""

    phase: str
    fruit_id: str
    e_omega: tuple[float, ...] = ()
    e_v: tuple[float, ...] = ()
    pixel_error: float = math.nan
    depth_estimate: float = math.nan
    time_bound: float = math.nan
    joint_velocity: tuple[float, ...] = (0.0,) * 5

    @classmethod
    def of(cls, out: PickOutputs | None, phase: str | None, fruit_id: str) -> ServoReport:
        """The report of step `out` (None between picks); `phase` overrides the step's own."""
        if phase is None:
            assert out is not None, "a report without a step needs a phase"
            phase = out.phase.value if out.servo is None else out.servo.phase.value
        qd = out.joint_velocity if out is not None and out.joint_velocity is not None else np.zeros(5)
        velocity = tuple(float(v) for v in qd)
        step = out.servo if out is not None else None
        if step is None or step.command is None:
            return cls(phase, fruit_id, joint_velocity=velocity)
        c = step.command
        return cls(phase, fruit_id, tuple(float(v) for v in c.e_omega), tuple(float(v) for v in c.e_v),
                   float(c.pixel_error), float(c.depth_estimate), float(step.time_bound), velocity)
