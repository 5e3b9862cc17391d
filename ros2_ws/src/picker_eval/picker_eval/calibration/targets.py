"""Point targets for the rig calibration: where they go, finding them in an image, and fitting a camera to them.

A target is a small red sphere on a fixture whose position is known in the camera's parent link (the
stereo pair's arm_base_link, the fixed camera's base_link, the hand camera's tool_link): the fixture is
bolted to the robot, so its points are known in that link without knowing the camera. Targets are laid
out in the camera's *nominal* view (robot.yaml's mount: where the designer aimed it), in layers at
several depths, a grid per layer, all of a layer at once.

`find` locates each target in the rectified image (camera_info's lens distortion undone, as the nodes
do) as the centroid of the red blob nearest its nominal projection. Every pixel of red hue counts alike,
lit or shaded (a brightness-weighted centroid leans towards the light by pixels), and small spheres keep
the disc's centroid within a fraction of a pixel of the projected centre. `fit_camera` is a resection from those
correspondences: the camera's pose in the parent link (and, when asked, fx, fy, cx, cy) minimising the
reprojection error (OpenCV's Levenberg-Marquardt, started from the nominal camera).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera
from picker_core.transforms import apply, invert

RED_HSV = (0.0, 0.9, 0.85)  # the targets' colour (colorsys HSV): the reddest thing in a bare scene
MIN_RED = 20.0  # R of a target pixel at least this (8-bit), lit or in its own shade
RED_RATIO = 1.6  # and R at least this times max(G, B): red hue whatever the brightness


@dataclass(frozen=True)
class TargetLayout:
    """Targets for one camera: `layers` of (depth m, columns, rows) on `spread` of the image, in the
    nominal optical frame; spheres of `diameter_m`."""

    camera: str
    parent: str
    diameter_m: float
    layers: tuple[tuple[float, int, int], ...]
    spread: float = 0.7  # fraction of the image width / height the grid spans


LAYOUTS: dict[str, TargetLayout] = {
    # The pair's targets must be in both images: the left grid is shifted by half the disparity.
    "stereo": TargetLayout("stereo_left", "arm_base_link", 0.02, ((0.45, 5, 3), (0.75, 5, 3), (1.15, 5, 3)), 0.6),
    "fixed_camera": TargetLayout("fixed_camera", "base_link", 0.03, ((0.7, 5, 4), (1.1, 5, 4), (1.6, 5, 4)), 0.75),
    "hand_camera": TargetLayout("hand_camera", "tool_link", 0.01, ((0.12, 4, 3), (0.2, 4, 3), (0.3, 4, 3)), 0.7),
}


def layer_points(layout: TargetLayout, model: PinholeCamera, depth: float, nx: int, ny: int,
                 shift_px: float = 0.0) -> NDArray[np.float64]:
    """Target centres (N, 3) of one layer in the nominal optical frame: a grid of pixels back-projected
    to `depth` (shift_px moves the grid along image x, e.g. half a stereo disparity)."""
    us = np.linspace(-0.5, 0.5, nx) * layout.spread * model.width + model.cx + shift_px
    vs = np.linspace(-0.5, 0.5, ny) * layout.spread * model.height + model.cy
    uv = np.array([(u, v) for v in vs for u in us], dtype=float)
    return model.backproject(uv, np.full(len(uv), depth))


def disc_radius_px(model: PinholeCamera, p_opt: NDArray[np.float64], diameter_m: float) -> float:
    return float(max(model.fx, model.fy) * 0.5 * diameter_m / max(float(p_opt[2]), 1e-6))


def find(rgb: NDArray[np.uint8], expected_uv: NDArray[np.float64], radius_px: float,
         search_px: float) -> NDArray[np.float64] | None:
    """(u, v) of the target blob nearest `expected_uv` within `search_px`, or None (not seen, clipped by
    the image border, or of the wrong size)."""
    import cv2  # noqa: PLC0415 - OpenCV only for the calibration

    h, w = rgb.shape[:2]
    u0, v0 = float(expected_uv[0]), float(expected_uv[1])
    r = int(math.ceil(search_px + 2 * radius_px))
    x0, x1 = max(0, int(u0) - r), min(w, int(u0) + r + 1)
    y0, y1 = max(0, int(v0) - r), min(h, int(v0) + r + 1)
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    win = rgb[y0:y1, x0:x1].astype(np.float32)
    red = win[..., 0]
    mask = ((red >= MIN_RED) & (red >= RED_RATIO * np.maximum(win[..., 1], win[..., 2]))).astype(np.uint8)
    if not mask.any():
        return None
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(mask, connectivity=8)
    best, best_d = -1, math.inf
    for k in range(1, n):
        d = math.hypot(centroids[k][0] + x0 - u0, centroids[k][1] + y0 - v0)
        if d < best_d:
            best, best_d = k, d
    if best < 0 or best_d > search_px:
        return None
    x, y, bw, bh, area = stats[best]
    if x == 0 or y == 0 or x + bw >= x1 - x0 or y + bh >= y1 - y0:
        return None  # touches the window's edge: clipped or merged with something else
    expected_area = math.pi * radius_px * radius_px
    if not 0.2 * expected_area <= area <= 3.0 * expected_area:
        return None
    return np.array([float(centroids[best][0]) + x0, float(centroids[best][1]) + y0])


@dataclass(frozen=True)
class CameraFit:
    """A camera fitted to its targets: intrinsics, pose in the parent link, reprojection RMS (px)."""

    model: PinholeCamera
    parent_T_optical: NDArray[np.float64]
    rms_px: float
    n: int


def reprojection_rms(model: PinholeCamera, parent_T_optical: NDArray[np.float64], points_parent: NDArray[np.float64],
                     uv: NDArray[np.float64]) -> float:
    p = apply(invert(parent_T_optical), points_parent)
    if len(p) == 0 or np.any(p[:, 2] <= 0):
        return math.inf
    return float(np.sqrt(np.mean(np.sum((model.project(p) - uv) ** 2, axis=1))))


def fit_camera(points_parent: NDArray[np.float64], uv: NDArray[np.float64], start: PinholeCamera,
               start_parent_T_optical: NDArray[np.float64], intrinsics: bool) -> CameraFit:
    """Resection: the pose (and with `intrinsics` fx, fy, cx, cy) that best reprojects the targets; the lens
    distortion is already undone (uv are rectified pixels), so none is fitted."""
    import cv2  # noqa: PLC0415

    obj = np.ascontiguousarray(points_parent, dtype=np.float64).reshape(-1, 1, 3)
    img = np.ascontiguousarray(uv, dtype=np.float64).reshape(-1, 1, 2)
    cam_T_parent = invert(start_parent_T_optical)
    rvec: Any
    tvec: Any
    rvec, _ = cv2.Rodrigues(cam_T_parent[:3, :3])
    tvec = cam_T_parent[:3, 3].reshape(3, 1).copy()
    k: Any = np.array(start.K, dtype=np.float64)
    dist = np.zeros(5)
    if intrinsics:
        flags = (cv2.CALIB_USE_INTRINSIC_GUESS | cv2.CALIB_FIX_K1 | cv2.CALIB_FIX_K2 | cv2.CALIB_FIX_K3
                 | cv2.CALIB_ZERO_TANGENT_DIST | cv2.CALIB_USE_EXTRINSIC_GUESS)
        _rms, k, _d, rvecs, tvecs = cv2.calibrateCamera(
            [obj.astype(np.float32)], [img.astype(np.float32)], (start.width, start.height), k, dist,
            rvecs=[rvec], tvecs=[tvec], flags=flags,
            criteria=(cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 200, 1e-12))
        rvec, tvec = rvecs[0], tvecs[0]
    else:
        ok, rvec, tvec = cv2.solvePnP(obj, img, k, dist, rvec, tvec, useExtrinsicGuess=True,
                                      flags=cv2.SOLVEPNP_ITERATIVE)
        if not ok:
            raise ValueError(f"resection of {start.width}x{start.height} camera failed")
        rvec, tvec = cv2.solvePnPRefineLM(obj, img, k, dist, rvec, tvec)
    r, _ = cv2.Rodrigues(rvec)
    cam_T = np.eye(4)
    cam_T[:3, :3], cam_T[:3, 3] = r, np.asarray(tvec, dtype=float).reshape(3)
    model = replace(start, fx=float(k[0, 0]), fy=float(k[1, 1]), cx=float(k[0, 2]), cy=float(k[1, 2]),
                    tx=-float(k[0, 0]) * start.baseline_m if start.tx else 0.0) if intrinsics else start
    parent_T = invert(cam_T)
    return CameraFit(model, parent_T, reprojection_rms(model, parent_T, points_parent, uv), len(uv))


def split_halves(n: int) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Alternate indices: two halves for cross-validation."""
    idx = np.arange(n)
    return idx[idx % 2 == 0], idx[idx % 2 == 1]


