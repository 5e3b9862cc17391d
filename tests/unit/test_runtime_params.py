"""Run-time parameters in the cores: which fields are dynamic, that a change is checked like a start-up value
(cross-field rules included, the parameter named), and that the swapped-in config reaches every part that
reads it."""

from __future__ import annotations

import dataclasses

import pytest
from picker_core.gripper_fsm import GripperFsmConfig
from picker_core.params import ParameterError, dynamic_names, replace_checked
from picker_core.planning.config import HarvestConfig, HarvestParams
from picker_core.planning.cruise import aisles_from_layout, cruise_legs
from picker_core.planning.fruit_map import FusionConfig
from picker_core.planning.harvest import HarvestManager
from picker_core.segmentation.params import DetectParams, HueBandLists, SplitParams
from picker_core.servo.arm_config import ArmConfig, ArmNodeParams
from picker_core.servo.laws import LawParams
from picker_core.servo.pick import PickTuning
from picker_core.servo.pick_fsm import SequencerTuning


def test_dynamic_fields_are_thresholds_gains_and_rates_not_geometry() -> None:
    assert dynamic_names(LawParams) == ("gains",)
    assert "control_rate_hz" in dynamic_names(SequencerTuning)
    assert "stow_after_pick" not in dynamic_names(SequencerTuning)
    assert dynamic_names(PickTuning) == () and dynamic_names(ArmNodeParams) == ()
    assert set(dynamic_names(GripperFsmConfig)) == {f.name for f in dataclasses.fields(GripperFsmConfig)}
    assert set(dynamic_names(DetectParams)) == {"min_area_px", "max_blobs"}
    assert dynamic_names(SplitParams) == ()
    assert set(dynamic_names(HueBandLists)) == {"band_sat_min", "band_val_min"}
    planner = set(dynamic_names(HarvestParams))
    assert {"survey_timeout_s", "pick_timeout_s", "max_observation_range_m"} <= planner
    assert not planner & {"survey_lifts", "global_source", "pick_order", "stop_tolerance_m", "window_margin_m"}
    assert set(dynamic_names(FusionConfig)) == {"min_confidence", "min_observations", "max_attempts"}


def test_a_change_is_checked_like_a_start_up_value() -> None:
    cfg = GripperFsmConfig()
    assert replace_checked(cfg, {"debounce_count": 5}).debounce_count == 5
    with pytest.raises(ParameterError, match="parameter 'stall_time_s'.*close_timeout_s"):
        replace_checked(cfg, {"stall_time_s": 2.0})  # the cross-field rule of __post_init__
    with pytest.raises(ParameterError, match="parameter 'x.debounce_count'.*outside"):
        replace_checked(cfg, {"debounce_count": 0}, prefix="x.")
    with pytest.raises(ParameterError, match="parameter 'gains'.*bogus"):
        replace_checked(LawParams(), {"gains": "bogus=1"})
    with pytest.raises(ParameterError, match="parameter 'band_sat_min'"):
        replace_checked(HueBandLists(), {"band_sat_min": (50,)})
    with pytest.raises(ParameterError, match="read-only"):
        replace_checked(SequencerTuning(), {"stow_after_pick": False})


def test_arm_group_swap_reaches_the_next_pick_config() -> None:
    arm = ArmConfig()
    law = replace_checked(arm.law, {"gains": "lam_z=2.5"})
    seq = replace_checked(arm.sequencer, {"grasp_timeout_s": 5.0, "control_rate_hz": 60.0})
    new = arm.with_group(law).with_group(seq)
    assert new.law.gain_set().lam_z == 2.5 and arm.law.gain_set().lam_z == 1.0
    params = new.sequencer_params(stereo=True)
    assert params.grasp_timeout_s == 5.0 and params.control_period_s == pytest.approx(1 / 60)
    assert new.pick == arm.pick and new.node == arm.node
    with pytest.raises(TypeError):
        arm.with_group(HueBandLists())


def test_harvest_manager_retune_reaches_every_part() -> None:
    mgr = HarvestManager(cruise_legs(aisles_from_layout([0.0], -1.2, 3.6)), HarvestConfig())
    cfg = dataclasses.replace(mgr.config, survey_timeout_s=9.0, pick_timeout_s=30.0, arm_idle_timeout_s=2.0)
    fusion = replace_checked(mgr.fruit_map.config, {"min_confidence": 0.5})
    mgr.retune(config=cfg, fusion=fusion)
    for part in (mgr, mgr.arm, mgr.survey, mgr.stop_planner, mgr.picks):
        assert part.config is cfg
    assert mgr.fruit_map.config.min_confidence == 0.5
