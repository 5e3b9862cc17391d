"""Shared objects of the servo tests (issue 6): the arm geometry and hand camera of config/robot.yaml."""

from __future__ import annotations

import math
from pathlib import Path

import yaml
from picker_core.camera import PinholeCamera
from picker_core.kinematics import ArmGeometry

ROOT = Path(__file__).resolve().parents[2]
GEOM = ArmGeometry.from_yaml(ROOT / "config" / "robot.yaml")
_HC = yaml.safe_load((ROOT / "config" / "robot.yaml").read_text())["hand_camera"]
HAND = PinholeCamera.from_fov(int(_HC["width"]), int(_HC["height"]), math.radians(float(_HC["hfov_deg"])))
