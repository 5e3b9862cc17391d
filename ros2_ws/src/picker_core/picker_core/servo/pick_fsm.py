"""The whole Pick action as a clock-free state machine (pure, no rclpy); arm_servo_node only does I/O.

    PRE_POSITION -> (ROTATION) -> SERVO -> GRASP -> DETACH -> STORE -> RELEASE -> RETREAT -> DONE
With `SequencerParams.stow_after_pick` (the default) the pick ends at RELEASE (the fruit is in the bin) and
the caller either starts the next pick from there (its pre-position move goes straight from over the bin)
or stows the arm with `StowMove` while the chassis drives on: the retreat no longer adds to every pick.
With `detach_store_one_move` (the default) detach and store are one trajectory through the detach pose: the
phase turns STORE when its detach segment has run, with no wait for the joints to settle in between.
Every `tick(t, inputs)` returns the commands of that control step: a joint trajectory to send (once, on
entering a move phase: the minimum-time move along the straight joint-space line at the joints' speed and
acceleration limits, picker_core.motion.profile, sampled into points), joint velocities (servo phases;
zeros while holding), gripper requests, and the result once finished. Failure codes are the Pick.action constants:
- UNREACHABLE: raised as UnreachableError by the constructor (IK of pre-position and contact), before moving.
- LOST_TARGET: the target left the hand camera for > lost_timeout twice (one re-run of the rotation stage).
- TIMEOUT: a move or the servo took too long. GRIP_FAILED: no HOLDING after contact (or a gripper FAULT),
  or the grasp lost while pulling the fruit off (DETACH: a stem that holds harder than the fingers makes
  the fruit slip out, and it stays on the plant).
- DROPPED: the gripper lost the fruit on its way to the bin (STORE: off the plant). CANCELED: `cancel()`.
The gripper is armed when the servo starts, so the beam closes it (gripper node) at contact.
A gripper that goes silent (`gripper_state` None: its node restarting) stops the grasp and release clocks,
for at most gripper_lost_timeout_s; the release is requested again every release_retry_s until it says OPEN.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.camera import PinholeCamera
from picker_core.kinematics import ArmGeometry, as_joint_vector
from picker_core.motion.profile import LineProfile
from picker_core.params import param
from picker_core.servo.laws import ServoController
from picker_core.servo.loop import LoopParams, LoopStep, Phase, ServoLoop
from picker_core.servo.pick import (
    PickParams,
    contact_standoff,
    detach_configuration,
    home_configuration,
    plan_for_target,
    side_of,
    store_configuration,
)
from picker_core.servo.types import ImageFeatures, ServoError

FloatArray = NDArray[np.float64]

# Pick.action result codes.
OK, UNREACHABLE, LOST_TARGET, TIMEOUT, GRIP_FAILED, DROPPED, CANCELED, REJECTED = range(8)
# GripperState constants.
G_OPEN, G_ARMED, G_CLOSING, G_HOLDING, G_RELEASING, G_FAULT = range(6)


class PickPhase(str, Enum):
    PRE_POSITION = "pre_position"
    ROTATION = "rotation"
    SERVO = "servo"
    GRASP = "grasp"
    DETACH = "detach"
    STORE = "store"
    RELEASE = "release"
    RETREAT = "retreat"
    DONE = "done"


MOVE_PHASES = (PickPhase.PRE_POSITION, PickPhase.DETACH, PickPhase.STORE, PickPhase.RETREAT)

# arm/servo_state phases outside a Pick (arm_servo publishes them, chassis_planner reads them).
ARM_STOWING = PickPhase.RETREAT.value  # the stow after a pick that ended at release
ARM_HOME = "idle"  # at rest, folded in the home (travel) pose
ARM_AT_REST = PickPhase.DONE.value  # at rest elsewhere: a cancel held it, or a stow timed out
# arm_servo's start-up recovery (picker_core.servo.recovery): a fruit found held is stored, then the arm stows.
ARM_RECOVER_STORE = "recover_store"  # carrying a fruit found in the gripper to the bin
ARM_RECOVER_RELEASE = "recover_release"  # releasing it over the bin
ARM_RECOVER_RETREAT = "recover_retreat"  # backing out of the canopy (and stowing) from where it was found
ARM_RECOVERY_PHASES = (ARM_RECOVER_STORE, ARM_RECOVER_RELEASE, ARM_RECOVER_RETREAT)
# Pick phases during which the fruit is in the gripper (a pick lost then ends with the fruit held).
HELD_PHASES = (PickPhase.DETACH.value, PickPhase.STORE.value, PickPhase.RELEASE.value)
# Every phase arm/servo_state can say (a pick's, its servo loop's, at rest, recovering): anything else is garbage.
ARM_PHASES = frozenset((*(p.value for p in PickPhase), *(p.value for p in Phase), ARM_HOME, *ARM_RECOVERY_PHASES))


@dataclass(frozen=True)
class SequencerTuning:
    """The pick's pace and ending a deployment tunes; the arm_servo node declares them as its parameters."""

    # 1.0 is the fastest arm time per pick with the same success as slower settings (the harvest benchmark).
    trajectory_speed_fraction: float = field(
        default=1.0, metadata=param("trajectory speed / max joint speed", range=(0.05, 1.0), dynamic=True)
    )
    trajectory_accel_fraction: float = field(
        default=1.0, metadata=param("trajectory acceleration / max joint acceleration (robot.yaml)",
                                    range=(0.05, 1.0), dynamic=True)
    )
    grasp_timeout_s: float = field(
        default=3.0, metadata=param("contact -> HOLDING limit (s)", range=(0.2, 30.0), dynamic=True)
    )
    # True: the pick finishes with OK once the fruit is released over the bin, and the caller stows the arm
    # (StowMove) while the chassis drives on; the retreat no longer adds to every pick.
    # True: detach and store are one trajectory: the store segment starts where the detach pull ends, with no
    # wait for the joints to settle at the detach pose (each segment is still the straight joint-space line, so
    # the pull leaves the canopy along the approach axis before the arm swings to the bin).
    detach_store_one_move: bool = field(
        default=True,
        metadata=param("send detach and store as one trajectory (the store starts as the pull ends); false: "
                       "two moves, the store after the joints settle at the detach pose"),
    )
    stow_after_pick: bool = field(
        default=True,
        metadata=param(
            "end a pick once the fruit is released over the bin and stow the arm outside the Pick (servo_state "
            "'retreat', then 'idle'); false: the Pick retreats home itself"
        ),
    )
    control_rate_hz: float = field(
        default=30.0, metadata=param("servo control rate (Hz; a new value applies between picks)",
                                    range=(30.0, 200.0), dynamic=True)
    )

    @property
    def control_period_s(self) -> float:
        return 1.0 / self.control_rate_hz


