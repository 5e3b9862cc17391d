"""Static scenery of a scenario: props (ground, stems, canopy, rigs) and the leaves the gripper sweeps aside.

Colliding props become primitive bodies; visual-only ones are merged into one mesh per (quantised)
colour, which keeps draw calls, and so render time, low. Plants and leaves are visual only: the arm
passes through foliage. Leaves in front of fruit (prop groups "occluders*") are their own bodies: a real
gripper sweeps them aside, so a leaf whose centre comes inside the finger envelope (ahead of the palm up
to the finger tips plus a margin, within LEAF_PUSH_HALF_WIDTH_M of the approach axis) is moved
LEAF_PUSH_SHIFT_M sideways, away from the axis, and stays there (tests/unit/test_world_leaves.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pybullet
from picker_core.transforms import invert, make_transform, rpy_to_matrix

from picker_world.engine import Engine
from picker_world.errors import WorldConfigError
from picker_world.meshes import (
    Triangles,
    box_triangles,
    cylinder_triangles,
    leaf_triangles,
    sphere_triangles,
    write_obj,
)
from picker_world.robot import RobotBody
from picker_world.scenarios import FruitSpec, PropSpec
from picker_world.urdf import FINGER_LENGTH

COLOUR_LEVELS = 12  # scenery colours are quantised to 1/12 steps to merge meshes
LEAF_KINDS = ("leaf_tomato", "leaf_citrus")  # leaf meshes of the realism scene dials (meshes.leaf_triangles)
LEAF_UNDERSIDE_LIGHTER = 1.35  # a leaf's lower side is paler than its upper side (value x this)
LEAF_PUSH_GROUP_PREFIX = "occluders"
LEAF_PUSH_REACH_M = FINGER_LENGTH + 0.03
LEAF_PUSH_BEHIND_M = 0.02  # a leaf this far behind the palm face still counts as inside the envelope
LEAF_PUSH_HALF_WIDTH_M = 0.10
LEAF_PUSH_SHIFT_M = 0.12
LEAF_PUSH_PERIOD_STEPS = 12  # physics steps between two envelope checks
STEM_RADIUS_M = 0.0025
STEM_RGBA = (0.3, 0.45, 0.2, 1.0)


@dataclass
class Leaf:
    """A pushable leaf: its own visual-only body at `home` until the gripper sweeps it aside."""

    body: int
    home_xyz: tuple[float, float, float]
    home_quat: tuple[float, float, float, float]
    pushed: bool = False


def stem_prop(spec: FruitSpec) -> PropSpec | None:
    """The visual pedicel / string from a fruit's top up to spec.stem_top (None if it has none)."""
    top_z = spec.position[2] + spec.axes_m[2] / 2.0
    if spec.stem_top is None or spec.stem_top[2] <= top_z + 1e-3:
        return None
    length = spec.stem_top[2] - top_z
    x, y = spec.position[0], spec.position[1]
    return PropSpec("cylinder", (x, y, top_z + length / 2), (0, 0, 0), (STEM_RADIUS_M, length, 0), STEM_RGBA)


