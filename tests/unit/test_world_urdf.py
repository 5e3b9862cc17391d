"""The generated robot URDF loads in PyBullet for any valid geometry (regression: single-line files of
some lengths were rejected by PyBullet's XML parser)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pybullet
from picker_world.robot_config import load_robot_config
from picker_world.urdf import robot_urdf


def test_urdf_loads_for_a_sweep_of_fixed_camera_positions(tmp_path: Path) -> None:
    cfg = load_robot_config()
    client = pybullet.connect(pybullet.DIRECT)
    try:
        failed = []
        for i in range(60):
            y = round(-0.2 + 0.004 * i, 4)
            cam = dataclasses.replace(cfg.fixed_camera, xyz_in_base_link=(0.3, y, 0.95))
            path = tmp_path / f"robot_{i}.urdf"  # distinct names: PyBullet caches parsed files by name
            path.write_text(robot_urdf(dataclasses.replace(cfg, fixed_camera=cam)))
            try:
                pybullet.loadURDF(str(path), physicsClientId=client)
            except pybullet.error:
                failed.append(y)
        assert failed == []
    finally:
        pybullet.disconnect(client)