@dataclass(frozen=True)
class SequencerParams(SequencerTuning):
    """SequencerTuning plus the sequencer's fixed values. Times in s, tolerance in rad (m for the lift)."""

    pick: PickParams = field(default_factory=PickParams)
    loop: LoopParams = field(default_factory=LoopParams)
    # The profile times every move (a short one is short); this only keeps a move from being sent as an
    # instant jump.
    min_move_time_s: float = 0.05
    trajectory_sample_s: float = 0.05  # points every this long along a move's profile
    position_tolerance: float = 0.01
    move_timeout_margin_s: float = 3.0  # a move may take this much longer than planned
    release_timeout_s: float = 2.0
    release_retry_s: float = 1.0  # request the release again this often until the gripper says OPEN
    gripper_lost_timeout_s: float = 15.0  # the gripper silent this long during grasp or release: give up
    max_reruns: int = 1
    stall_resend_s: float = 0.4  # joints still for this long during a move -> send the trajectory again
    max_resends: int = 2


@dataclass(frozen=True)
class PickInputs:
    q: FloatArray | None  # joint positions (None: no joint_states yet)
    features: ImageFeatures | None  # latest hand-camera features (None: target not seen)
    last_image_t: float | None  # time of the latest hand-camera image
    fills_view: bool  # the fruit covers the whole hand image
    beam_blocked: bool
    gripper_state: int | None  # latest GripperState.state (None: unknown)