def choose_fit(points: NDArray[np.float64], uv: NDArray[np.float64], start: PinholeCamera,
               start_pose: NDArray[np.float64], keep_ratio: float = 0.95) -> tuple[CameraFit, dict[str, float]]:
    """Pose only, or pose and intrinsics: the richer model only if it cuts the two-fold cross-validated
    reprojection RMS by 1 - keep_ratio or more (a single view of targets can trade focal length for
    distance). Returns the fit on all targets and the cross-validation figures."""
    a, b = split_halves(len(uv))
    cv: dict[str, list[float]] = {"pose": [], "intrinsics": []}
    for train, test in ((a, b), (b, a)):
        for kind in cv:
            f = fit_camera(points[train], uv[train], start, start_pose, kind == "intrinsics")
            cv[kind].append(reprojection_rms(f.model, f.parent_T_optical, points[test], uv[test]))
    rms = {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in cv.items()}
    use_intrinsics = rms["intrinsics"] < keep_ratio * rms["pose"]
    fit = fit_camera(points, uv, start, start_pose, use_intrinsics)
    nominal = reprojection_rms(start, start_pose, points, uv)
    return fit, {"cv_rms_pose_px": rms["pose"], "cv_rms_intrinsics_px": rms["intrinsics"],
                 "intrinsics_fitted": float(use_intrinsics), "nominal_rms_px": nominal, "rms_px": fit.rms_px,
                 "targets": float(len(uv))}


