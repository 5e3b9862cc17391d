"""The planner's parameters are defined once (on the core dataclasses), config/chassis_planner.yaml holds only
values that differ from them, and the robot geometry comes from one load of robot.yaml."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import yaml
from picker_core.kinematics import ArmGeometry
from picker_core.params import ParameterError, default_of, meta_of, validate
from picker_core.planning.chassis import DriveConfig, DriveLimits
from picker_core.planning.config import HarvestConfig, HarvestParams
from picker_core.planning.cruise import CruiseParams
from picker_core.planning.errors import PlanningConfigError
from picker_core.planning.fruit_map import FusionConfig
from picker_core.planning.robot_model import ArmModel, PlannerRobot, drive_config, harvest_config
from picker_core.resources import config_dir, config_file
from picker_core.robot_config import load_robot_config
from picker_planning.node_params import NodeParams

CLASSES = (CruiseParams, HarvestParams, FusionConfig, DriveLimits, NodeParams)


def _owner() -> dict[str, type]:
    owner: dict[str, type] = {}
    for cls in CLASSES:
        for f in dataclasses.fields(cls):
            assert f.name not in owner, f"{f.name} is defined by {owner[f.name].__name__} and {cls.__name__}"
            owner[f.name] = cls
    return owner


def test_every_parameter_is_defined_once_with_a_description() -> None:
    owner = _owner()
    assert len(owner) == 66
    for cls in CLASSES:
        for f in dataclasses.fields(cls):
            desc = meta_of(f)["description"]
            assert f.metadata and desc and desc != f.name, f"{cls.__name__}.{f.name} has no description"


def test_the_yaml_holds_valid_values_that_differ_from_the_defaults() -> None:
    doc = yaml.safe_load(config_file("chassis_planner.yaml").read_text())
    values = doc["/**"]["ros__parameters"]
    owner = _owner()
    unknown = sorted(set(values) - set(owner))
    assert not unknown, f"not parameters of chassis_planner: {unknown}"
    for cls in CLASSES:
        mine = {k: v for k, v in values.items() if owner[k] is cls}
        cfg = validate(cls, mine)  # ParameterError naming the parameter otherwise
        for name in mine:
            f = next(f for f in dataclasses.fields(cls) if f.name == name)
            assert getattr(cfg, name) != default_of(f), f"{name}: the yaml repeats the default"
    with pytest.raises(ParameterError, match="lift_settle_s"):
        validate(HarvestParams, {"lift_settle_s": 9.0})


def test_harvest_config_derives_sources_ranges_and_the_fixed_ray() -> None:
    assert HarvestConfig().sources == ("stereo",)
    assert HarvestConfig(global_source="both").sources == ("stereo", "fixed")
    assert HarvestConfig(stereo_max_observation_range_m=0.0, max_observation_range_m=2.2).stereo_range_m == 2.2
    assert HarvestConfig(stereo_max_observation_range_m=3.0).stereo_range_m == 3.0
    mount = (0.3, 0.0, 0.95)
    assert HarvestConfig(global_source="both", fixed_camera_xyz=mount).ray_origins_in_base_link == (("fixed", mount),)
    assert HarvestConfig(global_source="stereo", fixed_camera_xyz=mount).ray_origins_in_base_link == ()
    assert HarvestConfig(global_source="fixed", fixed_camera_xyz=mount,
                         fixed_ray_fusion=False).ray_origins_in_base_link == ()
    with pytest.raises(PlanningConfigError, match="fixed_camera_xyz"):
        HarvestConfig(fixed_camera_xyz=(0.3, float("nan"), 0.95))
    with pytest.raises(PlanningConfigError, match="aisle_x_range"):
        CruiseParams(aisle_x_range=(1.0,)).legs()
    legs = CruiseParams(aisle_centres_y=(0.0, 0.8), aisle_x_range=(-1.1, 7.1)).legs()
    assert [leg.aisle for leg in legs] == [0, None, 1]
    assert legs[2].line.start == pytest.approx((7.1, 0.8))  # serpentine: the second aisle is driven back


def test_one_robot_load_gives_the_arms_geometry_the_mount_and_the_limits() -> None:
    cfg_dir = config_dir()
    robot = PlannerRobot.load(str(cfg_dir))
    assert robot.arm == ArmGeometry.from_yaml(cfg_dir / "robot.yaml")  # the arm's own route, the same numbers
    raw = load_robot_config(cfg_dir)
    assert robot.fixed_camera_xyz == raw.fixed_camera.xyz_in_base_link and robot.chassis == raw.chassis
    hc = harvest_config(HarvestParams(global_source="both"), robot)
    assert hc.lift_range == raw.lift.range and hc.joint_max_speed == raw.arm.max_joint_speed
    assert hc.arm_base_in_base_link[2] == pytest.approx(raw.lift.origin_xyz[2] + raw.arm.base_offset_xyz[2])
    assert hc.ray_origins_in_base_link == (("fixed", raw.fixed_camera.xyz_in_base_link),)
    dc = drive_config(DriveLimits(max_speed=0.6), 0.01, robot.chassis)
    assert isinstance(dc, DriveConfig) and dc.max_speed == 0.6 and dc.position_tolerance == pytest.approx(0.004)
    with pytest.raises(ParameterError, match="parameter 'max_speed'"):
        drive_config(DriveLimits(max_speed=raw.chassis.max_linear_speed + 0.1), 0.01, robot.chassis)
    with pytest.raises(ParameterError, match="parameter 'robot_config_dir'"):
        PlannerRobot.load("/nonexistent")
    arm = ArmModel(robot.arm)
    near = np.array([0.0, -0.40, hc.arm_base_in_base_link[2] + 0.30])
    assert arm.reach_check(near) is None and arm.pre_pose(near) is not None and arm.joint_map(near) is not None
    far = np.array([0.0, -2.0, 0.8])
    assert arm.reach_check(far) and arm.pre_pose(far) is None and arm.joint_map(far) is None
