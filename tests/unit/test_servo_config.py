"""The arm_servo parameters: each defined once on a core config, with the node's names and defaults, and
the configuration of one pick built from them."""

from __future__ import annotations

import dataclasses
import math

import pytest
from picker_core.kinematics import ArmGeometry
from picker_core.params import ParameterError, meta_of, validate
from picker_core.resources import config_file
from picker_core.servo.arm_config import ArmConfig, load_arm_robot
from picker_core.servo.features import HandFeatureParams
from picker_core.servo.laws import LawParams, ShiGains
from picker_core.servo.loop import LoopParams
from picker_core.servo.pick import PickParams
from picker_core.servo.pick_fsm import SequencerParams

# The node's parameter interface (scripts/harvest.sh --param arm_servo:NAME=VALUE): names and defaults.
NODE_DEFAULTS = {
    "controller": "mehta_tsmc", "gains": "", "control_rate_hz": 30.0, "robot_config": "",
    "hand_camera_enable_service": "hand_camera/enable", "camera_timeout_s": 0.3, "lost_timeout_s": 1.0,
    "servo_timeout_s": 20.0, "blind_speed": 0.05, "approach_decel_mps2": 1.5, "approach_brake_margin_m": 0.01,
    "approach_latency_s": 0.15,
    "acquire_gate_fixed_px": 220.0, "pre_standoff_m": 0.10,
    "pre_standoff_preferred_m": 0.13, "pre_standoff_stereo_m": 0.13, "pre_standoff_min_m": 0.08,
    "trajectory_speed_fraction": 1.0, "trajectory_accel_fraction": 1.0, "grasp_timeout_s": 3.0,
    "stow_after_pick": True, "detach_store_one_move": True, "store_pose_least_time": True, "bin_x": -0.21,
    "bin_y": 0.0, "base_frame": "base_link",
}


def declared(values: dict | None = None) -> ArmConfig:
    """ArmConfig as the node declares it, with the pure checks of picker_core.params instead of ROS."""
    values = dict(values or {})

    def declare(group: type) -> object:
        names = {f.name for f in dataclasses.fields(group)}
        return validate(group, {k: v for k, v in values.items() if k in names})

    return ArmConfig.declared(declare)


def test_every_parameter_is_defined_once_with_the_node_names_and_defaults() -> None:
    fields = [f for group in ArmConfig.groups() for f in dataclasses.fields(group)]
    names = [f.name for f in fields]
    assert len(names) == len(set(names)), "a name in two groups would be declared twice"
    assert set(names) == set(NODE_DEFAULTS)
    cfg = ArmConfig()
    values = {f.name: getattr(getattr(cfg, g.name), f.name)
              for g in dataclasses.fields(cfg) for f in dataclasses.fields(getattr(cfg, g.name))}
    assert values == NODE_DEFAULTS
    for f in fields:
        assert meta_of(f)["description"] != f.name, f"{f.name} has no description"


def test_the_pick_configs_carry_the_parameters_and_keep_their_fixed_values() -> None:
    cfg = declared({"servo_timeout_s": 12.0, "pre_standoff_preferred_m": 0.12, "pre_standoff_stereo_m": 0.11,
                    "control_rate_hz": 50.0, "stow_after_pick": False, "grasp_timeout_s": 2.0})
    fixed, stereo = cfg.sequencer_params(stereo=False), cfg.sequencer_params(stereo=True)
    assert fixed.pick.pre_standoff_preferred_m == 0.12 and stereo.pick.pre_standoff_preferred_m == 0.11
    for seq in (fixed, stereo):
        assert seq.loop.servo_timeout_s == 12.0 and seq.loop.camera_timeout_s == 0.3
        assert seq.control_period_s == 1.0 / 50.0 and not seq.stow_after_pick and seq.grasp_timeout_s == 2.0
        assert seq.loop.rotation_tol_rad == LoopParams().rotation_tol_rad
        assert seq.pick.bin_slots_xy == PickParams().bin_slots_xy
        assert seq.max_resends == SequencerParams().max_resends
    default = ArmConfig().sequencer_params(stereo=False)
    assert default == SequencerParams()  # the core defaults are the node's defaults


def test_bad_values_name_the_parameter() -> None:
    with pytest.raises(ParameterError, match="'servo_timeout_s'"):
        declared({"servo_timeout_s": 0.1})
    with pytest.raises(ParameterError, match="'controller'"):
        declared({"controller": "pid"})
    with pytest.raises(ParameterError, match="'gains'.*k_nope"):
        declared({"gains": "k_nope=1"})
    with pytest.raises(ParameterError, match="'gains'.*missing '='"):
        LawParams(gains="garbage")


def test_gain_overrides_apply_to_the_chosen_law() -> None:
    law = LawParams(controller="shi_p", gains="k_shoulder=0.5, k_waist=0.9")
    assert law.gain_set() == dataclasses.replace(ShiGains(), k_shoulder=0.5, k_waist=0.9)
    assert law.make(load_arm_robot("").hand_camera).name == "shi_p"


def test_a_fixed_camera_target_is_acquired_with_the_wide_gate() -> None:
    cfg = declared({"acquire_gate_fixed_px": 180.0})
    base = cfg.feature_params()
    assert cfg.track.acquire_params(base, fixed_only=True) == dataclasses.replace(base, gate_px=180.0)
    assert cfg.track.acquire_params(base, fixed_only=False) == base == HandFeatureParams()


def test_robot_geometry_comes_through_the_one_loader(tmp_path) -> None:  # noqa: ANN001
    robot = load_arm_robot("")
    yaml_path = config_file("robot.yaml")
    assert robot.geom == ArmGeometry.from_yaml(yaml_path)  # the same numbers as the raw-mapping route
    assert load_arm_robot(str(yaml_path)).geom == robot.geom == load_arm_robot(str(yaml_path.parent)).geom
    assert (robot.hand_camera.width, robot.hand_camera.height) == (320, 240)
    assert math.isclose(robot.hand_camera.cx, 160.0, abs_tol=0.5)
    with pytest.raises(ParameterError, match="'robot_config'"):
        load_arm_robot(str(tmp_path / "nowhere" / "robot.yaml"))
    other = tmp_path / "arm.yaml"
    other.write_text(yaml_path.read_text())
    with pytest.raises(ParameterError, match="'robot_config'.*robot.yaml or its directory"):
        load_arm_robot(str(other))
