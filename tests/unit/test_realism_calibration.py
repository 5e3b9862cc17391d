"""Calibration dials: the simulator renders with the rig as built (drawn per seed within tolerances),
while camera_info and /tf_static keep robot.yaml's nominal rig."""

from __future__ import annotations

import numpy as np
import pytest
from picker_core.transforms import invert
from picker_world.world import World

DIALS = {
    "focal_sd_rel": 0.01,
    "principal_sd_px": 5.0,
    "baseline_sd_m": 0.001,
    "stereo_rotation_sd_rad": 0.002,
    "mount_translation_sd_m": 0.005,
    "mount_rotation_sd_rad": 0.005,
    "hand_eye_translation_sd_m": 0.004,
    "hand_eye_rotation_sd_rad": 0.01,
    "tolerance_sigmas": 2.0,
}


def _world(seed: int, dials: dict | None = None) -> World:
    return World("depth_sweep", seed, overrides={"realism": {"calibration": dials or DIALS}})


def test_true_rig_within_tolerance_nominal_rig_published() -> None:
    fx_errors = []
    for seed in range(12):
        with _world(seed) as w:
            nominal, true = w.camera("stereo_left"), w.true_camera("stereo_left")
            assert nominal.fx == w.robot_config.stereo.fx  # camera_info: robot.yaml's
            rel = true.fx / nominal.fx - 1.0
            assert abs(rel) <= 2.0 * DIALS["focal_sd_rel"] + 1e-12
            assert abs(true.cx - nominal.cx) <= 2.0 * DIALS["principal_sd_px"] + 1e-9
            fx_errors.append(rel)
            b_true = w.true_camera("stereo_right").baseline_m
            assert abs(b_true - w.robot_config.stereo.baseline) <= 2.0 * DIALS["baseline_sd_m"] + 1e-12
            # /tf_static says robot.yaml's mounts; the optical frame the images come from is the built one.
            static = {c: t for _, c, t in w.frame_tree_transforms(static=True)}
            parent, mount = w.mount("hand_camera")
            assert np.allclose(static["hand_camera_optical_frame"], mount)
            built = invert(w.link_transform(parent)) @ w.link_transform("hand_camera_optical_frame")
            offset = np.linalg.norm(built[:3, 3] - mount[:3, 3])
            assert 0.0 < offset <= 2.0 * DIALS["hand_eye_translation_sd_m"] * np.sqrt(3) + 1e-9
    assert np.std(fx_errors) == pytest.approx(DIALS["focal_sd_rel"], rel=0.6)


def test_same_seed_same_rig_other_seed_other_rig() -> None:
    with _world(4) as a, _world(4) as b, _world(5) as c:
        assert a.true_camera("fixed_camera") == b.true_camera("fixed_camera")
        assert a.true_camera("fixed_camera") != c.true_camera("fixed_camera")


def _red_centre(rgb: np.ndarray) -> np.ndarray:
    img = rgb.astype(int)
    mask = (img[:, :, 0] > img[:, :, 1] + 25) & (img[:, :, 0] > 30)
    vs, us = np.nonzero(mask)
    return np.array([us.mean(), vs.mean()])


def test_pixels_follow_the_true_camera_not_camera_info() -> None:
    dials = {"principal_sd_px": 8.0, "tolerance_sigmas": 3.0}
    with _world(2, dials) as w:
        w.place_fruit_in_view("stereo_left", 0.6)
        c = _red_centre(w.render("stereo_left").rgb)
        true, nominal = w.true_camera("stereo_left"), w.camera("stereo_left")
        assert np.hypot(true.cx - nominal.cx, true.cy - nominal.cy) > 2.0
        assert c == pytest.approx([true.cx, true.cy], abs=0.6)  # the fruit on the optical axis
