"""In a dense canopy the servo must lock on the target, not on a smaller fruit behind it that happens to
sit nearer the estimate's projection (a servo chasing one ends in servo_timeout)."""

from __future__ import annotations

import math

import cv2
import numpy as np
from picker_core.camera import PinholeCamera
from picker_core.servo.features import HandFeatureParams, expected_radius_px, hand_features

HAND = PinholeCamera.from_fov(320, 240, math.radians(70.0))


def scene() -> np.ndarray:
    """The target (r 60 px) left of centre, a far fruit (r 9 px) right next to where the estimate projects."""
    img = np.full((240, 320, 3), (70, 110, 60), np.uint8)  # foliage-ish background
    cv2.circle(img, (110, 125), 60, (190, 25, 30), -1)
    cv2.circle(img, (205, 110), 9, (200, 30, 30), -1)
    return img


def test_expected_radius_follows_range_and_diameter() -> None:
    r = expected_radius_px(HAND, np.array([0.0, 0.0, 0.12]), 0.07)
    assert r == HAND.fx * 0.035 / 0.12
    assert math.isnan(expected_radius_px(HAND, np.array([0.0, 0.0, -0.1]), 0.07))
    assert math.isnan(expected_radius_px(HAND, np.array([0.0, 0.0, 0.12]), math.nan))


def test_size_gate_picks_the_near_target_over_a_small_fruit_nearer_the_anchor() -> None:
    img, params = scene(), HandFeatureParams()
    anchor = (195.0, 115.0)  # a ~4 cm global error: 85 px from the target, 11 px from the far fruit
    blind = hand_features(img, HAND, params, anchor, 0.07)
    assert blind.features is not None and blind.n_blobs == 2
    assert math.hypot(blind.features.u - 205, blind.features.v - 110) < 5, "without size: the nearest blob"
    sized = hand_features(img, HAND, params, anchor, 0.07, expected_radius_px=55.0)
    assert sized.features is not None
    assert math.hypot(sized.features.u - 110, sized.features.v - 125) < 5, "with size: the target"
    assert 50 < sized.radius_px < 70


def test_size_gate_rejects_everything_of_the_wrong_size() -> None:
    obs = hand_features(scene(), HAND, HandFeatureParams(), (205.0, 110.0), 0.07, expected_radius_px=200.0)
    assert obs.features is None and obs.n_blobs == 2


def test_a_wider_acquisition_gate_finds_a_target_far_from_a_fixed_camera_estimate() -> None:
    """arm_servo acquires with a 220 px gate when the estimate is the fixed camera's only (an orange 6.5 cm
    off its estimate is 150-190 px from where it projects, outside the 130 px gate); tracking keeps 130 px
    (servo.tracking.TrackParams)."""
    img = np.full((240, 320, 3), (70, 110, 60), np.uint8)
    cv2.circle(img, (270, 110), 55, (200, 30, 30), -1)
    anchor = (100.0, 120.0)  # 170 px away
    assert hand_features(img, HAND, HandFeatureParams(), anchor, 0.07, expected_radius_px=50.0).features is None
    wide = hand_features(img, HAND, HandFeatureParams(gate_px=220.0), anchor, 0.07, expected_radius_px=50.0)
    assert wide.features is not None and math.hypot(wide.features.u - 270, wide.features.v - 110) < 5
