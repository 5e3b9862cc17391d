"""Synthetic images for the perception tests: exactly rasterised spheres of known colour, leaves, pairs.

Pixels are inside a sphere when their centre is inside its silhouette (picker_core.silhouette.sphere_mask),
so ground truth is exact. Colours are given as OpenCV HSV (hue 0..179, s and v 0..255).
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera, StereoCamera
from picker_core.silhouette import sphere_mask

BACKGROUND_RGB = (150, 140, 170)  # lavender sky-like, low saturation
LEAF_HSV = (58, 180, 100)  # darker, bluer green than unripe fruit
RIPE_HSV = (172, 200, 200)
TURNING_HSV = (14, 210, 210)
UNRIPE_HSV = (42, 190, 170)


def hsv_rgb(hsv: tuple[int, int, int]) -> tuple[int, int, int]:
    px = np.array([[hsv]], dtype=np.uint8)
    r, g, b = cv2.cvtColor(px, cv2.COLOR_HSV2RGB)[0, 0]
    return int(r), int(g), int(b)


def blank(camera: PinholeCamera, rgb: tuple[int, int, int] = BACKGROUND_RGB) -> NDArray[np.uint8]:
    return np.full((camera.height, camera.width, 3), rgb, dtype=np.uint8)


def paint_sphere(
    img: NDArray[np.uint8],
    camera: PinholeCamera,
    centre: NDArray[np.float64],
    radius_m: float,
    hsv: tuple[int, int, int],
) -> NDArray[np.bool_]:
    m = sphere_mask(np.asarray(centre, dtype=float), radius_m, camera)
    img[m] = hsv_rgb(hsv)
    return m


def occlude_from_left(
    img: NDArray[np.uint8], mask: NDArray[np.bool_], fraction: float, hsv: tuple[int, int, int] = LEAF_HSV
) -> int:
    """Paint a leaf over the leftmost `fraction` of the mask's pixels (vertical edge); returns the edge u."""
    xs = np.sort(np.nonzero(mask)[1])
    cut = int(xs[int(fraction * (len(xs) - 1))])
    ys, x_lo, x_hi = np.nonzero(mask)[0], 0, cut
    y0, y1 = ys.min() - 20, ys.max() + 20
    img[max(y0, 0) : y1, x_lo:x_hi] = hsv_rgb(hsv)
    return cut


def stereo_pair(
    stereo: StereoCamera, spheres: list[tuple[NDArray[np.float64], float, tuple[int, int, int]]]
) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    """Render spheres (centre in the left optical frame, radius, HSV) into a rectified pair, far first."""
    left, right = blank(stereo.left), blank(stereo.right)
    shift = np.array([stereo.baseline_m, 0.0, 0.0])
    for c, r, hsv in sorted(spheres, key=lambda s: -float(np.linalg.norm(s[0]))):
        paint_sphere(left, stereo.left, c, r, hsv)
        paint_sphere(right, stereo.right, np.asarray(c) - shift, r, hsv)
    return left, right


def shi_stereo(
    width: int = 1280, height: int = 720, fx: float = 1199.0, baseline_m: float = 0.0624
) -> StereoCamera:
    cx, cy = (width - 1) / 2.0, (height - 1) / 2.0
    return StereoCamera(
        PinholeCamera(width, height, fx, fx, cx, cy),
        PinholeCamera(width, height, fx, fx, cx, cy, -fx * baseline_m),
    )


def mehta_camera() -> PinholeCamera:
    return PinholeCamera(640, 480, 833.57, 767.02, 319.5, 239.5)