@dataclass(frozen=True)
class JointPath:
    """A joint trajectory to send: `points` (JOINT_NAMES order) at `times_s` since its start (increasing,
    > 0); the last point is the target."""

    times_s: tuple[float, ...]
    points: tuple[FloatArray, ...]

    @property
    def target(self) -> FloatArray:
        return self.points[-1]

    @property
    def duration_s(self) -> float:
        return self.times_s[-1]


@dataclass(frozen=True)
class PickOutputs:
    phase: PickPhase
    trajectory: JointPath | None = None  # send once
    joint_velocity: FloatArray | None = None  # servo phases: command this (zeros = stop)
    arm_gripper: bool | None = None  # call gripper/arm with this value
    release_gripper: bool = False  # call gripper/release
    servo: LoopStep | None = None  # for arm/servo_state
    result: tuple[int, str] | None = None  # (code, message) once finished
    stop_motion: bool = False  # cancel any running trajectory (sent with the result)


class JointMove:
    """One joint-space move: the trajectory once, then wait until the joints are there.

    A command can be lost or overtaken by a late one on another topic: if the joints have not moved for
    `stall_resend_s`, the remaining trajectory is sent again (at most `max_resends` times)."""

    def __init__(self, geom: ArmGeometry, params: SequencerParams) -> None:
        self.geom = geom
        self.params = params
        self.target: FloatArray | None = None
        self._deadline = math.nan
        self._resends = 0
        self._last_progress: tuple[float, FloatArray] = (math.nan, np.zeros(5))
        self._via: list[FloatArray] = []

    def path(self, q_from: FloatArray, q_to: FloatArray) -> JointPath:
        """The move's trajectory: the minimum-time profile on the joint-space line at the speed and
        acceleration fractions of the limits (without known accelerations: the slowest joint at its speed
        limit throughout, one point)."""
        p = self.params
        speeds = p.trajectory_speed_fraction * self.geom.max_speed_array
        accels = self.geom.max_accel_array
        if accels is None:
            dur = max(p.min_move_time_s, float(np.max(np.abs(q_to - q_from) / speeds)))
            return JointPath((dur,), (q_to.copy(),))
        prof = LineProfile.plan(q_from, q_to, speeds, p.trajectory_accel_fraction * accels)
        if prof.duration_s < p.min_move_time_s:
            return JointPath((p.min_move_time_s,), (q_to.copy(),))
        times, points = prof.points(p.trajectory_sample_s)
        return JointPath(tuple(times), tuple(points))

    def path_via(self, q_from: FloatArray, waypoints: list[FloatArray]) -> JointPath:
        """One trajectory through `waypoints` in turn: each segment the minimum-time line profile (`path`),
        the next starting where the previous one ends."""
        times: list[float] = []
        points: list[FloatArray] = []
        t0, q = 0.0, q_from
        for w in waypoints:
            seg = self.path(q, w)
            times.extend(t0 + ts for ts in seg.times_s)
            points.extend(seg.points)
            t0, q = t0 + seg.duration_s, w
        return JointPath(tuple(times), tuple(points))

    def duration(self, q_from: FloatArray, q_to: FloatArray) -> float:
        """Planned time of the move (s)."""
        return self.path(q_from, q_to).duration_s

    def start(self, t: float, q: FloatArray, target: FloatArray, via: tuple[FloatArray, ...] = ()) -> JointPath:
        """Begin the move at time t (s), through the joint vectors `via` first; returns the trajectory to send."""
        self._via = [v.copy() for v in via]
        path = self.path_via(q, [*self._via, target])
        self.target = target.copy()
        self._deadline = t + path.duration_s + self.params.move_timeout_margin_s
        self._resends = 0
        self._last_progress = (t, q.copy())
        return path

    def passed_via(self) -> None:
        """The joints are past the first via point: a resend no longer goes back through it."""
        if self._via:
            self._via.pop(0)

    def update(self, t: float, q: FloatArray) -> tuple[str, JointPath | None]:
        """("arrived" | "timeout" | "moving", trajectory to send again or None)."""
        assert self.target is not None, "JointMove.update before start"
        if float(np.max(np.abs(q - self.target))) <= self.params.position_tolerance:
            return "arrived", None
        if t > self._deadline:
            return "timeout", None
        t_seen, q_seen = self._last_progress
        if float(np.max(np.abs(q - q_seen))) > 1e-3:
            self._last_progress = (t, q.copy())
        elif t - t_seen > self.params.stall_resend_s and self._resends < self.params.max_resends:
            self._resends += 1
            self._last_progress = (t, q.copy())
            return "moving", self.path_via(q, [*self._via, self.target])
        return "moving", None


