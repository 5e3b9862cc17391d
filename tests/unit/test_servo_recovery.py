"""arm_servo's start-up recovery (picker_core.servo.recovery): an arm found in the canopy with a fruit is
backed out, carried over the bin, released and stowed; an empty one is backed out and stowed; one at home is
left alone; the wait for the inputs is bounded. A kinematic arm follows every trajectory sent."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.kinematics import forward
from picker_core.servo.pick import PickParams, home_configuration, plan_for_target, store_configuration
from picker_core.servo.pick_fsm import G_HOLDING, G_OPEN, G_RELEASING, SequencerParams
from picker_core.servo.recovery import CANOPY_RADIUS_M, StartupRecovery, palm_radius
from servo_fixtures import GEOM

DT = 1.0 / 30.0
PARAMS = SequencerParams()


def canopy_pose() -> np.ndarray:
    """The contact pose of a fruit in the right row (the arm in the canopy)."""
    plan = plan_for_target(GEOM, np.array([0.05, -0.42, 0.75]), 0.07, PickParams())
    return np.asarray(plan.solutions[-1].q, dtype=float)


def run(q0: np.ndarray, gripper: int | None, beam: bool | None = None, t_max: float = 40.0):  # noqa: ANN201
    """Closed loop: the arm moves to each trajectory's target at its pace; the gripper opens 0.3 s after a
    release request. Returns (recovery, phases in order, final q, release requests, palm radii on the way)."""
    rec = StartupRecovery(GEOM, PARAMS, 0.0, store_slot=0)
    run.store_targets = []
    q = q0.copy()
    target, speed = q.copy(), np.zeros(5)
    phases: list[str] = []
    releases, radii = 0, []
    t, t_open = 0.0, math.inf
    while t < t_max and rec.finished is None:
        if t >= t_open:
            gripper = G_OPEN
        step = rec.step(t, q, gripper, beam)
        if step.phase is not None and (not phases or phases[-1] != step.phase):
            phases.append(step.phase)
        if step.trajectory is not None:
            target, dur = step.trajectory.target, step.trajectory.duration_s
            if step.phase == "recover_store":
                run.store_targets.append(target.copy())
            speed = np.abs(target - q) / max(dur, 1e-3)
        if step.release_gripper:
            releases += 1
            gripper, t_open = G_RELEASING, t + 0.3
        q = q + np.clip(target - q, -speed * DT, speed * DT)
        radii.append(palm_radius(GEOM, q))
        t += DT
    return rec, phases, q, releases, radii


def test_a_fruit_held_in_the_canopy_is_backed_out_stored_released_and_the_arm_stowed() -> None:
    q0 = canopy_pose()
    assert palm_radius(GEOM, q0) > CANOPY_RADIUS_M
    rec, phases, q, releases, radii = run(q0, G_HOLDING)
    assert rec.held and rec.finished == "home", rec.message
    assert phases == ["recover_retreat", "recover_store", "recover_release", "recover_retreat"]
    assert releases == 1
    home = home_configuration(GEOM, -1.0, float(q[0]), PARAMS.pick)
    assert float(np.max(np.abs(q - home))) < 0.02
    # The back-out pulls the palm toward the robot before anything else moves it.
    assert radii[10] < radii[0]


def test_the_store_goes_over_the_bin_on_the_side_the_arm_faces() -> None:
    run(canopy_pose(), G_HOLDING)
    (store,) = run.store_targets
    np.testing.assert_allclose(store, store_configuration(GEOM, -1.0, PARAMS.pick, float(canopy_pose()[0])))
    palm = forward(GEOM, store)[:3, 3]
    assert palm[1] < 0.0 and palm[2] >= PARAMS.pick.store_min_palm_z_m - 1e-6  # the right half, over the walls


def test_an_empty_arm_in_the_canopy_is_backed_out_and_stowed_without_a_release() -> None:
    rec, phases, q, releases, _ = run(canopy_pose(), G_OPEN)
    assert rec.held is False and rec.finished == "home"
    assert phases == ["recover_retreat"] and releases == 0


def test_an_arm_at_home_is_left_alone() -> None:
    home = home_configuration(GEOM, 1.0, 0.4, PARAMS.pick)
    rec = StartupRecovery(GEOM, PARAMS, 0.0)
    step = rec.step(0.0, home, G_OPEN, False)
    assert step.trajectory is None and rec.finished == "home"


def test_without_a_gripper_state_the_beam_decides_after_the_wait() -> None:
    rec = StartupRecovery(GEOM, PARAMS, 0.0, wait_s=2.0)
    assert rec.step(1.0, canopy_pose(), None, True).phase is None  # still waiting for gripper/state
    assert rec.step(2.5, canopy_pose(), None, True).phase == "recover_retreat"
    assert rec.held is True


@pytest.mark.parametrize("q", [None])
def test_no_joint_states_ends_the_wait(q) -> None:  # noqa: ANN001
    rec = StartupRecovery(GEOM, PARAMS, 0.0, wait_s=1.0)
    assert rec.step(0.5, q, G_OPEN, False).phase is None and rec.finished is None
    rec.step(3.5, q, G_OPEN, False)
    assert rec.finished == "no joint states"
