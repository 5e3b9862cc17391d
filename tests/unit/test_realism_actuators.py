"""Actuator dials measured in the simulator: servo lag, backlash, drive speed and acceleration as the
joints reach them, encoder noise and resolution of joint_states, wheel slip in the odometry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_world.world import World

WAIST = 1


def _world(act: dict, seed: int = 0) -> World:
    return World("lab_box", seed, overrides={"realism": {"actuators": act}})


def _waist_track(w: World, target: float, steps: int) -> np.ndarray:
    q = w.joint_positions().copy()
    q[WAIST] = target
    w.command_joint_positions(q)
    out = []
    for _ in range(steps):
        w.step()
        out.append(w.joint_positions()[WAIST])
    return np.array(out)


def test_tracking_lag_delays_the_joint() -> None:
    with _world({}) as ideal, _world({"tracking_time_constant_s": 0.1}) as lag:
        a, b = _waist_track(ideal, 0.5, 400), _waist_track(lag, 0.5, 400)
    # Time to 90 % of the move: later by about the lag (~2.3 tau for a first order, less on a ramp).
    t_a = int(np.argmax(a > 0.45)) / 240.0
    t_b = int(np.argmax(b > 0.45)) / 240.0
    assert 0.05 < t_b - t_a < 0.35
    assert b[-1] == pytest.approx(0.5, abs=2e-3)


def test_backlash_is_a_dead_band_on_reversal() -> None:
    band = 0.02
    with _world({"backlash_rad": band}) as w:
        _waist_track(w, 0.3, 600)
        q_fwd = w.joint_positions()[WAIST]
        # Reverse by less than the play: the joint does not follow.
        _waist_track(w, 0.3 - 0.6 * band, 300)
        assert abs(w.joint_positions()[WAIST] - q_fwd) < 0.002
        # Reverse by more: it follows, short of the command by half the play.
        _waist_track(w, 0.2, 600)
        assert w.joint_positions()[WAIST] == pytest.approx(0.2 + band / 2, abs=0.003)


def test_drive_speed_and_acceleration_as_the_servo_reaches_them() -> None:
    with _world({"speed_fraction": 0.5, "accel_time_s": 0.5}) as w:
        lim = w.joint_speed_limits[WAIST]
        q = w.joint_positions().copy()
        q[WAIST] = 2.5
        w.command_joint_positions(q)
        speeds = []
        for _ in range(480):
            w.step()
            speeds.append(w.joint_velocities()[WAIST])
    speeds_a = np.abs(np.array(speeds))
    assert speeds_a.max() == pytest.approx(0.5 * lim, rel=0.05)
    t_reach = int(np.argmax(speeds_a > 0.45 * lim)) / 240.0
    assert 0.35 < t_reach < 0.6  # 0.5 s from rest to the (reduced) limit


def test_encoder_noise_and_resolution() -> None:
    with _world({"encoder_noise_rad": 0.002}) as w:
        q = w.joint_positions()
        err = np.array([w.measured_joint_positions() - q for _ in range(400)])
    assert err.std() == pytest.approx(0.002, rel=0.1)
    with _world({"encoder_resolution_rad": 0.0015}) as w:
        m = w.measured_joint_positions()
        assert np.allclose(m / 0.0015, np.round(m / 0.0015))
        assert np.max(np.abs(m - w.joint_positions())) <= 0.00075 + 1e-12
    with _world({}) as w:
        assert np.array_equal(w.measured_joint_positions(), w.joint_positions())


def _drive(w: World, metres: float, v: float = 0.4) -> None:
    w.set_base_twist(v, 0.0)
    w.step(int(round(metres / v * 240)))
    w.set_base_twist(0.0, 0.0)
    w.step(240)


def test_wheel_slip_makes_the_odometry_drift() -> None:
    errors = []
    for seed in range(10):
        with _world({"wheel_slip_sd": 0.03, "wheel_slip_noise": 0.0}, seed) as w:
            _drive(w, 2.0)
            (x, _, _), (ox, oy, _) = w.base_pose(), w.odometry()
            errors.append((ox - x) / (x - 0.0))
            # /tf's odom -> base_link is the odometry.
            edge = next(t for p, c, t in w.frame_tree_transforms(static=False) if (p, c) == ("odom", "base_link"))
            assert edge[0, 3] == pytest.approx(ox) and edge[1, 3] == pytest.approx(oy)
    assert np.std(errors) == pytest.approx(0.03, rel=0.5)
    with _world({"yaw_drift_sd": 0.05}, 3) as w:
        _drive(w, 2.0)
        assert abs(w.odometry()[2] - w.base_pose()[2]) > 1e-3
    with _world({}) as w:
        _drive(w, 1.0)
        assert w.odometry() == w.base_pose()
        assert math.isclose(w.odometry_twist()[0], w.base_twist()[0])
