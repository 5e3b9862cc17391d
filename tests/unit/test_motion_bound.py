"""The kinematic bound of a pick and an aisle: single-axis moves against the closed-form trapezoid, waypoints
passed or reversed at, what a drive hides, and robot.yaml's accelerations against the simulated drives."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.motion.bound import (
    MotionLimits,
    PickPoses,
    drive_time,
    finger_time,
    joint_path_time,
    pick_bound,
    run_bound,
    segment_time,
)
from picker_core.motion.profile import MotionError
from picker_core.robot_config import load_robot_config

ROBOT = load_robot_config()
LIMITS = MotionLimits.from_robot(ROBOT)


def closed_form(d: float, v: float, a: float) -> float:
    d = abs(d)
    return d / v + v / a if d >= v * v / a else 2.0 * math.sqrt(d / a)


@pytest.mark.parametrize("joint", range(5))
@pytest.mark.parametrize("d", [0.005, 0.05, 0.3, 1.2])
def test_single_axis_move_is_the_closed_form_trapezoid(joint: int, d: float) -> None:
    q0 = np.array([0.4, 1.5, 1.5, -1.5, 0.0])
    q1 = q0.copy()
    q1[joint] += d
    v, a = LIMITS.joint_speed[joint], LIMITS.joint_accel[joint]
    assert segment_time([q0, q1], LIMITS) == pytest.approx(closed_form(d, v, a), rel=1e-12)
    # The same move as a pick's approach (the only moving joint, everything else at rest).
    poses = PickPoses.of(q0, q0, q1, q1, q1)
    assert pick_bound(poses, LIMITS).approach_s == pytest.approx(closed_form(d, v, a), rel=1e-12)


def test_a_waypoint_is_passed_at_speed_unless_the_axis_reverses() -> None:
    v, a = 1.5, 10.0
    # Monotone through 0.4: one trapezoid over the whole 1.0.
    assert joint_path_time([0.0, 0.4, 1.0], v, a) == pytest.approx(closed_form(1.0, v, a))
    # Reverses at 1.0: two rest-to-rest moves.
    assert joint_path_time([0.0, 1.0, 0.3], v, a) == pytest.approx(closed_form(1.0, v, a) + closed_form(0.7, v, a))
    assert joint_path_time([0.2, 0.2, 0.2], v, a) == 0.0


def test_segment_is_the_slowest_joint_each_on_its_own_profile() -> None:
    q0 = np.array([0.3, 0.0, 1.5, -1.5, 0.0])
    q1 = np.array([0.5, 1.0, 1.4, -1.6, 0.5])
    per = [closed_form(q1[j] - q0[j], LIMITS.joint_speed[j], LIMITS.joint_accel[j]) for j in range(5)]
    assert segment_time([q0, q1], LIMITS) == pytest.approx(max(per))
    assert segment_time([q0, q1], LIMITS, joints=(2, 3, 4)) == pytest.approx(max(per[2:]))


def test_first_pick_after_a_drive_pays_only_the_unfolding() -> None:
    home = np.array([0.4, math.pi / 2, 2.09, -2.09, 0.0])
    pre = np.array([0.9, 1.2, 1.7, -1.9, 0.2])
    contact, detach, store = pre + [0, 0, -0.1, 0.1, 0], pre + [0, 0, 0.05, 0, 0.35], pre + [0, 1.0, 0, 0, -1]
    after = pick_bound(PickPoses.of(home, pre, contact, detach, store, after_drive=True), LIMITS)
    same_stop = pick_bound(PickPoses.of(home, pre, contact, detach, store), LIMITS)
    lift_t = closed_form(0.5, LIMITS.joint_speed[0], LIMITS.joint_accel[0])
    assert same_stop.pre_position_s == pytest.approx(lift_t)  # the lift is the slowest joint
    assert after.pre_position_s == pytest.approx(segment_time([home, pre], LIMITS, (2, 3, 4)))
    assert after.pre_position_s < same_stop.pre_position_s
    assert after.total_s == pytest.approx(sum(after.phases.values()))


def test_fingers_drive_and_run() -> None:
    g = ROBOT.gripper
    assert finger_time(0.07, LIMITS) == pytest.approx(0.5 * (g.open_gap - 0.07) / g.finger_speed)
    assert finger_time(math.nan, LIMITS) == 0.0 and finger_time(0.2, LIMITS) == 0.0
    ch = ROBOT.chassis
    assert drive_time(6.0, LIMITS) == pytest.approx(closed_form(6.0, ch.max_linear_speed, ch.max_linear_accel))
    q = np.zeros(5) + [0.4, 1.0, 1.5, -1.5, 0.0]
    rb = run_bound([PickPoses.of(q, q, q, q, q, diameter_m=0.07)] * 2, [6.0], LIMITS)
    assert rb.total_s == pytest.approx(2 * 2 * finger_time(0.07, LIMITS) + drive_time(6.0, LIMITS))
    assert rb.per_fruit_s() == pytest.approx(rb.total_s / 2)
    assert run_bound([], [6.0], LIMITS).per_fruit_s() is None


def test_bad_limits_and_poses_are_refused() -> None:
    with pytest.raises(MotionError):
        MotionLimits((1.0,) * 5, (1.0, 1.0, 1.0, 1.0, 0.0), 0.6, 0.8, 0.15, 0.1)
    with pytest.raises(MotionError):
        PickPoses.of([0.0] * 4, [0.0] * 5, [0.0] * 5, [0.0] * 5, [0.0] * 5)
    with pytest.raises(MotionError):
        joint_path_time([0.0, math.inf], 1.0, 1.0)


def test_robot_yaml_accelerations_are_the_simulated_drives() -> None:
    from picker_world.robot import ARM_ACCEL_TIME_S

    want = np.asarray(ROBOT.arm.max_joint_speed) / ARM_ACCEL_TIME_S
    assert np.allclose(ROBOT.arm.max_joint_accel, want, rtol=1e-4)
