"""Leaves in front of fruit are visual only, but the gripper sweeps them aside: a leaf inside the finger
envelope is moved off the approach axis, stays moved, and save/restore brings it back."""

from __future__ import annotations

import numpy as np
import pytest
from picker_core.kinematics import ArmGeometry
from picker_core.servo.pick import PickParams, plan_for_target
from picker_world.world import LEAF_PUSH_PERIOD_STEPS, World


@pytest.fixture(scope="module")
def world():  # noqa: ANN201
    w = World("greenhouse_tomato", seed=0, renderer="tiny")
    yield w
    w.close()


def leaf_xyz(w: World, i: int) -> np.ndarray:
    """Where leaf i of the scenery is now (map, m)."""
    return np.asarray(w.engine.p.getBasePositionAndOrientation(w.scenery.leaves[i].body)[0])


def _approach_fruit_with_leaf(w: World) -> tuple[str, np.ndarray]:
    geom = ArmGeometry.from_yaml(w.config_dir / "robot.yaml")
    leaves = [np.asarray(leaf.home_xyz) for leaf in w.scenery.leaves]
    for f in w.fruits():
        near = [c for c in leaves if np.linalg.norm(c - np.asarray(f.position)) < 0.08]
        if not near:
            continue
        w.teleport_base(f.position[0], 0.0, 0.0)
        try:
            plan = plan_for_target(geom, np.array([0.0, f.position[1], f.position[2]]), f.diameter_m, PickParams())
        except Exception:  # noqa: BLE001 - out of reach: try the next fruit
            continue
        return f.id, np.asarray(plan.solutions[0].q)
    raise AssertionError("no reachable fruit with a leaf in front in this scenario")


def test_gripper_sweeps_the_leaf_in_front_of_the_fruit_aside(world: World) -> None:
    leaves = world.scenery.leaves
    assert leaves, "greenhouse_tomato has leaves in front of some fruit"
    token = world.save_state()
    _fid, q_pre = _approach_fruit_with_leaf(world)
    before = [leaf_xyz(world, i) for i in range(len(leaves))]
    world.reset_joint_positions(q_pre)
    world.step(LEAF_PUSH_PERIOD_STEPS)
    after = [leaf_xyz(world, i) for i in range(len(leaves))]
    moved = [i for i, (a, b) in enumerate(zip(before, after)) if np.linalg.norm(a - b) > 0.05]
    assert moved, "the leaf inside the finger envelope was not swept aside"
    assert all(leaves[i].pushed for i in moved)
    # It stays aside, and save/restore puts it back in front of the fruit.
    world.step(LEAF_PUSH_PERIOD_STEPS)
    assert np.allclose(leaf_xyz(world, moved[0]), after[moved[0]])
    world.restore_state(token)
    assert np.allclose(leaf_xyz(world, moved[0]), before[moved[0]]) and not leaves[moved[0]].pushed
