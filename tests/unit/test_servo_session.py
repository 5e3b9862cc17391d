"""The arm_servo node's state across goals: goal checks, one pick run with its hand-camera tracking, the
stow after it and the servo_state it reports between picks, the action feedback."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.servo.arm_config import ArmConfig
from picker_core.servo.features import HandObservation
from picker_core.servo.laws import LawParams
from picker_core.servo.pick import home_configuration
from picker_core.servo.pick_fsm import (
    ARM_AT_REST,
    ARM_HOME,
    ARM_STOWING,
    CANCELED,
    G_ARMED,
    G_HOLDING,
    G_OPEN,
    OK,
    PickInputs,
    PickOutputs,
    PickPhase,
    SequencerTuning,
)
from picker_core.servo.session import (
    FEEDBACK_PERIOD_S,
    IDLE_PERIOD_S,
    ArmRest,
    FeedbackThrottle,
    PickRun,
    ServoReport,
    goal_problem,
)
from picker_core.servo.types import ImageFeatures
from servo_fixtures import GEOM, HAND

DT = 1.0 / 30.0
ESTIMATE = np.array([0.068, -0.40, 0.944])


def test_goal_problems() -> None:
    assert goal_problem((0.1, -0.4, 0.9), "", "base_link", False) is None
    assert goal_problem((0.1, -0.4, 0.9), "base_link", "base_link", False) is None
    assert "non-finite" in goal_problem((math.nan, -0.4, 0.9), "base_link", "base_link", False)
    assert "'map' is not 'base_link'" in goal_problem((0.1, -0.4, 0.9), "map", "base_link", False)
    assert "another pick" in goal_problem((0.1, -0.4, 0.9), "", "base_link", True)


def start(config: ArmConfig | None = None, source: str = "stereo", slot: int = 0) -> PickRun:
    return PickRun.start(GEOM, config or ArmConfig(), HAND, ESTIMATE, 0.07, source, "f1", slot)


def servo_step(run: PickRun) -> PickOutputs:
    """The first step with a servo command (shi_p: no rotation stage), the arm at the pre-position."""
    q, t = np.asarray(run.seq.q_pre), 0.0
    run.tracker.features = ImageFeatures(u=HAND.cx + 9, v=HAND.cy, area=3e4)
    for _ in range(5):
        run.tracker.last_image_t = t
        out = run.seq.tick(t, run.inputs(q, False, G_OPEN))
        if out.servo is not None and out.servo.command is not None:
            return out
        t += DT
    raise AssertionError("no servo command")


def run_to_result(run: PickRun, robot_q: np.ndarray, grip: bool = True) -> tuple[PickOutputs, np.ndarray]:
    """Tick the run on a robot that follows every command at once; the beam after 20 servo steps."""
    q, gripper, t = robot_q.copy(), G_OPEN, 0.0
    seen = ImageFeatures(u=HAND.cx + 2, v=HAND.cy - 1, area=3e4)
    for k in range(400):
        run.tracker.features, run.tracker.last_image_t = seen, t
        out, error = run.step(t, run.inputs(q, run.seq.phase == PickPhase.SERVO and k > 20, gripper))
        assert error is None
        run.out = out
        if out.trajectory is not None:
            q = out.trajectory[0].copy()
        if out.joint_velocity is not None:
            q = q + out.joint_velocity * DT
        if out.arm_gripper:
            gripper = G_ARMED
        if out.release_gripper:
            gripper = G_OPEN
        if run.seq.phase == PickPhase.GRASP and gripper == G_ARMED and grip:
            gripper = G_HOLDING
        if out.result is not None:
            return out, q
        t += DT
    raise AssertionError("no result")


def test_a_pick_over_the_bin_is_followed_by_the_stow_then_idle_at_5_hz() -> None:
    rest = ArmRest(GEOM, stow_after_pick=True)
    run = start(slot=rest.store_slot(ESTIMATE))
    rest.pick_started()
    out, q = run_to_result(run, GEOM.mid_configuration())
    assert out.result is not None and out.result[0] == OK
    assert rest.after_result(run, failed=False, q=q) and not rest.stowed
    rest.pick_finished(run, OK)
    assert rest.store_slot(ESTIMATE) == 1  # the next fruit on this side goes to the next bin slot
    first = rest.step(10.0, q)
    assert first.phase == ARM_STOWING and first.trajectory is not None
    home = home_configuration(GEOM, run.seq.side, float(q[0]), run.seq.params.pick)
    np.testing.assert_allclose(first.trajectory[0], home)
    arrived = rest.step(10.0 + DT, first.trajectory[0])
    assert arrived.phase == ARM_HOME and rest.stowed and rest.stow is None  # said at once on arrival
    assert rest.step(10.0 + DT + 0.5 * IDLE_PERIOD_S, home).phase is None
    assert rest.step(10.0 + DT + 1.2 * IDLE_PERIOD_S, home).phase == ARM_HOME


def test_a_cancel_holds_the_arm_and_a_failure_inside_stows_it() -> None:
    rest = ArmRest(GEOM, stow_after_pick=True)
    run = start()
    run.out = run.seq.cancel()
    rest.held()
    assert not rest.after_result(run, failed=False, q=GEOM.mid_configuration())
    assert rest.step(0.0, GEOM.mid_configuration()).phase == ARM_AT_REST
    failed = start()
    failed.out = failed.seq.cancel()  # what a step that raised returns
    assert failed.out.result is not None and failed.out.result[0] == CANCELED
    assert rest.after_result(failed, failed=True, q=GEOM.mid_configuration()) and rest.stow is not None
    assert not rest.after_result(failed, failed=True, q=None)  # no joint state: nothing to stow from


def test_without_stow_the_arm_is_home_only_after_its_own_retreat() -> None:
    rest = ArmRest(GEOM, stow_after_pick=False)
    cfg = ArmConfig(sequencer=SequencerTuning(stow_after_pick=False))
    run = start(cfg)
    out, q = run_to_result(run, GEOM.mid_configuration())
    assert out.result is not None and out.result[0] == OK and out.result[1] == "picked and stored"
    assert not rest.after_result(run, failed=False, q=q) and rest.stowed
    failed = start(cfg)
    _out, q = run_to_result(failed, GEOM.mid_configuration(), grip=False)
    assert not rest.after_result(failed, failed=False, q=q) and not rest.stowed
    assert rest.step(0.0, q).phase == ARM_AT_REST


def test_a_step_that_fails_inside_cancels_the_pick_with_the_error() -> None:
    run = start()
    bad = PickInputs(q=np.zeros(4), features=None, last_image_t=0.0, fills_view=False, beam_blocked=False,
                     gripper_state=G_OPEN)
    out, error = run.step(0.0, bad)
    assert error is not None and "5 values" in error
    assert out.result is not None and out.result[0] == CANCELED and out.stop_motion


def test_images_are_tracked_only_while_servoing_and_acquired_by_the_estimate_source() -> None:
    run = start(source="fixed")
    q = np.asarray(run.seq.q_pre)
    run.tracker.anchor = (10.0, 10.0)
    assert run.image_request(1.0, q, HAND) is None  # no step yet: not servoing
    assert run.tracker.anchor is None and run.tracker.last_image_t == 1.0
    run.out = PickOutputs(PickPhase.SERVO)
    req = run.image_request(1.1, q, HAND)
    assert req is not None and req.params.gate_px == 220.0 and req.anchor == run.seq.loop.predicted_uv(q)
    assert 0.0 < req.radius_px < HAND.width
    feats = ImageFeatures(u=150.0, v=118.0, area=2e4)
    run.tracker.update(HandObservation(feats, 1, 0.12, False, radius_px=41.0))
    req = run.image_request(1.2, q, HAND)
    assert req is not None and req.anchor == (150.0, 118.0) and req.radius_px == 41.0
    assert req.params.gate_px == 130.0  # tracking keeps the normal gate
    assert run.inputs(q, False, None).features == feats
    run.tracker.update(HandObservation(None, 0, math.nan, True))
    assert run.tracker.anchor is None and run.inputs(q, False, None).fills_view
    assert start(source="stereo+fixed").tracker.acquire_params.gate_px == 130.0


def test_feedback_on_every_phase_change_and_throttled_within_a_phase() -> None:
    fb = FeedbackThrottle()
    assert fb.update(None, 0.0) is None
    first = fb.update(PickOutputs(PickPhase.PRE_POSITION), 0.0)
    assert first is not None and first.phase == "pre_position" and first.pixel_error == 0.0
    assert fb.update(PickOutputs(PickPhase.PRE_POSITION), 0.05) is None  # no news
    step = servo_step(start(ArmConfig(law=LawParams(controller="shi_p"))))
    assert step.servo is not None and step.servo.command is not None
    sent = fb.update(step, 0.1)
    assert sent is not None and sent.phase == step.phase.value  # a phase change: at once
    assert fb.update(step, 0.1 + FEEDBACK_PERIOD_S / 2) is None
    later = fb.update(step, 0.1 + FEEDBACK_PERIOD_S)
    assert later is not None and later.pixel_error == pytest.approx(step.servo.command.pixel_error)


def test_servo_report_contents() -> None:
    idle = ServoReport.of(None, ARM_HOME, "")
    assert idle.phase == "idle" and idle.joint_velocity == (0.0,) * 5 and math.isnan(idle.pixel_error)
    assert idle.e_omega == () and idle.fruit_id == ""
    step = servo_step(start(ArmConfig(law=LawParams(controller="shi_p"))))
    r = ServoReport.of(step, None, "f1")
    assert step.servo is not None and r.phase == step.servo.phase.value and r.fruit_id == "f1"
    assert len(r.e_omega) == 3 and r.joint_velocity == tuple(float(v) for v in step.joint_velocity)
    assert ServoReport.of(step, ARM_STOWING, "").phase == "retreat"
