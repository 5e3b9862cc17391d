"""The rig calibration (picker_eval.calibration, calibrate_rig): robot.yaml's calibration keys, the world's
belief from an overlay, and the procedure recovering a perturbed rig from target pixels (real PyBullet
renders; the true rig is read only to score the result)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from picker_core.resources import config_dir
from picker_core.robot_config import load_robot_config
from picker_core.transforms import BODY_R_OPTICAL, rpy_to_matrix
from picker_eval.calibrate_rig import calibrate, main, run_realism
from picker_eval.calibration import procedure
from picker_world.cameras import camera_models, camera_mount
from picker_world.errors import WorldConfigError
from picker_world.world import World

SEED = 41  # a field rig whose mounts are several mm and mrad off the design


def _overlay(tmp: Path, edit: dict) -> Path:
    design = yaml.safe_load((config_dir() / "robot.yaml").read_text())
    for section, keys in edit.items():
        design[section].update(keys)
    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / "robot.yaml").write_text(yaml.safe_dump(design))
    return tmp


def test_the_design_leaves_the_calibration_keys_at_their_defaults() -> None:
    cfg = load_robot_config()
    assert math.isnan(cfg.stereo.cx) and cfg.stereo.rpy_from_arm_base == (0.0, 0.0, 0.0)
    m = camera_models(cfg)
    assert (m["stereo_left"].cx, m["stereo_left"].cy) == (639.5, 359.5)
    assert (m["fixed_camera"].cx, m["fixed_camera"].cy) == (319.5, 239.5)
    _p, left = camera_mount(cfg, "stereo_left")
    assert left[:3, 3] == pytest.approx([0.20, 0.0312, 0.0]) and np.allclose(left[:3, :3], BODY_R_OPTICAL)


def test_a_rotated_rig_keeps_the_baseline_along_the_left_optical_x(tmp_path: Path) -> None:
    rpy = (0.01, -0.02, 0.03)
    cfg = load_robot_config(_overlay(tmp_path, {"stereo": {"rpy_from_arm_base": list(rpy), "cx": 641.0}}))
    _p, left = camera_mount(cfg, "stereo_left")
    _p, right = camera_mount(cfg, "stereo_right")
    left_T_right = np.linalg.inv(left) @ right
    assert left_T_right[:3, 3] == pytest.approx([0.0624, 0.0, 0.0], abs=1e-12)
    assert np.allclose(left[:3, :3], rpy_to_matrix(*rpy) @ BODY_R_OPTICAL)
    assert 0.5 * (left[:3, 3] + right[:3, 3]) == pytest.approx([0.20, 0.0, 0.0])
    assert camera_models(cfg)["stereo_right"].cx == 641.0


def test_the_world_publishes_the_overlay_and_renders_the_rig_as_built(tmp_path: Path) -> None:
    over = _overlay(tmp_path / "cal", {"fixed_camera": {"cx": 321.0, "xyz_in_base_link": [0.31, -0.18, 0.95]}})
    spec = {"realism": {"profile": "ideal", "calibration": {"mount_rotation_sd_rad": 0.004}}}
    plain = World("depth_sweep", 3, overrides=spec)
    cal = World("depth_sweep", 3, overrides=spec, calibration_dir=over)
    try:
        assert cal.camera("fixed_camera").cx == 321.0 and plain.camera("fixed_camera").cx == 319.5
        assert cal.mount("fixed_camera")[1][0, 3] == pytest.approx(0.31)
        for name in ("stereo_left", "fixed_camera"):  # the rig as built does not follow the belief
            assert cal.true_camera(name) == plain.true_camera(name)
            assert np.array_equal(cal.frames.true_mount(name)[1], plain.frames.true_mount(name)[1])
        static = {c: t for _p, c, t in cal.frame_tree_transforms(True)}
        assert static["fixed_camera_optical_frame"][0, 3] == pytest.approx(0.31)
    finally:
        plain.close()
        cal.close()
    bad = _overlay(tmp_path / "bad", {"arm": {"a2": 0.33}})
    with pytest.raises(WorldConfigError, match="cameras only"):
        World("depth_sweep", 3, calibration_dir=bad)


def test_the_calibration_scene_has_the_run_rig() -> None:
    """Same seed and dials: the depth_sweep calibration world draws the greenhouse run's rig."""
    real = run_realism("greenhouse_tomato", SEED, "field", None, config_dir())
    run = World("greenhouse_tomato", SEED, overrides={"realism": "field", "params": {"aisle_length": 1.0}})
    cal = World("depth_sweep", SEED, overrides={"realism": procedure.calibration_realism(real)})
    try:
        assert cal.realism.calibration == run.realism.calibration and cal.realism.camera == run.realism.camera
        for name in ("stereo_left", "stereo_right", "fixed_camera", "hand_camera"):
            assert cal.true_camera(name) == run.true_camera(name)
            assert np.array_equal(cal.frames.true_mount(name)[1], run.frames.true_mount(name)[1])
    finally:
        run.close()
        cal.close()


@pytest.fixture(scope="module")
def field_calibration(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path]:
    out = tmp_path_factory.mktemp("overlay") / "calibration"
    real = run_realism("greenhouse_tomato", SEED, "field", None, config_dir())
    return calibrate(SEED, real, config_dir(), out), out


def test_the_procedure_recovers_the_rig_from_target_pixels(field_calibration: tuple[dict, Path]) -> None:
    report, _out = field_calibration
    ev = report["evaluation"]
    for name in ("stereo_left", "fixed_camera"):
        nominal, calibrated = ev[name]["nominal"], ev[name]["calibrated"]
        assert nominal["rotation_mrad"] > 2.0  # the perturbation is there to be found
        assert calibrated["rotation_mrad"] < 0.5 * nominal["rotation_mrad"]
        assert calibrated["translation_mm"] < 1.5
    for name, figs in report["targets"].items():
        assert figs["targets"] >= 30 and figs["rms_px"] < 0.5 < figs["nominal_rms_px"], name
    rng = report["range_correction"]
    assert rng["kept"] == 1.0 and rng["rms_after_mm"] < rng["rms_before_mm"]


def test_the_overlay_is_a_config_directory_the_nodes_can_load(field_calibration: tuple[dict, Path]) -> None:
    _report, out = field_calibration
    cfg = load_robot_config(out)
    design = load_robot_config()
    assert cfg.arm == design.arm and cfg.stereo != design.stereo and math.isfinite(cfg.stereo.cx)
    assert (out / "scenarios").is_symlink() and (out / "realism" / "field.yaml").is_file()
    assert not (out / "stereo_range_correction.yaml").is_symlink()
    model = yaml.safe_load((out / "stereo_range_correction.yaml").read_text())["model"]
    assert model["a"] != 0.0


def test_if_asked_does_nothing_for_a_profile_without_the_procedure(tmp_path: Path) -> None:
    assert main(["--if-asked", "--scenario", "greenhouse_tomato", "--seed", "1", "--realism", "field",
                 "--out", str(tmp_path / "o")]) == 0
    assert not (tmp_path / "o").exists()
