"""Shared objects of the servo tests: the arm geometry and hand camera of robot.yaml, through the nodes'
own loader (picker_core.servo.arm_config.load_arm_robot)."""

from __future__ import annotations

from picker_core.servo.arm_config import load_arm_robot

ROBOT = load_arm_robot("")
GEOM = ROBOT.geom
HAND = ROBOT.hand_camera
