"""The simulated arm is Shi's D-H arm (eq. 3, y row fixed); joint commands checked and limited."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.kinematics import ArmGeometry, base_T_tool_link
from picker_core.transforms import invert
from picker_world.errors import WorldCommandError
from picker_world.world import ARM_ACCEL_TIME_S, World


@pytest.fixture(scope="module")
def world():
    w = World("lab_box", seed=0, renderer="tiny")
    yield w
    w.close()


def dh_eq3(w: World, q: np.ndarray) -> np.ndarray:
    """Shi eq. 3 with eq. 6's y-row typo fixed, in arm_base_link (own reference, not picker_core)."""
    a = w.robot_config.arm
    _, t1, t2, t3, t4 = q
    r = a.a2 * math.cos(t2) + a.a3 * math.cos(t2 + t3) + a.a4 * math.cos(t2 + t3 + t4)
    z = a.d1 + a.a2 * math.sin(t2) + a.a3 * math.sin(t2 + t3) + a.a4 * math.sin(t2 + t3 + t4)
    return np.array([math.cos(t1) * r, math.sin(t1) * r, z])


def test_sim_fk_equals_dh_over_1000_samples(world: World) -> None:
    geom = ArmGeometry.from_yaml(world.config_dir / "robot.yaml")
    rng = np.random.default_rng(3)
    worst_pos, worst_rot, worst_eq3 = 0.0, 0.0, 0.0
    for _ in range(1000):
        q = rng.uniform(world.joint_lower, world.joint_upper)
        world.reset_joint_positions(q)
        base_T_tool = invert(world.link_transform("base_link")) @ world.link_transform("tool_link")
        ref = base_T_tool_link(geom, q)
        worst_pos = max(worst_pos, float(np.linalg.norm(base_T_tool[:3, 3] - ref[:3, 3])))
        worst_rot = max(worst_rot, float(np.abs(base_T_tool[:3, :3] - ref[:3, :3]).max()))
        ab_T_tool = invert(world.link_transform("arm_base_link")) @ world.link_transform("tool_link")
        worst_eq3 = max(worst_eq3, float(np.linalg.norm(ab_T_tool[:3, 3] - dh_eq3(world, q))))
    assert worst_pos < 1e-3, f"sim palm differs from picker_core D-H FK by {worst_pos * 1e3:.3f} mm"
    assert worst_eq3 < 1e-3, f"sim palm differs from Shi eq. 3 by {worst_eq3 * 1e3:.3f} mm"
    assert worst_rot < 1e-4, f"tool_link axes differ from D-H frame 4 by {worst_rot:.2e}"


def test_waist_zero_points_along_base_x_and_plus_90_left(world: World) -> None:
    q = np.array([0.3, 0.0, 1.2, -1.5, 0.3])
    world.reset_joint_positions(q)
    p = (invert(world.link_transform("arm_base_link")) @ world.link_transform("tool_link"))[:3, 3]
    assert p[0] > 0.2 and abs(p[1]) < 1e-6
    q[1] = math.pi / 2
    world.reset_joint_positions(q)
    p = (invert(world.link_transform("arm_base_link")) @ world.link_transform("tool_link"))[:3, 3]
    assert p[1] > 0.2 and abs(p[0]) < 1e-6


def test_velocity_command_is_clamped_and_nan_rejected(world: World) -> None:
    world.reset_joint_positions([0.5, 0.0, 1.5, -1.5, 0.0])
    limits = world.joint_speed_limits
    applied = world.command_joint_velocities([0.0, 10.0, 0.0, 0.0, 0.0])
    assert applied[1] == pytest.approx(limits[1])
    world.step(48)  # 0.2 s: past the acceleration ramp
    q0 = world.joint_positions()
    world.step(48)
    dq = world.joint_positions() - q0
    assert dq[1] == pytest.approx(limits[1] * 0.2, rel=0.05), "waist must move at its speed limit"
    assert np.all(np.abs(dq[[0, 2, 3, 4]]) < 2e-3)
    with pytest.raises(WorldCommandError, match="non-finite"):
        world.command_joint_velocities([0.0, math.nan, 0.0, 0.0, 0.0])
    with pytest.raises(WorldCommandError, match="5 values"):
        world.command_joint_velocities([0.0, 0.1])
    # The rejected commands left the previous one in force.
    q1 = world.joint_positions()
    world.step(24)
    assert world.joint_positions()[1] - q1[1] == pytest.approx(limits[1] * 0.1, rel=0.1)
    q_hold = world.joint_positions()
    world.hold_arm()
    world.step(48)
    q2 = world.joint_positions()
    # Braking from the speed limit takes ARM_ACCEL_TIME_S: about vmax * T / 2 of travel.
    assert abs(q2[1] - q_hold[1]) < limits[1] * ARM_ACCEL_TIME_S * 0.5 + 0.03
    world.step(48)
    assert np.abs(world.joint_positions() - q2).max() < 2e-3


def test_joint_range_stops_a_velocity_command(world: World) -> None:
    world.reset_joint_positions([0.5, 0.0, 2.2, -1.5, 0.0])
    world.command_joint_velocities([0.0, 0.0, 1.0, 0.0, 0.0])
    world.step(120)
    assert world.joint_positions()[2] <= world.joint_upper[2] + 1e-3
    assert world.joint_positions()[2] > world.joint_upper[2] - 5e-3


def test_position_command_respects_speed_limits_and_arrives(world: World) -> None:
    start = np.array([0.2, -1.0, 1.4, -1.6, 0.0])
    goal = np.array([0.5, 0.5, 1.8, -1.2, 0.4])
    world.reset_joint_positions(start)
    world.command_joint_positions(goal)
    prev = world.joint_positions()
    peak = np.zeros(5)
    for _ in range(240 * 2):
        world.step()
        q = world.joint_positions()
        peak = np.maximum(peak, np.abs(q - prev) / world.time_step)
        prev = q
    assert np.all(peak <= world.joint_speed_limits * 1.1), f"peak joint speeds {peak}"
    assert np.abs(world.joint_positions() - goal).max() < 2e-3
