"""Camera dials measured back from images: noise sigma, exposure and white-balance drift, auto-exposure,
motion blur length, lens distortion (and undoing it with camera_info's D), cast shadows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.camera import PinholeCamera
from picker_world.realism import CameraDials
from picker_world.sensor import CameraSensor
from picker_world.world import World

CAM = PinholeCamera(320, 240, 300.0, 300.0, 159.5, 119.5)


def flat(level: int) -> np.ndarray:
    return np.full((240, 320, 3), level, dtype=np.uint8)


@pytest.mark.parametrize("full_well, read", [(10000.0, 5.0), (2000.0, 20.0)])
def test_noise_sigma_measured_back(full_well: float, read: float) -> None:
    s = CameraSensor(CameraDials(full_well_e=full_well, read_noise_e=read), seed=3)
    for level in (40, 128, 220):
        out = s.expose("hand_camera", flat(level), 0.0).astype(float)
        expected = math.sqrt(level * 255.0 / full_well + (read * 255.0 / full_well) ** 2)
        assert out.mean() == pytest.approx(level, abs=0.1)
        assert out.std() == pytest.approx(expected, rel=0.06), level


def test_no_noise_without_full_well() -> None:
    s = CameraSensor(CameraDials(read_noise_e=50.0), seed=0)
    assert np.array_equal(s.expose("hand_camera", flat(100), 0.0), flat(100))


def test_exposure_drift_is_a_random_walk_of_the_stated_sd() -> None:
    drift, dt = 0.05, 0.5
    steps = []
    for seed in range(40):
        s = CameraSensor(CameraDials(exposure_drift=drift), seed=seed)
        levels = [float(s.expose("fixed_camera", flat(100), k * dt).mean()) for k in range(12)]
        steps += list(np.diff(np.log(levels)))
    assert np.std(steps) == pytest.approx(drift * math.sqrt(dt), rel=0.15)


def test_white_balance_drifts_within_its_bound() -> None:
    s = CameraSensor(CameraDials(white_balance_drift=0.2, white_balance_max=0.05), seed=1)
    ratios = []
    for k in range(60):
        img = s.expose("hand_camera", flat(120), float(k)).astype(float)
        ratios.append(img[..., 0].mean() / img[..., 1].mean())
    r = np.log(ratios)
    assert np.ptp(r) > 0.03  # it moves
    assert np.max(np.abs(r)) <= 0.05 + 0.01  # and stays within white_balance_max (+ 8-bit rounding)


def test_auto_exposure_steers_the_mean_to_its_target() -> None:
    s = CameraSensor(CameraDials(auto_exposure_target=0.45, ae_time_constant_s=0.2), seed=0)
    means = [float(s.expose("stereo_left", flat(200), 0.1 * k).mean()) / 255.0 for k in range(40)]
    assert means[0] == pytest.approx(200 / 255, abs=0.01)  # the first frame: no correction yet (one-frame lag)
    assert means[-1] == pytest.approx(0.45, abs=0.02)
    assert means[3] > means[-1]  # it takes frames to settle


def test_motion_blur_length_is_image_speed_times_exposure() -> None:
    t_e, z, vx = 0.01, 0.5, 0.3  # lateral camera motion at 0.3 m/s past a plane 0.5 m away
    s = CameraSensor(CameraDials(exposure_time_s=t_e), seed=0)
    img = np.zeros((240, 320, 3), dtype=np.uint8)
    img[:, 160:] = 200  # a vertical edge
    depth = np.full((240, 320), z)
    out = s.blur(img, depth, CAM, (np.array([vx, 0.0, 0.0]), np.zeros(3)), 0)
    row = out[120, :, 0].astype(float)
    smeared = np.count_nonzero((row > 5) & (row < 195))
    expected = CAM.fx * vx * t_e / z  # 1.8 px
    assert smeared == pytest.approx(expected, abs=1.5)
    still = s.blur(img, depth, CAM, (np.zeros(3), np.zeros(3)), 0)
    assert np.array_equal(still, img)
    fast = s.blur(img, depth, CAM, (np.array([4 * vx, 0.0, 0.0]), np.zeros(3)), 0)
    assert np.count_nonzero((fast[120, :, 0] > 5) & (fast[120, :, 0] < 195)) > smeared + 3


def _red_centre(rgb: np.ndarray) -> np.ndarray:
    img = rgb.astype(int)
    mask = (img[:, :, 0] > img[:, :, 1] + 25) & (img[:, :, 0] > 30)
    vs, us = np.nonzero(mask)
    return np.array([us.mean(), vs.mean()])


def test_lens_distortion_follows_camera_info_and_rectifies_back() -> None:
    d = (-0.2, 0.05, 0.0, 0.0, 0.0)
    with (
        World("depth_sweep", 0) as ideal_w,
        World("depth_sweep", 0, overrides={"realism": {"camera": {"distortion": list(d)}}}) as w,
    ):
        cam = w.camera("hand_camera")
        assert cam.d == d  # camera_info's D
        for world in (ideal_w, w):
            world.place_fruit_in_view("hand_camera", 0.3, lateral_m=(0.09, 0.06))
        pin = ideal_w.render("hand_camera").rgb
        raw = w.render("hand_camera").rgb
        c_pin, c_raw = _red_centre(pin), _red_centre(raw)
        # Barrel distortion pulls an off-centre fruit toward the image centre, where D says.
        centre = np.array([cam.cx, cam.cy])
        assert np.linalg.norm(c_raw - centre) < np.linalg.norm(c_pin - centre) - 3.0
        assert c_raw == pytest.approx(cam.distort_points(c_pin)[0], abs=1.0)
        rect = cam.rectify(raw)
        assert _red_centre(rect) == pytest.approx(c_pin, abs=0.5)
        assert np.mean(np.abs(rect.astype(int) - pin.astype(int))) < 3.0


def test_shadows_darken_the_ground_under_a_body_in_the_sun() -> None:
    """A camera looking straight down at the floor beside the robot and a floating plate: with the shadows
    dial the bodies in the sun cast shadows that darken part of the floor; without it the floor is even."""

    def floor(shadows: bool) -> tuple[float, float]:
        real = {"camera": {"shadows": shadows}}
        with World("depth_sweep", 0, overrides={"realism": real, "lighting": {"randomize": False}}) as w:
            p = w.engine.p
            vis = p.createVisualShape(p.GEOM_BOX, halfExtents=[0.1, 0.1, 0.005], rgbaColor=[0.2, 0.6, 0.2, 1])
            p.createMultiBody(0, -1, vis, basePosition=[1.5, 1.0, 0.4])
            # Optical frame 1.5 m above the plate looking down (z down, x along map x).
            down = np.array([[1.0, 0, 0, 1.5], [0, -1.0, 0, 1.0], [0, 0, -1.0, 1.5], [0, 0, 0, 1]])
            rgb = w.renderer.render("hand_camera", down, 0.0).rgb.astype(float).mean(axis=2)
        ground = rgb[np.abs(rgb - np.median(rgb)) < 40]  # the floor, not the plate
        return float(np.percentile(ground, 2)), float(np.percentile(ground, 98))

    lo_off, hi_off = floor(False)
    lo_on, hi_on = floor(True)
    assert hi_off - lo_off < 10.0  # an even floor
    assert lo_on < lo_off - 4.0  # a shadow on it
