"""The robot's frame tree as the bridge publishes it: poses of links and optical frames in map.

Frames: map and odom (identical: odometry is exact in the simulation), LINK_FRAMES (URDF links) and the
cameras' optical frames (camera mounts, cameras.py). `world_T_x` = pose of frame x in map.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from picker_core.robot_config import RobotConfig
from picker_core.transforms import invert

from picker_world.cameras import CAMERAS, OPTICAL_FRAMES, camera_mount
from picker_world.errors import WorldCommandError
from picker_world.robot import RobotBody

LINK_FRAMES: tuple[str, ...] = (
    "base_link",
    "lift_link",
    "arm_base_link",
    "waist_link",
    "shoulder_link",
    "elbow_link",
    "wrist_link",
    "tool_link",
    "finger_left_link",
    "finger_right_link",
)
# The robot's frame tree (parent, child, static?) as the bridge publishes it on /tf and /tf_static.
FRAME_TREE: tuple[tuple[str, str, bool], ...] = (
    ("odom", "base_link", False),
    ("base_link", "lift_link", False),
    ("lift_link", "arm_base_link", True),
    ("arm_base_link", "waist_link", False),
    ("waist_link", "shoulder_link", False),
    ("shoulder_link", "elbow_link", False),
    ("elbow_link", "wrist_link", False),
    ("wrist_link", "tool_link", True),
    ("tool_link", "finger_left_link", False),
    ("tool_link", "finger_right_link", False),
)


class Frames:
    """Transforms of the robot's frames from its body's current state and its camera mounts.

    `mount` is a camera's mount as robot.yaml describes it (what /tf_static says); `true_mounts` the
    mounts as built (rig.py), which transform() and so the rendered images follow."""

    def __init__(
        self, body: RobotBody, cfg: RobotConfig, true_mounts: dict[str, tuple[str, NDArray[np.float64]]] | None = None
    ) -> None:
        self.body, self.cfg = body, cfg
        self.true_mounts = true_mounts

    def mount(self, camera: str) -> tuple[str, NDArray[np.float64]]:
        return camera_mount(self.cfg, camera)

    def true_mount(self, camera: str) -> tuple[str, NDArray[np.float64]]:
        if self.true_mounts is not None and camera in self.true_mounts:
            return self.true_mounts[camera]
        return self.mount(camera)

    def transform(self, frame: str) -> NDArray[np.float64]:
        """world_T_frame (4x4)."""
        if frame in ("map", "odom"):
            return np.eye(4)
        if frame == "base_link":
            return self.body.base_T()
        if frame in self.body.link_index:
            return self.body.link_T(self.body.link_index[frame])
        for cam, opt in OPTICAL_FRAMES.items():
            if frame == opt:
                parent, parent_T_opt = self.true_mount(cam)
                return self.transform(parent) @ parent_T_opt
        raise WorldCommandError(
            f"unknown frame {frame!r} (known: map, odom, {LINK_FRAMES}, {tuple(OPTICAL_FRAMES.values())})"
        )

    def transforms(self, frames: Sequence[str] = LINK_FRAMES) -> dict[str, NDArray[np.float64]]:
        """Several world_T_frame at once (one batched PyBullet query for the links)."""
        link_index = self.body.link_index
        idx = [link_index[f] for f in frames if f != "base_link" and f in link_index]
        by_idx = dict(zip(idx, self.body.links_T(idx)))
        out: dict[str, NDArray[np.float64]] = {}
        for f in frames:
            t = by_idx.get(link_index.get(f, -2)) if f != "base_link" else None
            out[f] = t if t is not None else self.transform(f)
        return out

    def tree(self, static: bool) -> list[tuple[str, str, NDArray[np.float64]]]:
        """(parent, child, parent_T_child) for FRAME_TREE edges (static ones or moving ones) plus, when
        static, the camera mounts. odom -> base_link is the chassis pose (odometry is exact in the sim)."""
        world_T = self.transforms(LINK_FRAMES)
        world_T["odom"] = np.eye(4)
        out = [(p, c, invert(world_T[p]) @ world_T[c]) for p, c, st in FRAME_TREE if st == static]
        if static:
            out += [(parent, OPTICAL_FRAMES[cam], t) for cam in CAMERAS for parent, t in [self.mount(cam)]]
        return out
