"""The gripper: two prismatic fingers driven to a closure command, the grasp rule, the palm's beam switch.

A fruit is grasped only if its centre is between the fingers when they close on it: the fingers do not
collide with fruit (their collision with fruit bodies is filtered out), they stop at the fruit's surface
and, once both stand there, the fruit is fixed to tool_link (fruit.Fruits.grasp). Opening past the
contact releases it. Geometry in tool_link: +x approach axis, +z the closing axis (urdf.py).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
import pybullet
from numpy.typing import NDArray
from picker_core.robot_config import GripperConfig
from picker_core.transforms import invert

from picker_world.errors import WorldCommandError
from picker_world.robot import RobotBody
from picker_world.urdf import FINGER_HEIGHT, FINGER_LENGTH

if TYPE_CHECKING:
    from picker_world.fruit import FruitRecord, Fruits

FINGER_FORCE_N = 100.0
CONTACT_MARGIN_M = 0.001  # a holding finger is driven this far past the fruit's surface (it stalls there)
GRASP_SETTLED_M = 1.5e-3  # both fingers within this of the surface: the fruit is grasped
OPEN_TOLERANCE_M = 1e-4  # a target this far outside the contact opens the hand


class Gripper:
    """Finger drives and closure; the grasp and release decisions of each physics step."""

    def __init__(self, body: RobotBody, cfg: GripperConfig) -> None:
        self.body, self.cfg = body, cfg
        self.closure_cmd = 0.0  # 0 open .. 1 closed
        for j in body.finger_joints:
            body.engine.p.resetJointState(body.id, j, 0.0)

    def finger_positions(self) -> tuple[float, float]:
        st = self.body.engine.p.getJointStates(self.body.id, self.body.finger_joints)
        return (float(st[0][0]), float(st[1][0]))

    def finger_velocities(self) -> tuple[float, float]:
        st = self.body.engine.p.getJointStates(self.body.id, self.body.finger_joints)
        return (float(st[0][1]), float(st[1][1]))

    def closure(self) -> float:
        left, right = self.finger_positions()
        return float(np.clip((left + right) / (2 * self.cfg.finger_travel), 0.0, 1.0))

    def command(self, closure: float) -> float:
        """0 = open .. 1 = closed (clamped). NaN/inf raise WorldCommandError. Returns the clamped value."""
        if not math.isfinite(closure):
            raise WorldCommandError(f"gripper closure must be finite, got {closure}")
        self.closure_cmd = float(np.clip(closure, 0.0, 1.0))
        return self.closure_cmd

    def contact(self, tool_p_fruit: NDArray[np.float64], radius_m: float) -> tuple[float, float]:
        """Finger joint values (left, right) (m) at which each finger touches a fruit centred at tool_p_fruit."""
        gap = self.cfg.open_gap
        return (gap / 2 + tool_p_fruit[2] - radius_m, gap / 2 - tool_p_fruit[2] - radius_m)

    def between_fingers(self, tool_T_world: NDArray[np.float64], fr: FruitRecord) -> tuple[float, float] | None:
        """Finger contact positions (left, right) (m) for a fruit whose centre is between the fingers."""
        pos, _ = self.body.engine.p.getBasePositionAndOrientation(fr.body)
        c = tool_T_world[:3, :3] @ np.asarray(pos) + tool_T_world[:3, 3]
        r = float(np.mean(fr.spec.axes_m)) / 2.0
        if not (0.0 <= c[0] <= FINGER_LENGTH and abs(c[1]) <= FINGER_HEIGHT / 2 + 0.6 * r):
            return None
        q_left, q_right = self.contact(c, r)
        if q_left < 0.0 or q_right < 0.0:
            return None
        return (q_left, q_right)

    def step(self, fruits: Fruits) -> None:
        """Drive the fingers toward the command; stop them at a fruit between them, grasp or release it."""
        target = self.closure_cmd * self.cfg.finger_travel
        targets = [target, target]
        if fruits.slipped_ids and self.closure_cmd == 0.0:
            fruits.clear_slipped()
        held = fruits.held()
        if held is not None:
            assert held.grasp_tool_T_fruit is not None
            contact = self.contact(held.grasp_tool_T_fruit[:3, 3], float(np.mean(held.spec.axes_m)) / 2.0)
            if target + OPEN_TOLERANCE_M < min(contact):  # opening: let go
                fruits.release(held)
            else:
                targets = [min(target, contact[0] + CONTACT_MARGIN_M), min(target, contact[1] + CONTACT_MARGIN_M)]
        elif target > 0.0:
            tool_T_world = invert(self.body.tool_T())
            q_now = self.finger_positions()
            for fr in fruits.graspable():
                between = self.between_fingers(tool_T_world, fr)
                if between is None:
                    continue
                targets = [min(target, between[0]), min(target, between[1])]
                if target >= max(between) and all(abs(q - c) < GRASP_SETTLED_M for q, c in zip(q_now, between)):
                    fruits.grasp(fr)
                break
        for j, t in zip(self.body.finger_joints, targets):
            self.body.engine.p.setJointMotorControl2(
                self.body.id,
                j,
                pybullet.POSITION_CONTROL,
                targetPosition=t,
                force=FINGER_FORCE_N,
                maxVelocity=self.cfg.finger_speed,
            )

    def photoelectric_blocked(self) -> bool:
        """The palm's photoelectric switch: anything within beam_trigger_distance along the approach axis."""
        t = self.body.tool_T()
        axis = t[:3, 0]
        start = t[:3, 3] + 1e-3 * axis
        end = t[:3, 3] + self.cfg.beam_trigger_distance * axis
        hit = self.body.engine.p.rayTest(start.tolist(), end.tolist())[0]
        return bool(hit[0] >= 0 and hit[0] != self.body.id)
