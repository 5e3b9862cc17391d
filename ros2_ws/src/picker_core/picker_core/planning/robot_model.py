"""The planner's robot, from one load of robot.yaml: arm geometry, the fixed camera's mount, chassis limits,
and the planner's configuration assembled from its parameters and that robot.

robot.yaml is read once (picker_core.robot_config.load_robot_config, located through picker_core.resources
unless a directory is given); the arm geometry, the camera mount and the chassis limits all come from that
one parse. The arm model answers the manager's kinematic questions with the arm's own planner
(picker_core.servo.pick.plan_for_target with its default standoffs: the pre-position arm_servo moves to),
so a goal the planner sends passes the same test the arm applies.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from picker_core.kinematics import ArmGeometry, KinematicsError, plan_pick
from picker_core.params import ParameterError
from picker_core.planning.chassis import DriveConfig, DriveLimits
from picker_core.planning.config import HarvestConfig, HarvestParams
from picker_core.planning.errors import PlanningError
from picker_core.planning.stop_rule import PickBox
from picker_core.robot_config import ChassisConfig, RobotConfig, RobotConfigError, load_robot_config
from picker_core.servo.pick import PickParams, plan_for_target

# The drive arrives within this fraction of stop_tolerance_m along the path: a robot that has arrived is well
# inside the tolerance the stop decisions test (stops.StopPlanner.decide), with room for the odom error.
ARRIVAL_FRACTION = 0.4


@dataclass(frozen=True)
class PlannerRobot:
    arm: ArmGeometry
    fixed_camera_xyz: tuple[float, float, float]  # in base_link (m)
    chassis: ChassisConfig

    @classmethod
    def from_config(cls, robot: RobotConfig) -> PlannerRobot:
        try:
            arm = ArmGeometry.from_robot_config(dataclasses.asdict(robot))
        except KinematicsError as exc:
            raise RobotConfigError("robot.arm", str(exc)) from exc
        return cls(arm, robot.fixed_camera.xyz_in_base_link, robot.chassis)

    @classmethod
    def load(cls, config_dir: str | Path = "") -> PlannerRobot:
        """From `<config_dir>/robot.yaml` (empty: the installed config); ParameterError naming robot_config_dir."""
        try:
            return cls.from_config(load_robot_config(config_dir or None))
        except RobotConfigError as exc:
            raise ParameterError(f"parameter 'robot_config_dir': {exc}") from exc

    @property
    def arm_base_in_base_link(self) -> tuple[float, float, float]:
        """The arm base (waist axis, D-H frame {0}) at lift 0 in base_link (m)."""
        g = self.arm
        return (g.lift_origin_xyz[0] + g.arm_base_offset_xyz[0], g.lift_origin_xyz[1] + g.arm_base_offset_xyz[1],
                g.arm_base_z(0.0))


class ArmModel:
    """The manager's kinematic hooks for one arm (targets in base_link, m)."""

    def __init__(self, geometry: ArmGeometry) -> None:
        self.geometry = geometry

    def joint_map(self, p_base: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The contact configuration at lift 0 for the tour order, None if unreachable."""
        try:
            return np.asarray(plan_pick(self.geometry, p_base, (0.0,)).solutions[0].q, dtype=float)
        except KinematicsError:
            return None

    def pre_pose(self, p_base: NDArray[np.float64]) -> NDArray[np.float64] | None:
        """The pre-position arm_servo will move to for this target, None if unreachable."""
        try:
            return np.asarray(plan_for_target(self.geometry, p_base, math.nan, PickParams()).solutions[0].q,
                              dtype=float)
        except KinematicsError:
            return None

    def reach_check(self, p_base: NDArray[np.float64]) -> str | None:
        """Why the arm cannot pick this target (its pre-positions and the contact pose at one lift), or None."""
        try:
            plan_for_target(self.geometry, p_base, math.nan, PickParams())
        except KinematicsError as exc:
            return str(exc)
        return None

    def hooks(self) -> dict[str, Any]:
        """HarvestManager's keyword arguments joint_map, reach_check and arm_pre_pose."""
        return {"joint_map": self.joint_map, "reach_check": self.reach_check, "arm_pre_pose": self.pre_pose}


def _fields(params: Any) -> Mapping[str, Any]:
    return {f.name: getattr(params, f.name) for f in dataclasses.fields(params)}


def harvest_config(params: HarvestParams, robot: PlannerRobot) -> HarvestConfig:
    """The manager's configuration: `params` with the pick box, lift range, arm base, joint speeds and the
    fixed camera's mount of `robot`."""
    arm = robot.arm
    return HarvestConfig(**_fields(params), box=PickBox(), lift_range=(arm.lower[0], arm.upper[0]),
                         arm_base_in_base_link=robot.arm_base_in_base_link, joint_max_speed=arm.max_speed,
                         fixed_camera_xyz=robot.fixed_camera_xyz)


def drive_config(limits: DriveLimits, stop_tolerance_m: float, chassis: ChassisConfig) -> DriveConfig:
    """The drive's configuration; ParameterError when a limit exceeds the robot's (robot.yaml chassis)."""
    for name, mine, robot in (("max_speed", limits.max_speed, chassis.max_linear_speed),
                              ("max_accel", limits.max_accel, chassis.max_linear_accel),
                              ("max_yaw_rate", limits.max_yaw_rate, chassis.max_angular_speed)):
        if mine > robot:
            raise ParameterError(f"parameter '{name}': {mine} exceeds the robot's limit {robot} (robot.yaml)")
    try:
        return DriveConfig(**_fields(limits), position_tolerance=ARRIVAL_FRACTION * stop_tolerance_m)
    except PlanningError as exc:
        raise ParameterError(f"planner configuration: {exc}") from exc
