"""Stereo ranging under view-dependent occlusion: the occluder hides different parts of the fruit per view."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from perception_synth import LEAF_HSV, RIPE_HSV, hsv_rgb, occlude_from_left, shi_stereo, stereo_pair
from picker_core.segmentation import SegmentationParams
from picker_core.stereo import StereoMatchParams, StereoRipenessRanger

ST = shi_stereo()
R = 0.035


def _occlude_top(img: np.ndarray, mask: np.ndarray, fraction: float) -> None:
    """Paint a leaf over the top `fraction` of the mask's rows (horizontal edge)."""
    ys, xs = np.nonzero(mask)
    cut = int(np.sort(ys)[int(fraction * (len(ys) - 1))])
    img[max(ys.min() - 20, 0) : cut, max(xs.min() - 20, 0) : xs.max() + 20] = hsv_rgb(LEAF_HSV)


def _pair(centre: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    left, right = stereo_pair(ST, [(centre, R, RIPE_HSV)])
    occlude_from_left(left, np.all(left == hsv_rgb(RIPE_HSV), axis=2), 0.3)
    _occlude_top(right, np.all(right == hsv_rgb(RIPE_HSV), axis=2), 0.3)
    return left, right


@pytest.mark.parametrize("centre", [(0.05, -0.02, 0.8), (-0.1, 0.05, 1.3), (0.15, 0.1, 1.8)])
def test_depth_within_a_percent_when_views_are_occluded_differently(centre: tuple[float, float, float]) -> None:
    c = np.array(centre)
    left, right = _pair(c)
    res = StereoRipenessRanger(ST, SegmentationParams(), StereoMatchParams()).process(left, right)
    assert len(res.fruits) == 1
    f = res.fruits[0]
    assert abs(f.position_left[2] - c[2]) < 0.01 * c[2]
    assert np.linalg.norm(f.position_left - c) < 0.01 * c[2]


def test_disjoint_visible_flanks_are_not_ranged() -> None:
    """Left view sees only the right flank and right view only the left flank: the disparity is unfixed."""
    c = np.array([0.0, 0.0, 1.2])
    left, right = stereo_pair(ST, [(c, R, RIPE_HSV)])
    occlude_from_left(left, np.all(left == hsv_rgb(RIPE_HSV), axis=2), 0.45)
    m = np.all(right == hsv_rgb(RIPE_HSV), axis=2)
    xs = np.sort(np.nonzero(m)[1])
    ys = np.nonzero(m)[0]
    right[ys.min() - 20 : ys.max() + 20, int(xs[int(0.55 * (len(xs) - 1))]) :] = hsv_rgb(LEAF_HSV)
    res = StereoRipenessRanger(ST, SegmentationParams(), StereoMatchParams()).process(left, right)
    assert all(abs(f.position_left[2] - c[2]) < 0.01 * c[2] for f in res.fruits)


def _ellipse_pair(u: float, v: float, d: float) -> tuple[np.ndarray, np.ndarray]:
    """An oblate fruit outline (ellipse 1.2:1) at disparity d, occluded from the left in the left view and
    from the top in the right view: independent sphere fits see different arcs and disagree."""
    left = np.full((ST.left.height, ST.left.width, 3), (150, 140, 170), dtype=np.uint8)
    right = left.copy()
    for img, uc in ((left, u), (right, u - d)):
        sh = 16  # sub-pixel centre via cv2's fixed-point shift
        cv2.ellipse(img, (round(uc * sh), round(v * sh)), (40 * sh, 33 * sh), 0.0, 0.0, 360.0,
                    hsv_rgb(RIPE_HSV), -1, cv2.LINE_8, 4)
    occlude_from_left(left, np.all(left == hsv_rgb(RIPE_HSV), axis=2), 0.35)
    _occlude_top(right, np.all(right == hsv_rgb(RIPE_HSV), axis=2), 0.35)
    return left, right


@pytest.mark.parametrize("u,v,d", [(700.25, 380.0, 50.0), (420.5, 300.25, 42.0)])
def test_oblate_outline_depth_within_a_percent(u: float, v: float, d: float) -> None:
    left, right = _ellipse_pair(u, v, d)
    res = StereoRipenessRanger(ST, SegmentationParams(), StereoMatchParams()).process(left, right)
    assert len(res.fruits) == 1
    z_true = ST.left.fx * ST.baseline_m / d
    assert abs(res.fruits[0].position_left[2] - z_true) < 0.01 * z_true
