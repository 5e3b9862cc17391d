"""The sim_bridge's pure logic (watchdogs, command checks, trajectories, pacing) and the chassis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_world.bridge import (
    CommandRejected,
    Pacer,
    RateGate,
    Throttle,
    Watchdog,
    clamp_report,
    finite_vector,
    plan_trajectory,
)
from picker_world.errors import WorldCommandError
from picker_world.robot_config import JOINT_NAMES
from picker_world.world import World

LO = np.array([0.0, -2.3, 0.87, -2.27, -1.4])
HI = np.array([1.2, 2.3, 2.27, -1.05, 1.4])


def test_watchdog_trips_once_after_the_timeout() -> None:
    dog = Watchdog(0.5)
    assert dog.tripped and not dog.check(10.0), "never fed: idle, nothing to report"
    dog.feed(1.0)
    assert not dog.check(1.5)
    assert dog.check(1.51)
    assert dog.tripped and not dog.check(2.0), "reported once"
    dog.feed(3.0)
    assert not dog.tripped


def test_finite_vector_rejects_nan_inf_and_wrong_sizes() -> None:
    assert finite_vector([1, 2, 3, 4, 5], 5, "x").tolist() == [1, 2, 3, 4, 5]
    for bad, reason in (
        ([1, 2, math.nan, 4, 5], "non_finite"),
        ([1, 2, 3, 4, math.inf], "non_finite"),
        ([1, 2], "size"),
    ):
        with pytest.raises(CommandRejected) as err:
            finite_vector(bad, 5, "arm_controller/commands")
        assert err.value.reason == reason and "arm_controller/commands" in str(err.value)


def test_clamp_report_names_the_clamped_entries() -> None:
    out, names = clamp_report(np.array([0.1, 5.0, -9.0]), np.array([-1.0] * 3), np.array([1.0] * 3), "abc")
    assert out.tolist() == [0.1, 1.0, -1.0] and names == ["b", "c"]


def test_trajectory_validation() -> None:
    q0 = np.array([0.5, 0.0, 1.5, -1.5, 0.0])
    with pytest.raises(CommandRejected, match="unknown joints"):
        plan_trajectory(["waist_joint", "finger_left_joint"], [1.0], [[0.1, 0.0]], q0, 0.0, LO, HI)
    with pytest.raises(CommandRejected, match="strictly increasing") as err:
        plan_trajectory(["waist_joint"], [1.0, 1.0], [[0.1], [0.2]], q0, 0.0, LO, HI)
    assert err.value.reason == "time_order"
    with pytest.raises(CommandRejected):
        plan_trajectory(["waist_joint"], [1.0, 0.5], [[0.1], [0.2]], q0, 0.0, LO, HI)
    with pytest.raises(CommandRejected, match="non-finite"):
        plan_trajectory(["waist_joint"], [1.0], [[math.nan]], q0, 0.0, LO, HI)
    with pytest.raises(CommandRejected, match="2 positions for 1 joints"):
        plan_trajectory(["waist_joint"], [1.0], [[0.1, 0.2]], q0, 0.0, LO, HI)
    with pytest.raises(CommandRejected, match="twice"):
        plan_trajectory(["waist_joint", "waist_joint"], [1.0], [[0.1, 0.2]], q0, 0.0, LO, HI)


def test_trajectory_sampling_and_clamping() -> None:
    q0 = np.array([0.5, 0.0, 1.5, -1.5, 0.0])
    plan, clamped = plan_trajectory(
        ["elbow_joint", "waist_joint"], [1.0, 3.0], [[-1.2, 1.0], [-0.5, 2.0]], q0, 10.0, LO, HI
    )
    assert clamped == ["elbow_joint"], "elbow -0.5 rad is beyond its -1.05 rad limit"
    assert plan.sample(10.0) == pytest.approx(q0)
    mid = plan.sample(10.5)
    assert mid[1] == pytest.approx(0.5) and mid[3] == pytest.approx(-1.35)
    assert mid[[0, 2, 4]] == pytest.approx(q0[[0, 2, 4]]), "joints not named hold"
    assert plan.sample(12.0)[1] == pytest.approx(1.5)
    assert plan.sample(99.0)[3] == pytest.approx(HI[3]) and plan.done(13.0) and not plan.done(12.9)
    assert JOINT_NAMES[plan.joint_index[0]] == "elbow_joint"


def test_rate_gate_has_no_drift_and_no_bursts() -> None:
    gate = RateGate(10.0)
    fired = [t for t in np.arange(0.0, 1.0, 0.001) if gate.due(float(t))]
    assert len(fired) == 10
    assert gate.due(5.0) and not gate.due(5.05), "after a stall: one message, not a burst"
    assert not RateGate(0.0).due(1.0)


def test_pacer_follows_the_rtf_and_forgives_big_lags() -> None:
    pacer = Pacer(1.0, 1 / 240)
    sim = 0.0
    pacer.anchor(100.0, sim)
    total = 0
    for k in range(1, 101):  # 1 s of wall time in 10 ms ticks
        n = pacer.steps_due(100.0 + k * 0.01, sim)
        sim += n / 240
        total += n
        pacer.record(100.0 + k * 0.01, sim)
    assert total == pytest.approx(240, abs=2)
    assert pacer.achieved_rtf() == pytest.approx(1.0, abs=0.03)
    n = pacer.steps_due(110.0, sim)  # a 9 s stall
    assert n <= int(0.25 * 240) + 1, "the debt beyond max_lag is dropped, not raced through"
    fast = Pacer(2.0, 1 / 240)
    fast.anchor(0.0, 0.0)
    assert fast.steps_due(0.1, 0.0) == 48
    free = Pacer(0.0, 1 / 240, free_run_chunk=3)
    assert free.steps_due(0.0, 0.0) == 3 and free.steps_due(0.0, 123.0) == 3


def test_throttle() -> None:
    th = Throttle(2.0)
    assert th.allow("a", 0.0) and not th.allow("a", 1.0) and th.allow("b", 1.0) and th.allow("a", 2.1)
    assert th.suppressed == {"a": 1}


def test_chassis_is_clamped_accel_limited_and_integrates() -> None:
    with World("lab_box", seed=0, renderer="tiny") as w:
        ch = w.robot_config.chassis
        assert w.set_base_twist(5.0, -9.0) == (ch.max_linear_speed, -ch.max_angular_speed)
        with pytest.raises(WorldCommandError):
            w.set_base_twist(math.nan, 0.0)
        w.set_base_twist(0.5, 0.0)
        w.step(24)  # 0.1 s: accel-limited to 0.08 m/s
        assert w.base_twist()[0] == pytest.approx(ch.max_linear_accel * 0.1, abs=1e-6)
        w.step(240 * 2)
        x, y, yaw = w.base_pose()
        ramp = 0.5 / ch.max_linear_accel
        expected = 0.5 * (2.1 - ramp) + 0.5 * 0.5 * ramp
        assert x == pytest.approx(expected, abs=0.01) and y == pytest.approx(0.0, abs=1e-9)
        base = w.link_transform("base_link")
        assert base[:3, 3] == pytest.approx([x, y, 0.0], abs=1e-6)
        w.set_base_twist(0.0, 1.0)
        w.step(240 * 2)
        assert w.base_pose()[2] > 1.5
