"""Fruit life cycle. Detach needs grasp + pull (or twist); a released fruit falls; over the bin it
lands in it; the photoelectric beam triggers at 1 cm; save/restore."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.kinematics import ArmGeometry, planar_ik
from picker_world.urdf import bin_interior_bounds
from picker_world.world import ATTACHED, DETACHED, DROPPED, GRASPED, IN_BIN, World

ARM_RIGHT = np.array([0.4, -math.pi / 2, 1.2, -1.5, 0.3])  # palm to the robot's right, tool horizontal


def drop_pose(world: World) -> np.ndarray:
    """Joint vector with the palm above the bin, pointing down (waist at its upper limit)."""
    geom = ArmGeometry.from_yaml(world.config_dir / "robot.yaml")
    sol = planar_ik(geom, 0.22, 0.22, -math.pi / 2)
    assert sol is not None
    return np.array([0.45, world.joint_upper[1] - 1e-3, *sol])


@pytest.fixture
def world():
    w = World("depth_sweep", seed=0, renderer="tiny")
    w.remove_fruit("sweep_0")
    yield w
    w.close()


def fruit_ahead_of_palm(
    world: World, gap_m: float, lateral_m: float = 0.0, d: float = 0.07, fruit_id: str = "f"
) -> str:
    """Place a fruit on the approach axis, its surface gap_m ahead of the palm, offset along the fingers."""
    world.reset_joint_positions(ARM_RIGHT)
    world.step(5)
    t = world.link_transform("tool_link")
    c = t[:3, 3] + t[:3, 0] * (d / 2 + gap_m) + t[:3, 2] * lateral_m
    return world.place_fruit(c, (d, d, d), fruit_id=fruit_id)


def state(world: World, fid: str = "f"):
    return next(f for f in world.fruits() if f.id == fid)


def run(world: World, seconds: float) -> list:
    events = []
    for _ in range(int(seconds / world.time_step)):
        world.step()
        events += world.events()
    return events


def test_photoelectric_triggers_within_one_centimetre(world: World) -> None:
    fruit_ahead_of_palm(world, 0.004)
    assert world.photoelectric_blocked()
    world.move_fruit(
        "f", np.asarray(state(world).position) + world.link_transform("tool_link")[:3, 0] * 0.012
    )
    assert not world.photoelectric_blocked(), "a fruit 1.6 cm ahead must not trigger a 1 cm switch"


def test_grasp_then_pull_detaches_and_holding_still_does_not(world: World) -> None:
    fruit_ahead_of_palm(world, 0.004)
    world.command_gripper(1.0)
    events = run(world, 0.6)
    assert [e.kind for e in events] == ["fruit_grasped"]
    assert state(world).state == GRASPED and state(world).on_plant
    closure = world.gripper_closure()
    assert 0.2 < closure < 0.5, "fingers stall on the fruit surface"
    assert run(world, 1.0) == [], "holding still must not detach"
    assert state(world).on_plant
    pull = ARM_RIGHT.copy()
    pull[0] += 0.10  # lift 10 cm up
    world.command_joint_positions(pull)
    events = run(world, 1.0)
    assert [e.kind for e in events] == ["fruit_detached"]
    assert "pull" in events[0].detail
    s = state(world)
    assert s.state == GRASPED and not s.on_plant
    palm = world.link_transform("tool_link")[:3, 3]
    assert np.linalg.norm(np.asarray(s.position) - palm) < 0.06, "the detached fruit stays in the hand"


def test_pulling_without_a_grasp_never_detaches(world: World) -> None:
    fruit_ahead_of_palm(world, 0.004)
    start = np.asarray(state(world).position)
    pull = ARM_RIGHT.copy()
    pull[0] += 0.10
    world.command_joint_positions(pull)
    world.command_gripper(0.0)
    assert run(world, 1.0) == []
    s = state(world)
    assert s.state == ATTACHED and s.on_plant
    assert np.linalg.norm(np.asarray(s.position) - start) < 0.01


def test_closing_beside_a_fruit_does_not_grasp_it(world: World) -> None:
    # Centre 6 cm off the approach axis along the finger axis: outside the open fingers (gap 10 cm).
    fruit_ahead_of_palm(world, 0.004, lateral_m=0.06)
    world.command_gripper(1.0)
    assert run(world, 0.6) == []
    assert world.gripper_closure() > 0.95
    assert state(world).state == ATTACHED


def test_twist_detaches_a_grasped_fruit(world: World) -> None:
    fruit_ahead_of_palm(world, 0.004)
    world.command_gripper(1.0)
    run(world, 0.6)
    twist = ARM_RIGHT.copy()
    twist[4] = world.joint_lower[4]  # pitch the wrist by about -1.7 rad about the palm
    world.command_joint_positions(twist)
    events = run(world, 1.5)
    kinds = [e.kind for e in events]
    assert "fruit_detached" in kinds


def grasp_and_pull(world: World, fid: str = "f") -> None:
    """Grasp a fruit ahead of the palm and pull it off its stem (the lift rises 0.10 m)."""
    fruit_ahead_of_palm(world, 0.004, fruit_id=fid)
    world.command_gripper(1.0)
    run(world, 0.6)
    pull = ARM_RIGHT.copy()
    pull[0] += 0.10
    world.command_joint_positions(pull)
    run(world, 0.8)


def over_bin(world: World, fid: str = "f") -> None:
    """grasp_and_pull, then carry the fruit over the bin (still held)."""
    grasp_and_pull(world, fid)
    world.command_joint_positions(drop_pose(world))
    run(world, 3.0)


def into_bin(world: World, fid: str = "f") -> list:
    """Grasp a fruit ahead of the palm, pull it off, release it over the bin; the events of the release."""
    over_bin(world, fid)
    world.command_gripper(0.0)
    return run(world, 2.0)


def test_release_over_the_bin_lands_in_it_and_rides_along(world: World) -> None:
    events = into_bin(world)
    assert [e.kind for e in events] == ["fruit_released", "fruit_in_bin"]
    assert state(world).state == IN_BIN
    x0, y0, _ = world.base_pose()
    rel0 = np.asarray(state(world).position) - [x0, y0, 0.0]
    lo, hi = bin_interior_bounds(0.30)
    assert lo[0] <= rel0[0] <= hi[0] and lo[1] <= rel0[1] <= hi[1], "it rests inside the bin"
    world.set_base_twist(0.5, 0.0)
    run(world, 1.0)
    x, y, _ = world.base_pose()
    s = state(world)
    assert s.state == IN_BIN and x - x0 > 0.3
    rel = np.asarray(s.position) - [x, y, 0.0]
    assert rel == pytest.approx(rel0, abs=0.01), "the fruit moves with the chassis"


def test_release_over_the_bin_while_the_chassis_drives_lands_in_it(world: World) -> None:
    """A fruit riding a chassis that drives on (the planner drives while the arm stows, so the last fruit of
    a stop often lands on the move) is in the bin, not dropped."""
    over_bin(world)
    world.set_base_twist(0.6, 0.0)
    run(world, 1.0)  # at cruise speed (0.8 m/s^2) before the release
    x0 = world.base_pose()[0]
    world.command_gripper(0.0)
    events = run(world, 1.5)
    for _ in range(3):  # short legs with brief halts (each shorter than settle_time_s), 6 s in all
        world.set_base_twist(0.0, 0.0)
        events += run(world, 0.2)
        world.set_base_twist(0.6, 0.0)
        events += run(world, 1.3)
    assert [e.kind for e in events] == ["fruit_released", "fruit_in_bin"]
    assert world.base_pose()[0] - x0 > 2.5, "the chassis drove on"
    assert state(world).state == IN_BIN


def test_release_elsewhere_drops_the_fruit(world: World) -> None:
    grasp_and_pull(world)
    world.command_gripper(0.0)
    events = run(world, 0.2)
    assert [e.kind for e in events] == ["fruit_released"]
    assert state(world).state == DETACHED
    events = run(world, 3.0)
    assert [e.kind for e in events] == ["fruit_dropped"]
    s = state(world)
    assert s.state == DROPPED and s.position[2] < 0.06


def test_releasing_a_fruit_still_on_the_plant_leaves_it_attached(world: World) -> None:
    fruit_ahead_of_palm(world, 0.004)
    world.command_gripper(1.0)
    run(world, 0.6)
    world.command_gripper(0.0)
    events = run(world, 0.5)
    assert [e.kind for e in events] == ["fruit_released"]
    assert state(world).state == ATTACHED and state(world).on_plant


def test_save_restore_round_trip(world: World) -> None:
    fruit_ahead_of_palm(world, 0.004)
    token = world.save_state()
    q0, t0, p0 = world.joint_positions(), world.time_s, np.asarray(state(world).position)
    world.command_gripper(1.0)
    run(world, 0.6)
    pull = ARM_RIGHT.copy()
    pull[0] += 0.10
    world.command_joint_positions(pull)
    run(world, 1.0)
    world.place_fruit((0.0, -1.0, 1.0), fruit_id="later")
    assert not state(world).on_plant
    world.restore_state(token)
    assert world.time_s == pytest.approx(t0)
    assert np.abs(world.joint_positions() - q0).max() < 1e-9
    s = state(world)
    assert s.state == ATTACHED and s.on_plant
    assert np.linalg.norm(np.asarray(s.position) - p0) < 1e-9
    assert "later" not in {f.id for f in world.fruits()}
    assert world.gripper_closure() < 1e-6
    # It still works after the restore: the grasp happens again.
    world.command_gripper(1.0)
    assert [e.kind for e in run(world, 0.6)] == ["fruit_grasped"]
