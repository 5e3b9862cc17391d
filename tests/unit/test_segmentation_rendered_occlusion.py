"""Fixed-camera depth on rendered citrus crops where a fruit is partly hidden (cluster splitting).

The crops in data/ are cut from the simulator's fixed-camera frames of the citrus_tree scenario and
pasted at their own pixel position into a sky-coloured 640x480 frame. Expected centre, radius and depth:
the ground-truth fruit projected through the camera (sphere silhouette, r = 37.5 mm). Without
`split_hidden_other_groups`, `split_max_radius_frac` and `split_single_outline` (the fixed camera's
settings), RANSAC splitting rejects each fruit's true outline (its disc runs under a green fruit, a leaf or
off the image) and cuts it into smaller circles: the size-prior depth comes out 0.5-0.9 m too far (the
second test holds that).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cv2
import numpy as np
import pytest
from picker_core.camera import PinholeCamera
from picker_core.mono_depth import DepthMethod, FruitSizePrior, MonoDepthParams, estimate_fruits
from picker_core.segmentation import RIPE, UNRIPE, HueBand, SegmentationParams, segment

DATA = Path(__file__).parent / "data"
SKY_RGB = (178, 178, 204)
CAMERA = PinholeCamera(640, 480, 833.57, 767.02, 319.5, 239.5)  # Mehta & Burks' camera, as simulated
# config/fixed_depth_citrus.yaml
PARAMS = SegmentationParams(
    bands=(HueBand(RIPE, 8, 22, sat_min=170, val_min=40), HueBand(UNRIPE, 33, 56, sat_min=100, val_min=60)),
    split_single_outline=True,
)
# Without the occluding-edge cue as well (split_edge_step 0): on the third crop that cue alone finds the fruit.
OLD = dataclasses.replace(
    PARAMS, split_hidden_other_groups=False, split_max_radius_frac=0.0, split_single_outline=False, split_edge_step=0.0
)
DEPTH = MonoDepthParams(method=DepthMethod.CONE, prior=FruitSizePrior(0.07499, 0.07731), min_visibility=0.25)

# file, crop origin (u, v), truth centre (u, v) px, truth radius px, truth depth m
CASES = [
    ("citrus_fixed_t10.8_orange_011.png", (430, 330), (493.1, 394.1), 20.0, 1.531),  # leaf over top and side
    ("citrus_fixed_t39.4_orange_036.png", (400, 100), (457.5, 157.8), 17.1, 1.766),  # green fruit in front
    ("citrus_fixed_t53.4_orange_036.png", (480, 0), (557.9, 31.0), 30.4, 1.023),  # top image edge, green fruit
]


def _frame(name: str, origin: tuple[int, int]) -> np.ndarray:
    crop = cv2.imread(str(DATA / name), cv2.IMREAD_COLOR)
    assert crop is not None, f"missing test image {name}"
    img = np.empty((480, 640, 3), dtype=np.uint8)
    img[:] = SKY_RGB
    u, v = origin
    img[v : v + crop.shape[0], u : u + crop.shape[1]] = cv2.cvtColor(crop, cv2.COLOR_BGR2RGB)
    return img


def _depth_near(
    img: np.ndarray, params: SegmentationParams, centre: tuple[float, float], radius: float
) -> float | None:
    """Depth (m) of the ripe estimate nearest the true centre, if one is within half a radius of it."""
    fruits, _ = estimate_fruits(segment(img, params).blobs, CAMERA, DEPTH)
    dist = [(float(np.hypot(f.uv[0] - centre[0], f.uv[1] - centre[1])), f.depth_m) for f in fruits if f.stage == RIPE]
    near = [d for d in dist if d[0] < 0.5 * radius]
    return min(near)[1] if near else None


@pytest.mark.parametrize(("name", "origin", "centre", "radius", "depth"), CASES)
def test_partly_hidden_fruit_is_ranged_from_its_whole_outline(
    name: str, origin: tuple[int, int], centre: tuple[float, float], radius: float, depth: float
) -> None:
    img = _frame(name, origin)
    seg = segment(img, PARAMS)
    ripe = [b for b in seg.blobs
            if b.stage == RIPE and np.hypot(b.center_uv[0] - centre[0], b.center_uv[1] - centre[1]) < 0.3 * radius]
    assert len(ripe) == 1, [(b.center_uv, b.radius_px) for b in seg.blobs if b.stage == RIPE]
    assert abs(ripe[0].radius_px - radius) < 0.12 * radius
    z = _depth_near(img, PARAMS, centre, radius)
    assert z is not None and abs(z - depth) < 0.06 * depth, z


@pytest.mark.parametrize(("name", "origin", "centre", "radius", "depth"), CASES)
def test_without_the_hidden_disc_rule_the_same_fruit_came_out_too_far(
    name: str, origin: tuple[int, int], centre: tuple[float, float], radius: float, depth: float
) -> None:
    """The failure the rule fixes (keeps the test above from passing for a reason of its own)."""
    z = _depth_near(_frame(name, origin), OLD, centre, radius)
    assert z is None or z > 1.2 * depth, z
