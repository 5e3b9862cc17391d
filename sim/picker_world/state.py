"""Save and restore everything in a world that evolves: an own snapshot, not PyBullet's saveState.

PyBullet's saveState cannot restore after bodies were added or removed (placed fruit, frozen fruit
swapped for coarse bodies, fruit unloaded into a crate), so the snapshot records bodies' poses and
velocities, every joint, each fruit's life-cycle fields, the chassis, arm and gripper commands, pending
events, the leaves and the crate count, and a restore rebuilds bodies and constraints from it. Contact
warm-starting is not part of it: a run continued from a restored state matches the first one exactly
only where nothing touches (tests/unit/test_world_scale.py, tests/unit/test_world_fruit.py).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

from picker_world.fruit import Fruits, WorldEvent
from picker_world.fruit_bin import FruitBin
from picker_world.gripper import Gripper
from picker_world.robot import Arm, ArmState, Chassis, ChassisState, RobotBody
from picker_world.scenery import Scenery
from picker_world.view_placement import ViewPlacer

# The FruitRecord fields a snapshot copies (bodies and constraint ids are rebuilt, not copied).
SAVED_FIELDS = (
    "state",
    "on_plant",
    "stem_pivot",
    "grasp_tool_T_fruit",
    "grasp_world_R_fruit",
    "bin_base_T_fruit",
    "free_since_s",
    "slow_since_s",
    "rest_anchor",
    "inside_since_s",
    "frozen",
    "unloaded_pose",
    "stem_force_n",
    "slipped",
)


@dataclass(frozen=True)
class WorldState:
    """An opaque World.save_state() snapshot."""

    steps: int
    time_s: float
    chassis: ChassisState
    arm: ArmState
    closure_cmd: float
    fruits: dict[str, dict[str, Any]]
    events: tuple[WorldEvent, ...]
    joints: tuple[tuple[float, float], ...]
    occluder: tuple[Any, Any] | None
    leaves: tuple[tuple[bool, tuple[float, ...]], ...]  # (pushed, position) per pushable leaf
    crates_filled: int


class StateKeeper:
    """Takes and applies WorldState snapshots of the world's parts."""

    def __init__(
        self,
        body: RobotBody,
        chassis: Chassis,
        arm: Arm,
        gripper: Gripper,
        fruits: Fruits,
        fruit_bin: FruitBin,
        scenery: Scenery,
        placer: ViewPlacer,
    ) -> None:
        self.body, self.chassis, self.arm, self.gripper = body, chassis, arm, gripper
        self.fruits, self.bin, self.scenery, self.placer = fruits, fruit_bin, scenery, placer

    def save(self) -> WorldState:
        fruits = {}
        for fid, fr in self.fruits.records.items():
            pose = self.fruits.pose(fr)
            velocity = self.fruits.velocity(fr)
            rec = {k: copy.deepcopy(getattr(fr, k)) for k in SAVED_FIELDS}
            rec.update(spec=fr.spec, pose=pose, velocity=velocity)
            fruits[fid] = rec
        joints = self.body.all_joint_states()
        engine = self.fruits.engine
        return WorldState(
            engine.steps,
            engine.time_s,
            copy.deepcopy(self.chassis.state),
            copy.deepcopy(self.arm.state),
            self.gripper.closure_cmd,
            fruits,
            tuple(self.fruits.events),
            joints,
            self.placer.occluder_pose(),
            self.scenery.leaf_states(),
            self.bin.crates_filled,
        )

    def restore(self, token: WorldState) -> None:
        """Back to a saved state. Fruit added since are removed; fruit removed since come back."""
        fruits = self.fruits
        p = fruits.engine.p
        for fid in [f for f in fruits.records if f not in token.fruits]:
            fruits.remove(fid)
        for fr in fruits.records.values():
            fruits.drop_constraints(fr)
        for fid, saved in token.fruits.items():
            current = fruits.records.get(fid)
            if current is not None and current.spec != saved["spec"]:
                fruits.remove(fid)
                current = None
            fr = current if current is not None else fruits.add(saved["spec"])
            fruits.drop_constraints(fr)
            if fr.unloaded_pose is not None:  # back out of the crate
                fr.body, fr.unloaded_pose, fr.coarse = fruits.make_body(fr.spec), None, False
            for k in SAVED_FIELDS:
                setattr(fr, k, copy.deepcopy(saved[k]))
            if fr.unloaded_pose is not None:
                p.removeBody(fr.body)
                fr.body = -1
                continue
            fruits.set_detail(fr, coarse=fr.frozen)
            p.resetBasePositionAndOrientation(fr.body, *saved["pose"])
            p.resetBaseVelocity(fr.body, *saved["velocity"])
            if fr.on_plant and not fr.frozen:
                fruits.attach_stem(fr)
            if fr.grasp_tool_T_fruit is not None:
                fr.grasp_cid = self.body.fix(
                    self.body.tool, fr.body, fr.grasp_tool_T_fruit, fruits.grasp_force()
                )
            if fr.bin_base_T_fruit is not None:
                self.bin.hold(fr)
        self.body.reset_all_joints(token.joints)
        fruits.engine.steps = token.steps
        self.chassis.state = copy.deepcopy(token.chassis)
        self.arm.state = copy.deepcopy(token.arm)
        self.gripper.closure_cmd = token.closure_cmd
        fruits.events = list(token.events)
        fruits.slipped_ids = {fid for fid, f in fruits.records.items() if f.slipped}
        self.bin.crates_filled = token.crates_filled
        self.placer.restore_occluder(token.occluder)
        self.scenery.restore_leaves(token.leaves)
        s = self.chassis.state
        self.body.set_base_pose(s.x, s.y, s.yaw)