class Scenery:
    """The static bodies of a scenario and its pushable leaves."""

    def __init__(self, engine: Engine, brightness: float) -> None:
        self.engine, self.brightness = engine, brightness
        self.leaves: list[Leaf] = []
        self.leaves_pushed_total = 0
        self._mesh_count = 0

    def visual(self, prop: PropSpec) -> int:
        p = self.engine.p
        rgba = list(prop.rgba)
        rgba[:3] = [min(1.0, c * self.brightness) for c in rgba[:3]]
        if prop.kind == "box":
            return p.createVisualShape(pybullet.GEOM_BOX, halfExtents=[s / 2 for s in prop.size], rgbaColor=rgba)
        if prop.kind == "cylinder":
            return p.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=prop.size[0], length=prop.size[1], rgbaColor=rgba
            )
        if prop.kind in LEAF_KINDS or prop.kind == "sphere":
            self._mesh_count += 1
            path = self.engine.scratch / f"prop_{self._mesh_count}.obj"
            write_obj(path, self.triangles(prop, np.eye(4)))
            return p.createVisualShape(pybullet.GEOM_MESH, fileName=str(path), rgbaColor=rgba)
        raise WorldConfigError(f"prop.kind={prop.kind}", "unknown prop kind (box | cylinder | sphere | leaf_*)")

    @staticmethod
    def triangles(prop: PropSpec, world_T_prop: np.ndarray) -> list[Triangles]:
        if prop.kind == "box":
            return [box_triangles(prop.size, world_T_prop)]
        if prop.kind == "cylinder":
            return [cylinder_triangles(prop.size[0], prop.size[1], world_T_prop)]
        if prop.kind == "sphere":
            return [sphere_triangles(prop.size[0], world_T_prop)]
        if prop.kind in LEAF_KINDS:
            return list(leaf_triangles(prop.kind, prop.size, world_T_prop))
        raise WorldConfigError(f"prop.kind={prop.kind}", "unknown prop kind (box | cylinder | sphere | leaf_*)")

    def _collision(self, prop: PropSpec) -> int:
        if not prop.collision:
            return -1
        p = self.engine.p
        if prop.kind == "box":
            return p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[s / 2 for s in prop.size])
        return p.createCollisionShape(pybullet.GEOM_CYLINDER, radius=prop.size[0], height=prop.size[1])

    def build(self, props: Sequence[PropSpec]) -> None:
        """Add the props: leaves in front of fruit, colliding bodies, merged visual meshes (in that order)."""
        p = self.engine.p
        buckets: dict[tuple[float, ...], list[Triangles]] = {}
        for pr in props:
            if not pr.collision and pr.group.startswith(LEAF_PUSH_GROUP_PREFIX):
                quat = p.getQuaternionFromEuler(pr.rpy)
                body = p.createMultiBody(0, -1, self.visual(pr), basePosition=pr.position, baseOrientation=quat)
                self.leaves.append(Leaf(body, tuple(pr.position), tuple(quat)))  # type: ignore[arg-type]
                continue
            if pr.collision:
                p.createMultiBody(
                    0,
                    self._collision(pr),
                    self.visual(pr),
                    basePosition=pr.position,
                    baseOrientation=p.getQuaternionFromEuler(pr.rpy),
                )
                continue
            world_T_prop = make_transform(pr.position, rpy_to_matrix(*pr.rpy))
            if pr.kind in LEAF_KINDS:
                upper, lower = leaf_triangles(pr.kind, pr.size, world_T_prop)
                pale = (*(min(1.0, c * LEAF_UNDERSIDE_LIGHTER) for c in pr.rgba[:3]), pr.rgba[3])
                for part, col in ((upper, tuple(pr.rgba)), (lower, pale)):
                    key = tuple(round(c * COLOUR_LEVELS) / COLOUR_LEVELS for c in col)
                    buckets.setdefault(key, []).append(part)
                continue
            key = tuple(round(c * COLOUR_LEVELS) / COLOUR_LEVELS for c in pr.rgba)
            buckets.setdefault(key, []).extend(self.triangles(pr, world_T_prop))
        for key, parts in buckets.items():
            self._mesh_count += 1
            path = self.engine.scratch / f"scenery_{self._mesh_count}.obj"
            write_obj(path, parts)
            rgba = [min(1.0, c * self.brightness) for c in key[:3]] + [key[3]]
            vis = p.createVisualShape(pybullet.GEOM_MESH, fileName=str(path), rgbaColor=rgba)
            p.createMultiBody(0, -1, vis, basePosition=[0, 0, 0])

    def push_due(self, steps: int) -> bool:
        return bool(self.leaves) and steps % LEAF_PUSH_PERIOD_STEPS == 0

    def push_leaves(self, robot: RobotBody) -> None:
        """Sweep aside the leaves inside the finger envelope (see the module docstring)."""
        world_T_tool = robot.tool_T()
        tool_T_world = invert(world_T_tool)
        axis, origin = world_T_tool[:3, 0], world_T_tool[:3, 3]  # approach = tool +x
        for leaf in self.leaves:
            if leaf.pushed:
                continue
            c = np.asarray(leaf.home_xyz)
            rel = tool_T_world[:3, :3] @ c + tool_T_world[:3, 3]
            inside = -LEAF_PUSH_BEHIND_M <= rel[0] <= LEAF_PUSH_REACH_M
            if not (inside and math.hypot(rel[1], rel[2]) <= LEAF_PUSH_HALF_WIDTH_M):
                continue
            off = c - origin - float((c - origin) @ axis) * axis
            n = float(np.linalg.norm(off))
            side = off / n if n > 1e-6 else world_T_tool[:3, 2]
            self.engine.p.resetBasePositionAndOrientation(
                leaf.body, (c + LEAF_PUSH_SHIFT_M * side).tolist(), list(leaf.home_quat)
            )
            leaf.pushed = True
            self.leaves_pushed_total += 1

    def leaf_states(self) -> tuple[tuple[bool, tuple[float, ...]], ...]:
        """(pushed, position) per leaf, for a snapshot."""
        p = self.engine.p
        return tuple((leaf.pushed, tuple(p.getBasePositionAndOrientation(leaf.body)[0])) for leaf in self.leaves)

    def restore_leaves(self, states: Sequence[tuple[bool, tuple[float, ...]]]) -> None:
        for leaf, (pushed, xyz) in zip(self.leaves, states):
            leaf.pushed = pushed
            self.engine.p.resetBasePositionAndOrientation(leaf.body, list(xyz), list(leaf.home_quat))