class StowMove:
    """The retreat after a pick that ended at release (SequencerParams.stow_after_pick), run by the caller
    outside the Pick: to the tucked home pose on the picked fruit's side, the lift where it is."""

    def __init__(self, geom: ArmGeometry, side: float, q_now: ArrayLike, params: SequencerParams) -> None:
        q = as_joint_vector(q_now)
        self.target = home_configuration(geom, side, float(q[0]), params.pick)
        self._move = JointMove(geom, params)
        self._started = False
        self.finished: str | None = None  # "home" | "timeout"

    def tick(self, t: float, q: ArrayLike | None) -> JointPath | None:
        """One control step; returns a trajectory to send (once, or again after a stall) or None."""
        if self.finished is not None or q is None:
            return None
        qv = as_joint_vector(q)
        if not self._started:
            self._started = True
            return self._move.start(t, qv, self.target)
        state, traj = self._move.update(t, qv)
        if state == "arrived":
            self.finished = "home"
        elif state == "timeout":
            self.finished = "timeout"
        return traj


class PickSequencer:
    def __init__(
        self,
        geom: ArmGeometry,
        camera: PinholeCamera,
        controller: ServoController,
        target_base: ArrayLike,
        diameter_m: float,
        params: SequencerParams | None = None,
        store_slot: int = 0,
    ) -> None:
        self.geom = geom
        self.store_slot = store_slot  # bin release slot (PickParams.bin_slots_xy, cycled)
        self.params = params or SequencerParams()
        self.target = np.asarray(target_base, dtype=float).reshape(3)
        self.diameter = diameter_m
        # Raises UnreachableError before anything moves.
        self.plan = plan_for_target(geom, self.target, diameter_m, self.params.pick)
        self.side = side_of(geom, self.target)
        contact = contact_standoff(diameter_m, self.params.pick)
        self.loop = ServoLoop(geom, camera, controller, self.target, self.params.loop, contact_depth_m=contact,
                              fruit_radius_m=contact - self.params.pick.beam_distance_m)
        self.phase = PickPhase.PRE_POSITION
        self._entered = False
        self._t_phase = math.nan
        self._joint_move = JointMove(geom, self.params)
        self._armed_requested = False
        self._release_requested = False
        self._contact_q: FloatArray | None = None
        self._t_detach_end = math.nan  # detach_store_one_move: when the trajectory's detach segment ends
        self.result: tuple[int, str] | None = None
        self._t_tick = math.nan
        self._t_release_request = -math.inf
        self._gripper_silent_s = 0.0  # in the current phase

    @property
    def q_pre(self) -> FloatArray:
        return np.asarray(self.plan.solutions[0].q, dtype=float)

    # -------------------------------------------------------------------------------------- helpers

    def _finish(self, code: int, message: str) -> PickOutputs:
        self.result = (code, message)
        self.phase = PickPhase.DONE
        return PickOutputs(
            self.phase,
            joint_velocity=np.zeros(5),
            result=self.result,
            stop_motion=True,
            arm_gripper=False if code not in (OK,) and self._armed_requested else None,
        )

    def _goto(self, phase: PickPhase, t: float) -> None:
        self.phase = phase
        self._entered = False
        self._t_phase = t
        self._gripper_silent_s = 0.0

    def _wait_for_gripper(self, t: float, dt: float, gripper_state: int | None) -> bool:
        """While the gripper is silent the phase's clock stands still (True); bounded by gripper_lost_timeout_s."""
        if gripper_state is not None:
            return False
        self._gripper_silent_s += dt
        self._t_phase += dt
        return True

    def _move(
        self, t: float, q: FloatArray, target_fn: Callable[[], FloatArray], nxt: PickPhase
    ) -> PickOutputs:
        """Send the trajectory on entry (target computed once), then wait until the joints are there."""
        if not self._entered:
            self._entered = True
            return PickOutputs(self.phase, trajectory=self._joint_move.start(t, q, target_fn()))
        return self._wait_move(t, q, nxt)

    def _wait_move(self, t: float, q: FloatArray, nxt: PickPhase) -> PickOutputs:
        """The running move: on to `nxt` when the joints are there."""
        state, again = self._joint_move.update(t, q)
        if state == "arrived":
            self._goto(nxt, t)
            return PickOutputs(self.phase)
        if state == "timeout":
            return self._finish(TIMEOUT, f"{self.phase.value}: joints did not reach the target in time")
        return PickOutputs(self.phase, trajectory=again)

    def _detach_and_store(self, t: float, q: FloatArray) -> PickOutputs:
        """Detach and store as one trajectory: the pull to the detach pose, then on to the store pose without
        waiting there; the phase is STORE once the trajectory's detach segment has run."""
        if not self._entered:
            self._entered = True
            assert self._contact_q is not None
            q_detach = detach_configuration(self.geom, self._contact_q, self.params.pick)
            q_store = store_configuration(self.geom, self.side, self.params.pick, float(q_detach[0]),
                                          self.store_slot, q_from=q_detach)
            self._t_detach_end = t + self._joint_move.duration(q, q_detach)
            return PickOutputs(self.phase, trajectory=self._joint_move.start(t, q, q_store, via=(q_detach,)))
        if t < self._t_detach_end:
            out = self._wait_move(t, q, PickPhase.STORE)
            if self.phase != PickPhase.STORE:
                return out
        else:
            self._goto(PickPhase.STORE, t)
        self._joint_move.passed_via()
        self._entered = True  # the store segment is already under way
        return self._wait_move(t, q, PickPhase.RELEASE) if t >= self._t_detach_end else PickOutputs(self.phase)

    # -------------------------------------------------------------------------------------- public

    def cancel(self) -> PickOutputs:
        return self._finish(CANCELED, f"canceled during {self.phase.value}")

    def tick(self, t: float, inp: PickInputs) -> PickOutputs:
        """One control step at time t (s)."""
        if self.result is not None:
            return PickOutputs(self.phase, result=self.result)
        dt = 0.0 if not math.isfinite(self._t_tick) else max(0.0, t - self._t_tick)
        self._t_tick = t
        if inp.q is None:
            return PickOutputs(self.phase, joint_velocity=np.zeros(5))
        q = as_joint_vector(inp.q)
        ph = self.phase
        if ph == PickPhase.PRE_POSITION:
            return self._move(t, q, lambda: self.q_pre, PickPhase.SERVO)
        if ph in (PickPhase.ROTATION, PickPhase.SERVO):
            return self._servo(t, q, inp)
        if ph == PickPhase.GRASP:
            # No commands while the gripper closes: the contact step sent the stop, and a velocity command
            # (another topic) must not be able to overtake the detach trajectory that follows.
            if inp.gripper_state == G_HOLDING:
                self._goto(PickPhase.DETACH, t)
                return PickOutputs(self.phase)
            if self._wait_for_gripper(t, dt, inp.gripper_state):
                if self._gripper_silent_s > self.params.gripper_lost_timeout_s:
                    return self._finish(GRIP_FAILED, f"gripper silent for {self._gripper_silent_s:.1f} s after contact")
                return PickOutputs(self.phase)
            if inp.gripper_state == G_FAULT or t - self._t_phase > self.params.grasp_timeout_s:
                return self._finish(
                    GRIP_FAILED, f"gripper state {inp.gripper_state} after contact, no HOLDING"
                )
            return PickOutputs(self.phase)
        if ph == PickPhase.DETACH and inp.gripper_state not in (G_HOLDING, None):
            # The stem breaks within the pull's first centimetres and nothing pulls a free fruit out of the
            # fingers: a grasp lost while pulling is a slip off a fruit still on its plant.
            return self._finish(
                GRIP_FAILED, f"grasp slipped while pulling (gripper state {inp.gripper_state} during detach)"
            )
        if ph == PickPhase.STORE and inp.gripper_state not in (G_HOLDING, None):
            return self._finish(
                DROPPED, f"gripper left HOLDING (state {inp.gripper_state}) during {ph.value}"
            )
        if ph == PickPhase.DETACH and self.params.detach_store_one_move:
            return self._detach_and_store(t, q)
        if ph == PickPhase.STORE and self.params.detach_store_one_move and self._entered:
            return self._wait_move(t, q, PickPhase.RELEASE)
        if ph == PickPhase.DETACH:
            assert self._contact_q is not None
            cq = self._contact_q
            return self._move(
                t, q, lambda: detach_configuration(self.geom, cq, self.params.pick), PickPhase.STORE
            )
        if ph == PickPhase.STORE:
            return self._move(
                t,
                q,
                lambda: store_configuration(self.geom, self.side, self.params.pick, float(q[0]), self.store_slot,
                                            q_from=q),
                PickPhase.RELEASE,
            )
        if ph == PickPhase.RELEASE:
            if not self._release_requested:
                self._release_requested = True
                self._t_release_request = t
                return PickOutputs(self.phase, release_gripper=True)
            silent = self._wait_for_gripper(t, dt, inp.gripper_state)
            lost = self._gripper_silent_s > self.params.gripper_lost_timeout_s
            timed_out = not silent and t - self._t_phase > self.params.release_timeout_s
            if inp.gripper_state == G_OPEN or lost or timed_out:
                if self.params.stow_after_pick:
                    how = " (gripper silent: the release is not confirmed)" if lost else ""
                    return self._finish(OK, f"picked and stored (arm over the bin){how}")
                self._goto(PickPhase.RETREAT, t)
                return PickOutputs(self.phase)
            if inp.gripper_state in (G_HOLDING, None) and t - self._t_release_request >= self.params.release_retry_s:
                self._t_release_request = t  # the first request may have been lost (a gripper restarting)
                return PickOutputs(self.phase, release_gripper=True)
            return PickOutputs(self.phase)
        if ph == PickPhase.RETREAT:
            out = self._move(
                t,
                q,
                lambda: home_configuration(self.geom, self.side, float(q[0]), self.params.pick),
                PickPhase.DONE,
            )
            if self.phase == PickPhase.DONE:
                return self._finish(OK, "picked and stored")
            return out
        raise ServoError(f"tick in unexpected phase {ph}")

    def _servo(self, t: float, q: FloatArray, inp: PickInputs) -> PickOutputs:
        arm = None
        if not math.isfinite(self.loop.t_start) or self.loop.phase == Phase.LOST:
            self.loop.start(t)
            if not self._armed_requested:
                self._armed_requested = True
                arm = True
        step = self.loop.step(
            t,
            q,
            self.params.control_period_s,
            inp.features,
            inp.last_image_t,
            inp.beam_blocked,
            inp.fills_view,
        )
        self.phase = PickPhase.ROTATION if step.phase == Phase.ROTATION else PickPhase.SERVO
        if step.phase == Phase.CONTACT:
            self._contact_q = q.copy()
            self._goto(PickPhase.GRASP, t)
            return PickOutputs(self.phase, joint_velocity=np.zeros(5), servo=step, arm_gripper=arm)
        if step.phase == Phase.LOST:
            if self.loop.reruns >= self.params.max_reruns:
                return self._finish(
                    LOST_TARGET, "target lost in the hand camera after re-running the rotation stage"
                )
            # Re-run the rotation stage: back to the pre-position pose, then servo again. The gripper is
            # disarmed for the swing back through the canopy (a fruit it passes must not close the fingers);
            # the servo's restart arms it again.
            if self._armed_requested:
                self._armed_requested = False
                arm = False
            self._goto(PickPhase.PRE_POSITION, t)
            return PickOutputs(self.phase, joint_velocity=np.zeros(5), servo=step, arm_gripper=arm)
        if step.phase == Phase.TIMEOUT:
            return self._finish(TIMEOUT, f"servo did not reach the fruit ({step.note})")
        return PickOutputs(self.phase, joint_velocity=step.joint_velocity, servo=step, arm_gripper=arm)
