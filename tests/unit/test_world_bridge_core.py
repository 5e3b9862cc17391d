"""The sim_bridge node's logic without ROS (SimBridgeCore): command checks and throttled reports, pacing
with the trajectory followed, watchdogs, what each tick publishes, parameters and diagnostics."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from picker_core.params import ParameterError, validate
from picker_world.bridge_core import SimBridgeCore, stamp_parts, yaw_quaternion
from picker_world.bridge_params import SimBridgeParams, parse_overrides


def make(**values: object) -> SimBridgeCore:
    return SimBridgeCore(validate(SimBridgeParams, {"scenario": "lab_box", "renderer": "tiny", **values}))


@pytest.fixture
def core():  # noqa: ANN201
    c = make(rtf=0.0)
    yield c
    c.world.close()


def test_bad_commands_are_rejected_once_per_throttle_period_and_counted(core: SimBridgeCore) -> None:
    first = core.cmd_vel([math.nan, 0, 0, 0, 0, 0], wall=10.0)
    assert len(first) == 1 and first[0].event is not None and first[0].event[0] == "command_rejected"
    assert first[0].warning is not None and "cmd_vel" in first[0].warning
    assert core.cmd_vel([math.nan, 0, 0, 0, 0, 0], wall=10.5) == [], "throttled: no warning, no event"
    again = core.cmd_vel([math.nan, 0, 0, 0, 0, 0], wall=12.1)
    assert again[0].warning is not None and "1 more since the last warning" in again[0].warning
    assert core.world.base_twist() == (0.0, 0.0) and core.world.chassis.state.v_cmd == 0.0, "actuators hold"
    assert core.gripper(math.inf, wall=20.0)[0].event is not None
    assert core.arm_velocity([0.0, 0.0], wall=20.0)[0].event is not None


def test_holonomic_and_out_of_range_commands_are_clamped_with_a_warning(core: SimBridgeCore) -> None:
    notes = core.cmd_vel([9.0, 0.3, 0, 0, 0, 0.1], wall=0.0)
    warnings = [n.warning for n in notes]
    assert any("differential" in (w or "") for w in warnings) and any("linear.x" in (w or "") for w in warnings)
    assert all(n.event is None for n in notes), "clamping is not an event"
    assert core.world.chassis.state.v_cmd == core.world.robot_config.chassis.max_linear_speed
    notes = core.gripper(3.0, wall=0.0)
    assert notes[0].warning is not None and "closure" in notes[0].warning
    assert core.world.gripper.closure_cmd == 1.0


def test_advance_follows_a_trajectory_and_the_arm_watchdog_holds_velocity_commands(core: SimBridgeCore) -> None:
    w = core.world
    q0 = w.joint_positions()
    target = q0.copy()
    target[1] += 0.3
    assert core.trajectory(["waist_joint"], [0.5], [[float(target[1])]], wall=0.0) == []
    clocks: list[float] = []
    for k in range(200):  # rtf 0: a fixed chunk of steps per call
        core.advance(float(k), clocks.append)
    assert w.time_s > 1.0 and np.all(np.diff(clocks) > 0)
    assert w.joint_positions()[1] == pytest.approx(target[1], abs=2e-3)
    assert core.trajectory([], [], [], wall=0.0) == [] and core.plan is None and w.arm_mode() == "hold"
    core.arm_velocity([0.0, 0.2, 0.0, 0.0, 0.0], wall=0.0)
    assert w.arm_mode() == "velocity"
    notes = []
    for k in range(50):
        notes += core.advance(300.0 + k, clocks.append)
    events = [n.event for n in notes if n.event is not None]
    assert [e[0] for e in events] == ["watchdog"] and "arm held" in events[0][2]
    assert w.arm_mode() == "hold"


def test_paused_the_world_stands_still_and_reset_restarts_sim_time(core: SimBridgeCore) -> None:
    core.advance(0.0, lambda t: None)
    assert core.pause(True, wall=1.0) == "paused"
    t = core.world.time_s
    assert core.advance(2.0, lambda t: None) == [] and core.world.time_s == t
    assert core.pause(False, wall=3.0) == "running"
    core.advance(4.0, lambda t: None)
    assert core.world.time_s > t
    assert "reset" in core.reset(wall=5.0) and core.world.time_s == 0.0


def test_tick_plan_renders_on_demand_cameras_only_on_request() -> None:
    core = make(global_cameras_on_demand=True, stereo_rate_hz=1.0, fixed_camera_rate_hz=2.0)
    try:
        first = core.tick_plan(0.0, wall=0.0)
        assert first.cameras["stereo"] == "info" and first.cameras["fixed_camera"] == "info"
        assert first.joint_states and first.tf and first.beam and first.fruits and first.diagnostics
        core.capture("stereo")
        plan = core.tick_plan(0.001, wall=0.001)
        assert plan.cameras == {"stereo": "frame"} and plan.tf, "a capture renders now, with its tf"
        assert "stereo" not in core.tick_plan(0.002, wall=0.002).cameras, "the request is consumed"
        assert core.hand_camera_idle()
        assert "enabled" in core.enable_hand_camera(True) and not core.hand_camera_idle()
    finally:
        core.world.close()


def test_parameters_are_checked_and_overrides_must_be_a_mapping() -> None:
    names = {f.name for f in dataclasses.fields(SimBridgeParams)}
    assert {"scenario", "rtf", "hand_camera_rate_hz", "passive_subscribers", "start_paused"} <= names
    with pytest.raises(ParameterError, match="rtf"):
        validate(SimBridgeParams, {"rtf": 50.0})
    assert parse_overrides("  ") is None and parse_overrides("{params: {vertex: 3}}") == {"params": {"vertex": 3}}
    with pytest.raises(ParameterError, match="scenario_overrides"):
        parse_overrides("[1, 2]")
    with pytest.raises(ParameterError, match="scenario_overrides"):
        parse_overrides("{a: [}")
    with pytest.raises(ParameterError, match="'scenario'"):
        make(scenario="no_such_scenario")
    c = make(scenario_overrides="{params: {vertex: 3}}")
    try:
        assert [f.id for f in c.world.fruits()] == ["box_3"]
    finally:
        c.world.close()


def test_diagnostics_and_message_helpers(core: SimBridgeCore) -> None:
    for k in range(5):
        core.advance(0.1 * k, lambda t: None)
    d = core.diagnostics()
    assert not d.warn, "rtf 0 (free-run) has no target to miss"
    assert d.values["renderer"] == "tiny" and "render_ms_median.hand_camera" in d.values
    assert float(d.values["physics_hz_achieved"]) > 0  # type: ignore[arg-type]
    names, pos, vel = core.joint_state()
    assert len(names) == len(pos) == len(vel) == 7 and names[-1] == "finger_right_joint"
    d_m, rng = core.beam_range()
    assert d_m == pytest.approx(0.01) and rng == math.inf
    assert stamp_parts(12.25) == (12, 250_000_000) and stamp_parts(3.0) == (3, 0)
    # A fraction that rounds up to a whole second carries into sec.
    assert stamp_parts(1.9999999999) == (2, 0)
    q = yaw_quaternion(math.pi / 2)
    assert q == pytest.approx((0.0, 0.0, math.sqrt(0.5), math.sqrt(0.5)))