def collect(world: object, layout: TargetLayout, model: PinholeCamera, parent_T_nominal: NDArray[np.float64],
            cameras: Sequence[tuple[str, PinholeCamera, NDArray[np.float64]]], shift_px: float = 0.0,
            search_px: float = 40.0) -> dict[str, tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Place each layer of `layout` (in `model`'s nominal frame at `parent_T_nominal`), render every camera
    of `cameras` (name, believed model with its lens distortion, parent_T_nominal optical) and find the
    targets: per camera (points in the parent link (N, 3), rectified pixels (N, 2))."""
    w = world
    parent_w = w.link_transform(layout.parent)  # type: ignore[attr-defined]
    out: dict[str, tuple[list[NDArray[np.float64]], list[NDArray[np.float64]]]] = {c: ([], []) for c, _m, _t in cameras}
    for li, (depth, nx, ny) in enumerate(layout.layers):
        pts_opt = layer_points(layout, model, depth, nx, ny, shift_px)
        pts_parent = apply(parent_T_nominal, pts_opt)
        pts_world = apply(parent_w, pts_parent)
        ids = [w.place_fruit(p, (layout.diameter_m,) * 3, 2, hsv=RED_HSV,  # type: ignore[attr-defined]
                             fruit_id=f"cal_{layout.camera}_{li}_{i}", seed=i) for i, p in enumerate(pts_world)]
        try:
            for name, cam, parent_T_cam in cameras:
                rgb = cam.rectify(w.render(name).rgb)  # type: ignore[attr-defined]
                p_cam = apply(invert(parent_T_cam), pts_parent)
                expected = cam.project(p_cam)
                for p_par, p_c, e in zip(pts_parent, p_cam, expected):
                    uv = find(rgb, e, disc_radius_px(cam, p_c, layout.diameter_m), search_px)
                    if uv is not None:
                        out[name][0].append(p_par)
                        out[name][1].append(uv)
        finally:
            for fid in ids:
                w.remove_fruit(fid)  # type: ignore[attr-defined]
    return {k: (np.array(p).reshape(-1, 3), np.array(u).reshape(-1, 2)) for k, (p, u) in out.items()}
