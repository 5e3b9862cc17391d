"""Colour segmentation of fruit, shared by the stereo, fixed and hand cameras (Shi 2020 §3.3).

Pipeline: median filter -> HSV -> hue bands (per ripeness stage; red wraps around 0/180) -> morphology
-> connected components with a minimum area -> per blob: stage (majority band), ripeness score (mean of a
per-pixel hue score), area, contour, sub-pixel edge points, ellipse fit and visibility.

Edge points are the "cracks" between an inside and an outside pixel (midpoint of the two pixel centres):
unbiased for the true edge, unlike the boundary pixel centres of cv2.findContours (half a pixel inside).
Occlusion (App. A of Mehta & Burks 2014): a convex occluder (leaf, stem) dents the fruit blob, and a
straight one cuts a chord. Only edge points on the blob's convex hull and not on a long hull edge (a
chord or a bridge over a dent) are kept for fitting; the fitted ellipse centre, not the raw centroid,
is the fruit centre; visibility = visible area / fitted ellipse area.

Images are RGB uint8 (H, W, 3); hue is OpenCV's 0..179 scale. No rclpy import.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field, replace

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.silhouette import Ellipse

UNRIPE = 0
TURNING = 1
RIPE = 2
STAGE_NAMES = {UNRIPE: "unripe", TURNING: "turning", RIPE: "ripe"}


def _u8(a: object) -> NDArray[np.uint8]:
    """OpenCV results as typed uint8 arrays (no copy)."""
    return np.asarray(a, dtype=np.uint8)


class SegmentationError(ValueError):
    """Bad input image or inconsistent segmentation parameters."""


@dataclass(frozen=True)
class HueBand:
    """Pixels with hue in [hue_lo, hue_hi] (wrapping through 180 if hue_lo > hue_hi), S and V in limits."""

    stage: int
    hue_lo: int
    hue_hi: int
    sat_min: int = 90
    val_min: int = 40
    sat_max: int = 255
    val_max: int = 255

    def __post_init__(self) -> None:
        if self.stage not in STAGE_NAMES:
            raise SegmentationError(f"band stage must be one of {sorted(STAGE_NAMES)}, got {self.stage}")
        for name in ("hue_lo", "hue_hi"):
            if not 0 <= getattr(self, name) <= 179:
                raise SegmentationError(f"band {name} must be in 0..179, got {getattr(self, name)}")
        if not (0 <= self.sat_min <= self.sat_max <= 255 and 0 <= self.val_min <= self.val_max <= 255):
            raise SegmentationError(f"band saturation/value limits are inconsistent: {self}")

    def hues(self) -> NDArray[np.int64]:
        """The OpenCV hues (0..179) this band covers."""
        if self.hue_lo <= self.hue_hi:
            return np.arange(self.hue_lo, self.hue_hi + 1)
        return np.concatenate([np.arange(self.hue_lo, 180), np.arange(0, self.hue_hi + 1)])

    def mask(self, hsv: NDArray[np.uint8]) -> NDArray[np.uint8]:
        lo_sv = (self.sat_min, self.val_min)
        hi_sv = (self.sat_max, self.val_max)
        if self.hue_lo <= self.hue_hi:
            return _u8(cv2.inRange(hsv, (self.hue_lo, *lo_sv), (self.hue_hi, *hi_sv)))
        a = cv2.inRange(hsv, (self.hue_lo, *lo_sv), (179, *hi_sv))
        b = cv2.inRange(hsv, (0, *lo_sv), (self.hue_hi, *hi_sv))
        return _u8(cv2.bitwise_or(a, b))


# Tomato defaults: ripe = Shi's 160-180 widened to 155 and wrapped to 3 (the simulator's turning colours
# start at OpenCV hue 7, so the near-0 ripe band stops short of it); turning = orange to yellow; unripe =
# green fruit (foliage shares its hue in the simulator: green blobs are segmented apart from red ones and
# must pass the shape, edge-contrast and outline gates below). See config/stereo_ripeness.yaml.
TOMATO_BANDS: tuple[HueBand, ...] = (
    HueBand(RIPE, 155, 3, sat_min=90, val_min=30),
    HueBand(TURNING, 4, 28, sat_min=100, val_min=40),
    HueBand(UNRIPE, 33, 56, sat_min=100, val_min=60),
)


@dataclass(frozen=True)
class SegmentationParams:
    """Segmentation parameters (pixels, OpenCV hue units 0..179)."""

    median_ksize: int = 3  # odd; 1 disables the median filter (5 costs ~8x more than 3)
    bands: tuple[HueBand, ...] = TOMATO_BANDS
    open_px: int = 3  # morphological opening kernel (removes specks); 1 disables
    close_px: int = 5  # closing kernel (fills highlights and thin gaps); 1 disables
    min_area_px: int = 60
    max_blobs: int = 64  # largest blobs first; the rest are ignored
    # Per-pixel ripeness score: 1 on the red side (hue >= red_hue_start or <= red_hue_end, wrapping through
    # 180), falling linearly through orange and yellow to 0 at green_hue and beyond.
    red_hue_start: float = 155.0
    red_hue_end: float = 3.0
    green_hue: float = 40.0
    # Edge selection for fitting (occlusion handling).
    hull_tol_px: float = 1.0  # edge points farther than this inside the convex hull are occlusion edges
    # A hull edge of length L over a circle of radius r has sagitta L^2 / (8 r). On a digitised outline the
    # hull edges stay within about a pixel of the arc they span; longer edges are chords or bridges over a
    # dent (occlusion): hull edges longer than sqrt(8 r chord_sagitta_px) lose their points.
    chord_sagitta_px: float = 1.5
    chord_min_px: float = 6.0  # never shorter than this
    min_fit_points: int = 12
    # After the hull test, edge points more than trim_px inside the fitted ellipse (what remains of an
    # occluder's edge) are dropped and the ellipse refitted, at most trim_iterations times.
    trim_px: float = 1.0
    trim_outside_px: float = 2.0  # ... and points this far outside it (a stem or a leaf tip on the outline)
    trim_iterations: int = 3
    # > 0: outlines come from the unfiltered pixels within this many px of the filtered blob; 0: filtered.
    raw_edge_margin_px: int = 2
    # Blobs are found on an image downsampled by this factor (cheap), then described at full resolution
    # from the unfiltered pixels of their region (needs raw_edge_margin_px > 0); 1 = full resolution.
    detect_scale: int = 2
    # Shape gate for the unripe (green) stage, which is closest to foliage.
    unripe_min_solidity: float = 0.85
    unripe_max_axis_ratio: float = 1.6
    unripe_max_fit_rms: float = 0.06  # RMS distance of the kept edge points to the ellipse / its radius
    # A fruit's outline is a sharp colour edge; a highlight on a leaf fades out: least mean RGB L1
    # difference (0..765) across the kept edge points for unripe blobs.
    unripe_min_edge_contrast: float = 30.0
    # ... and most of its outline must be fruit-like arc (kept edge points / all edge points).
    unripe_min_outline_fraction: float = 0.3
    # Green (unripe) bands form their own blobs: a leaf that touches a red fruit must not join it.
    separate_green: bool = True
    # A thin occluder (stem) splits a fruit into blobs whose fitted ellipses coincide: blobs of one stage
    # whose centres are closer than merge_centre_frac x the larger radius and whose radii differ by less
    # than merge_radius_frac are merged and refitted.
    merge_centre_frac: float = 0.35
    merge_radius_frac: float = 0.3
    # ... or whose outlines together fit one round outline: a fragment's own fit from a short arc can be far
    # off (greenhouse seed 0: a stem and a leaf cut a fruit into three blobs in the right view, 18 px apart,
    # and the pair was never ranged). Parts at most merge_gap_frac x the larger radius apart (bounding
    # boxes), at least merge_fit_min_kept of their edge points on the joint fit, which must be round
    # (axis ratio) and tight (RMS distance / radius).
    merge_by_fit: bool = True
    merge_gap_frac: float = 0.6
    merge_fit_min_kept: float = 0.6
    merge_fit_max_axis_ratio: float = 1.3
    merge_fit_max_rms: float = 0.05
    # Cluster splitting: a blob whose single-ellipse fit is implausible for one fruit (axis ratio above
    # split_min_axis_ratio, fit RMS / radius above split_min_fit_rms, solidity below split_max_solidity, ...)
    # is tested for overlapping fruit by RANSAC circle fits on its outline (split_circles() below).
    split_clusters: bool = True
    split_min_axis_ratio: float = 1.25
    split_min_fit_rms: float = 0.05
    split_max_solidity: float = 0.9
    split_min_kept_frac: float = 0.94  # ... or the ellipse trimming kept less than this of the hull outline
    split_max_fruit: int = 4
    split_samples: int = 128  # RANSAC triples per circle (seeded: results are reproducible)
    split_seed: int = 0
    split_inlier_px: float = 1.5  # outline points this close to a circle are its inliers
    split_hypothesis_frac: float = 0.08  # ... and hypotheses score points within this x radius (perspective)
    split_refine: int = 4  # distinct best hypotheses refined and tested per fruit
    split_ellipse_arc_deg: float = 250.0  # fruit outlines are refined to ellipses on this much arc ...
    split_max_axis_ratio: float = 1.3  # ... and stay near-circular, ...
    split_ellipse_gain: float = 1.0  # ... and have this factor more inliers than the circle
    split_min_arc_deg: float = 100.0  # least outline arc (10 degree bins with inliers) of each fruit
    split_min_density: float = 0.6  # inliers / crack points expected along the covered arc
    split_min_inside_first: float = 0.85  # least fraction of the first fruit's disc inside the blob, ...
    split_min_inside: float = 0.45  # ... of further fruit's (another group's fruit or a leaf may hide them) ...
    split_min_own: float = 0.1  # ... and not inside an earlier fruit (not a second fit of the same one)
    split_min_cover: float = 0.85  # the fruit found must cover this fraction of the blob's pixels
    split_min_separation: float = 0.7  # least centre distance of two fruit / the larger radius
    split_min_radius_px: float = 6.0
    # A fruit's disc may run under pixels of another colour group (a green fruit in front of a ripe one) or
    # off the image: those disc samples count as possibly hidden, not as outside the blob. Without this the
    # true outline of a fruit partly behind a green one is rejected and RANSAC splits it into smaller circles.
    split_hidden_other_groups: bool = True
    # Largest fruit radius tried: this x the radius of the blob's least enclosing circle (a fruit half hidden
    # is larger than a disc of the blob's visible area, which was the bound before).
    split_max_radius_frac: float = 1.05
    # A suspicious blob in which splitting finds exactly one fruit takes that fruit's outline (RANSAC circle
    # refined on its inliers) instead of the single-ellipse fit that was judged implausible. On for the
    # fixed camera, whose depth comes from the outline's size (citrus bags: estimates within 5 cm of a fruit
    # 0.60-0.70 -> 0.66-0.76); off for the stereo pair, where it lost 4 of 29 fruit on greenhouse seed 0.
    split_single_outline: bool = False
    split_max_radius_ratio: float = 1.8  # radius of every further fruit within this factor of the first's
    # Where fruit outlines overlap the pixels go to the first found (the least occluded), unless a later one
    # is larger by this area factor (then it is taken to be nearer: fruit of one size).
    split_front_area_ratio: float = 1.1

    def __post_init__(self) -> None:
        if self.median_ksize < 1 or self.median_ksize % 2 == 0:
            raise SegmentationError(f"median_ksize must be odd and >= 1, got {self.median_ksize}")
        if not self.bands:
            raise SegmentationError("at least one hue band is required")
        if len(self.bands) > 250:
            raise SegmentationError(f"at most 250 hue bands, got {len(self.bands)}")
        seen = np.zeros(180, dtype=int)
        for b in self.bands:
            seen[b.hues()] += 1
        if np.any(seen > 1):
            raise SegmentationError(f"hue bands overlap at OpenCV hues {np.nonzero(seen > 1)[0].tolist()}")
        if self.min_area_px < 5:
            raise SegmentationError(f"min_area_px must be >= 5, got {self.min_area_px}")
        if not 0 <= self.red_hue_end < self.green_hue < self.red_hue_start <= 180:
            raise SegmentationError("need 0 <= red_hue_end < green_hue < red_hue_start <= 180")
        if self.max_blobs < 1:
            raise SegmentationError("max_blobs must be >= 1")
        if not (0.0 <= self.merge_gap_frac <= 2.0 and 0.0 < self.merge_fit_min_kept <= 1.0
                and self.merge_fit_max_axis_ratio >= 1.0 and self.merge_fit_max_rms > 0.0):
            raise SegmentationError(
                "need merge_gap_frac in [0, 2], merge_fit_min_kept in (0, 1], merge_fit_max_axis_ratio >= 1, "
                f"merge_fit_max_rms > 0; got {self.merge_gap_frac}, {self.merge_fit_min_kept}, "
                f"{self.merge_fit_max_axis_ratio}, {self.merge_fit_max_rms}"
            )
        if not 0.0 <= self.split_max_radius_frac <= 3.0:
            raise SegmentationError(f"split_max_radius_frac must be in [0, 3], got {self.split_max_radius_frac}")
        if self.split_max_fruit < 1 or self.split_samples < 1 or self.split_max_radius_ratio < 1.0:
            raise SegmentationError("need split_max_fruit >= 1, split_samples >= 1, split_max_radius_ratio >= 1")
        if self.detect_scale < 1 or (self.detect_scale > 1 and self.raw_edge_margin_px <= 0):
            raise SegmentationError(
                f"detect_scale must be >= 1 (> 1 needs raw_edge_margin_px > 0), got {self.detect_scale}"
            )


@dataclass(frozen=True)
class Blob:
    """One fruit candidate. Pixel coordinates follow camera.py (pixel centres at integers)."""

    label: int  # index of the blob in the segmentation (before merging split parts)
    stage: int
    ripeness: float  # 0 (green) .. 1 (red): mean per-pixel hue score
    mean_hue: float  # circular mean, OpenCV units 0..180
    area_px: int  # visible area (holes filled)
    centroid_uv: tuple[float, float]  # raw centroid of the visible pixels
    bbox: tuple[int, int, int, int]  # x, y, w, h
    contour: NDArray[np.int32]  # outer contour (N, 2), boundary pixel centres
    edge_uv: NDArray[np.float64]  # sub-pixel edge points kept for fitting (M, 2)
    n_edge_total: int  # edge points before occlusion filtering
    ellipse: Ellipse | None  # fit to edge_uv; None when the fit failed
    visibility: float  # area_px / ellipse area in 0..1; NaN without an ellipse
    solidity: float  # area / convex hull area
    edge_contrast: float  # mean RGB L1 difference across the kept edge points (0..765)
    touches_border: bool
    mask: NDArray[np.bool_]  # filled visible pixels in the ROI starting at mask_origin
    mask_origin: tuple[int, int]  # (u, v) of mask[0, 0]
    stage_fractions: tuple[float, float, float] = field(default=(0.0, 0.0, 0.0))  # unripe, turning, ripe
    cluster_size: int = 1  # number of fruit the connected region was split into (1: not split)
    # A blob merged from parts whose own fits did not coincide (_mergeable_by_fit): those parts, for a
    # consumer (stereo) that finds the other view does not confirm the joint outline.
    parts: tuple[Blob, ...] = ()

    @property
    def center_uv(self) -> tuple[float, float]:
        """Fitted ellipse centre (occlusion-robust); the raw centroid only if no ellipse could be fit."""
        if self.ellipse is not None:
            return self.ellipse.center
        return self.centroid_uv

    @property
    def radius_px(self) -> float:
        if self.ellipse is not None:
            return float(np.sqrt(self.ellipse.semi_major * self.ellipse.semi_minor))
        return float(np.sqrt(self.area_px / np.pi))


@dataclass(frozen=True)
class Segmentation:
    blobs: tuple[Blob, ...]
    fruit_mask: NDArray[np.uint8]  # 255 where any band matched, after median filter and morphology
    n_candidates: int  # outer contours of the fruit mask before the area/shape gates


def _kernel(size: int) -> NDArray[np.uint8]:
    return _u8(cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (size, size)))


@functools.lru_cache(maxsize=32)
def _band_tables(bands: tuple[HueBand, ...]) -> tuple[NDArray[np.uint8], ...]:
    """cv2.LUT tables: hue -> band index + 1 (0 = no band), and band index + 1 -> S/V limits."""
    hue_id = np.zeros(256, dtype=np.uint8)
    s_lo = np.full(256, 255, dtype=np.uint8)
    v_lo = np.full(256, 255, dtype=np.uint8)
    s_hi = np.zeros(256, dtype=np.uint8)
    v_hi = np.zeros(256, dtype=np.uint8)
    for i, b in enumerate(bands):
        hue_id[b.hues()] = i + 1
        s_lo[i + 1], v_lo[i + 1], s_hi[i + 1], v_hi[i + 1] = b.sat_min, b.val_min, b.sat_max, b.val_max
    return hue_id, s_lo, v_lo, s_hi, v_hi


def classify_bands(hsv: NDArray[np.uint8], bands: tuple[HueBand, ...]) -> NDArray[np.uint8]:
    """Per pixel: index + 1 of its band, 0 for none (LUT passes instead of one inRange per band)."""
    hue_id, s_lo, v_lo, s_hi, v_hi = _band_tables(bands)
    h, s, v = cv2.split(hsv)
    bid = _u8(cv2.LUT(h, hue_id))
    ok = cv2.compare(s, cv2.LUT(bid, s_lo), cv2.CMP_GE)
    cv2.bitwise_and(ok, cv2.compare(v, cv2.LUT(bid, v_lo), cv2.CMP_GE), dst=ok)
    if any(b.sat_max < 255 or b.val_max < 255 for b in bands):
        cv2.bitwise_and(ok, cv2.compare(s, cv2.LUT(bid, s_hi), cv2.CMP_LE), dst=ok)
        cv2.bitwise_and(ok, cv2.compare(v, cv2.LUT(bid, v_hi), cv2.CMP_LE), dst=ok)
    return _u8(cv2.bitwise_and(bid, ok))


@functools.lru_cache(maxsize=32)
def _member_lut(ids: frozenset[int]) -> NDArray[np.uint8]:
    lut = np.zeros(256, dtype=np.uint8)
    lut[list(ids)] = 255
    return lut


def _score_lut(params: SegmentationParams) -> NDArray[np.float64]:
    return _score_table(params.red_hue_start, params.red_hue_end, params.green_hue)


@functools.lru_cache(maxsize=32)
def _score_table(red_hue_start: float, red_hue_end: float, green_hue: float) -> NDArray[np.float64]:
    h = np.arange(180, dtype=float)
    ramp = 1.0 - (h - red_hue_end) / (green_hue - red_hue_end)
    return np.where(h >= red_hue_start, 1.0, np.clip(ramp, 0.0, 1.0))


def crack_points(mask: NDArray[np.bool_], offset_xy: tuple[int, int] = (0, 0)) -> NDArray[np.float64]:
    """Midpoints between 4-neighbour inside/outside pixel centres (M, 2) in (u, v), shifted by offset."""
    m = mask.astype(bool)
    hy, hx = np.nonzero(m[:, :-1] != m[:, 1:])
    vy, vx = np.nonzero(m[:-1, :] != m[1:, :])
    u = np.concatenate([hx + 0.5, vx.astype(float)]) + offset_xy[0]
    v = np.concatenate([hy.astype(float), vy + 0.5]) + offset_xy[1]
    return np.stack([u, v], axis=1)


def _hull_edge_tests(
    points: NDArray[np.float64], radius_px: float, params: SegmentationParams
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]] | None:
    """Per edge point: (on the convex hull, its hull edge is longer than a fruit arc allows); None if no hull."""
    if len(points) < 3:
        return None
    hull = cv2.convexHull(points.astype(np.float32)).reshape(-1, 2).astype(float)
    if len(hull) < 3:
        return None
    # Each point belongs to the hull edge that the ray from the hull centroid through it crosses (points
    # near the hull are nearest that edge; points deep inside a dent face a long bridge edge anyway).
    centre = hull.mean(axis=0)
    ang = np.arctan2(hull[:, 1] - centre[1], hull[:, 0] - centre[0])
    order = np.argsort(ang)
    hull, ang = hull[order], ang[order]
    a = hull
    b = np.roll(hull, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    normal = np.stack([-edge[:, 1], edge[:, 0]], axis=1) / np.maximum(length, 1e-12)[:, None]
    phi = np.arctan2(points[:, 1] - centre[1], points[:, 0] - centre[0])
    nearest = (np.searchsorted(ang, phi, side="right") - 1) % len(hull)
    dmin = np.abs(np.einsum("nk,nk->n", points - a[nearest], normal[nearest]))
    chord_len = max(params.chord_min_px, float(np.sqrt(8.0 * radius_px * params.chord_sagitta_px)))
    return dmin <= params.hull_tol_px, length[nearest] > chord_len


def select_fruit_edges(
    points: NDArray[np.float64], radius_px: float, params: SegmentationParams
) -> NDArray[np.float64]:
    """Keep the edge points that lie on the convex hull and not along a chord or a bridge over a dent."""
    tests = _hull_edge_tests(points, radius_px, params)
    if tests is None:
        return points
    on_hull, long_edge = tests
    return points[on_hull & ~long_edge]


def drop_chord_edges(
    points: NDArray[np.float64], radius_px: float, params: SegmentationParams
) -> NDArray[np.float64]:
    """Drop only the edge points along a long straight hull edge (an occluder's chord); unlike
    select_fruit_edges keep those inside the hull (the notches between the fruit of a cluster)."""
    tests = _hull_edge_tests(points, radius_px, params)
    if tests is None:
        return points
    on_hull, long_edge = tests
    return points[~(on_hull & long_edge)]


def edge_contrast(rgb: NDArray[np.uint8], edge_uv: NDArray[np.float64]) -> float:
    """Mean RGB L1 difference between the two pixels on either side of each crack point."""
    if len(edge_uv) == 0:
        return 0.0
    u, v = edge_uv[:, 0], edge_uv[:, 1]
    horiz = (u % 1.0) != 0.0  # (x + 0.5, y): pixels (x, y) and (x + 1, y)
    ua = np.where(horiz, np.floor(u), u).astype(int)
    va = np.where(horiz, v, np.floor(v)).astype(int)
    ub = np.where(horiz, ua + 1, ua)
    vb = np.where(horiz, va, va + 1)
    a = rgb[va, ua].astype(np.int32)
    b = rgb[vb, ub].astype(np.int32)
    return float(np.abs(a - b).sum(axis=1).mean())


def ellipse_inset_px(ell: Ellipse, points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Approximate distance (px) of points inside the ellipse boundary (negative outside)."""
    ca, sa = np.cos(ell.angle_rad), np.sin(ell.angle_rad)
    dx, dy = points[:, 0] - ell.cx, points[:, 1] - ell.cy
    x = ca * dx + sa * dy
    y = -sa * dx + ca * dy
    rho = np.sqrt((x / ell.semi_major) ** 2 + (y / ell.semi_minor) ** 2)
    # Radial scale at each point's direction: distance from the centre to the boundary along that ray.
    r_boundary = np.hypot(x, y) / np.maximum(rho, 1e-12)
    return np.asarray((1.0 - rho) * r_boundary, dtype=float)


def _fit_ellipse(points: NDArray[np.float64], min_points: int) -> Ellipse | None:
    if len(points) < max(min_points, 5):
        return None
    try:
        rect = cv2.fitEllipse(points.astype(np.float32))
    except cv2.error:
        return None
    ell = Ellipse.from_cv2(rect)
    if not (
        np.isfinite(ell.semi_major) and ell.semi_minor > 0.5 and np.isfinite(ell.cx) and np.isfinite(ell.cy)
    ):
        return None
    return ell


def _fit_trimmed(
    edges: NDArray[np.float64], params: SegmentationParams
) -> tuple[NDArray[np.float64], Ellipse | None]:
    """Ellipse fit, then drop points far inside (occluder edges) or outside (stems) and refit."""
    ell = _fit_ellipse(edges, params.min_fit_points)
    for _ in range(params.trim_iterations):
        if ell is None:
            break
        inset = ellipse_inset_px(ell, edges)
        inner = (inset > params.trim_px) | (inset < -params.trim_outside_px)
        if not inner.any() or len(edges) - int(inner.sum()) < params.min_fit_points:
            break
        edges = edges[~inner]
        ell = _fit_ellipse(edges, params.min_fit_points)
    return edges, ell


def _mergeable(a: Blob, b: Blob, params: SegmentationParams) -> bool:
    if a.stage != b.stage or a.ellipse is None or b.ellipse is None or a.cluster_size > 1 or b.cluster_size > 1:
        return False
    ra, rb = a.radius_px, b.radius_px
    r = max(ra, rb)
    d = float(np.hypot(a.ellipse.cx - b.ellipse.cx, a.ellipse.cy - b.ellipse.cy))
    return d < params.merge_centre_frac * r and abs(ra - rb) < params.merge_radius_frac * r


def _mergeable_by_fit(a: Blob, b: Blob, params: SegmentationParams) -> bool:
    """Parts of one outline that their own fits do not reveal: near, and one round, tight joint fit."""
    if a.stage != b.stage or a.ellipse is None or b.ellipse is None or a.cluster_size > 1 or b.cluster_size > 1:
        return False
    (ax, ay, aw, ah), (bx, by, bw, bh) = a.bbox, b.bbox
    gap = max(bx - (ax + aw), ax - (bx + bw), by - (ay + ah), ay - (by + bh), 0)
    if gap > params.merge_gap_frac * max(a.radius_px, b.radius_px):
        return False
    points = np.concatenate([a.edge_uv, b.edge_uv])
    kept, ell = _fit_trimmed(points, params)
    if ell is None or len(kept) < params.merge_fit_min_kept * len(points):
        return False
    if ell.semi_major > params.merge_fit_max_axis_ratio * ell.semi_minor:
        return False
    radius = _mean_radius(ell)
    rms = float(np.sqrt(np.mean(ellipse_inset_px(ell, kept) ** 2)))
    return rms <= params.merge_fit_max_rms * radius


def _merge_pair(a: Blob, b: Blob, rgb: NDArray[np.uint8], params: SegmentationParams) -> Blob | None:
    """One blob from two parts of the same outline (split by a thin occluder), refitted."""
    edges, ell = _fit_trimmed(np.concatenate([a.edge_uv, b.edge_uv]), params)
    if ell is None:
        return None
    x0 = min(a.mask_origin[0], b.mask_origin[0])
    y0 = min(a.mask_origin[1], b.mask_origin[1])
    x1 = max(a.mask_origin[0] + a.mask.shape[1], b.mask_origin[0] + b.mask.shape[1])
    y1 = max(a.mask_origin[1] + a.mask.shape[0], b.mask_origin[1] + b.mask.shape[0])
    mask = np.zeros((y1 - y0, x1 - x0), dtype=bool)
    for p in (a, b):
        ox, oy = p.mask_origin[0] - x0, p.mask_origin[1] - y0
        mask[oy : oy + p.mask.shape[0], ox : ox + p.mask.shape[1]] |= p.mask
    area = a.area_px + b.area_px
    wa, wb = a.area_px / area, b.area_px / area
    hue_vec = wa * np.exp(1j * np.deg2rad(2 * a.mean_hue)) + wb * np.exp(1j * np.deg2rad(2 * b.mean_hue))
    bx0, by0 = min(a.bbox[0], b.bbox[0]), min(a.bbox[1], b.bbox[1])
    bx1 = max(a.bbox[0] + a.bbox[2], b.bbox[0] + b.bbox[2])
    by1 = max(a.bbox[1] + a.bbox[3], b.bbox[1] + b.bbox[3])
    return Blob(
        label=min(a.label, b.label),
        stage=a.stage,
        ripeness=wa * a.ripeness + wb * b.ripeness,
        mean_hue=float(np.mod(np.rad2deg(np.angle(hue_vec)) / 2.0, 180.0)),
        area_px=area,
        centroid_uv=(
            wa * a.centroid_uv[0] + wb * b.centroid_uv[0],
            wa * a.centroid_uv[1] + wb * b.centroid_uv[1],
        ),
        bbox=(bx0, by0, bx1 - bx0, by1 - by0),
        contour=np.concatenate([a.contour, b.contour]),
        edge_uv=edges,
        n_edge_total=a.n_edge_total + b.n_edge_total,
        ellipse=ell,
        visibility=float(min(1.0, area / ell.area)),
        solidity=min(a.solidity, b.solidity),
        edge_contrast=edge_contrast(rgb, edges),
        touches_border=a.touches_border or b.touches_border,
        mask=mask,
        mask_origin=(x0, y0),
        stage_fractions=tuple(  # type: ignore[arg-type]
            float(wa * fa + wb * fb) for fa, fb in zip(a.stage_fractions, b.stage_fractions)
        ),
    )


def _merge_split_blobs(blobs: list[Blob], rgb: NDArray[np.uint8], params: SegmentationParams) -> list[Blob]:
    """Merge pairs of blobs that are parts of one fruit outline; at most len(blobs) merges."""
    def first_mergeable(out: list[Blob]) -> tuple[int, int, bool] | None:
        """(i, j, merged by the joint fit) of the first mergeable pair, or None."""
        for i in range(len(out)):
            for j in range(i + 1, len(out)):
                if _mergeable(out[i], out[j], params):
                    return i, j, False
                if params.merge_by_fit and _mergeable_by_fit(out[i], out[j], params):
                    return i, j, True
        return None

    out = list(blobs)
    for _ in range(len(blobs)):
        found = first_mergeable(out)
        if found is None:
            break
        i, j, by_fit = found
        a, b = out[i], out[j]
        merged = _merge_pair(a, b, rgb, params)
        if merged is None:
            break
        if by_fit or a.parts or b.parts:
            merged = replace(merged, parts=(a.parts or (a,)) + (b.parts or (b,)))
        out[i] = merged
        del out[j]
    return out


_HUE_ANGLE = np.arange(180) * (np.pi / 90.0)


def _circular_mean_hue(hist: NDArray[np.float64]) -> float:
    """Circular mean (OpenCV hue units, 0..180) of a 180-bin hue histogram."""
    m = float(np.arctan2(hist @ np.sin(_HUE_ANGLE), hist @ np.cos(_HUE_ANGLE)))
    return float(np.mod(m * 90.0 / np.pi, 180.0))


def segment(image_rgb: NDArray[np.uint8], params: SegmentationParams) -> Segmentation:
    """Find fruit blobs in an RGB image. Deterministic: ordered by decreasing area, then position."""
    img = np.asarray(image_rgb)
    if img.ndim != 3 or img.shape[2] != 3 or img.dtype != np.uint8:
        raise SegmentationError(f"expected an (H, W, 3) uint8 RGB image, got shape {img.shape} {img.dtype}")
    height, width = img.shape[:2]
    sc = params.detect_scale
    small = (
        img if sc == 1 else _u8(cv2.resize(img, (width // sc, height // sc), interpolation=cv2.INTER_NEAREST))
    )
    med = _u8(cv2.medianBlur(small, params.median_ksize)) if params.median_ksize > 1 else small
    hsv = _u8(cv2.cvtColor(med, cv2.COLOR_RGB2HSV))
    bid = classify_bands(hsv, params.bands)
    green = [i for i, b in enumerate(params.bands) if b.stage == UNRIPE]
    other = [i for i, b in enumerate(params.bands) if b.stage != UNRIPE]
    groups = [g for g in ((other, green) if params.separate_green else (other + green,)) if g]
    lut = _score_lut(params)
    fruit = np.zeros(hsv.shape[:2], dtype=np.uint8)
    cand: list[tuple[float, int, int, int, int]] = []
    group_contours: list[list[NDArray[np.int32]]] = []
    for gi, group in enumerate(groups):
        mask = _u8(cv2.LUT(bid, _member_lut(frozenset(i + 1 for i in group))))
        if params.open_px > 1:
            mask = _u8(cv2.morphologyEx(mask, cv2.MORPH_OPEN, _kernel(params.open_px)))
        if params.close_px > 1:
            mask = _u8(cv2.morphologyEx(mask, cv2.MORPH_CLOSE, _kernel(params.close_px)))
        cv2.bitwise_or(fruit, mask, dst=fruit)
        # Outer contours = 8-connected components with their holes filled (cheaper than labelling).
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        group_contours.append([np.asarray(c, dtype=np.int32) * sc for c in contours])
        for k, c in enumerate(contours):
            area = cv2.contourArea(c)  # polygon through boundary pixel centres: below the pixel count
            if (area + 0.5 * len(c)) * sc * sc >= params.min_area_px:
                x, y, _, _ = cv2.boundingRect(c)
                cand.append((-area, y, x, gi, k))
    cand.sort()
    blobs: list[Blob] = []
    n_contours = sum(len(c) for c in group_contours)
    for _, _, _, gi, k in cand:
        if len(blobs) >= params.max_blobs:
            break
        sub = tuple(params.bands[i] for i in groups[gi])
        masks = (
            [_u8(np.where(bid == i + 1, 255, 0)) for i in groups[gi]]
            if params.raw_edge_margin_px <= 0
            else []
        )
        for blob in _describe_blobs(
            group_contours[gi][k], (height, width), sub, masks, hsv, img, lut, params
        ):
            if len(blobs) < params.max_blobs and not any(_same_region(blob, b) for b in blobs):
                blobs.append(blob)
    # Stable: only the fruit of split clusters move (they are smaller than the region they came from).
    blobs.sort(key=lambda b: -b.area_px)
    blobs = [replace(b, label=i) for i, b in enumerate(blobs)]
    blobs = _merge_split_blobs(blobs, img, params)
    return Segmentation(blobs=tuple(blobs), fruit_mask=fruit, n_candidates=n_contours)


def _same_region(a: Blob, b: Blob) -> bool:
    """The same pixels found twice (neighbouring low-resolution blobs share a full-resolution region)."""
    return a.mask_origin == b.mask_origin and a.area_px == b.area_px and a.centroid_uv == b.centroid_uv


def _describe_blobs(
    contour: NDArray[np.int32],
    shape_hw: tuple[int, int],
    bands: tuple[HueBand, ...],
    band_masks: list[NDArray[np.uint8]],
    hsv: NDArray[np.uint8],
    raw_rgb: NDArray[np.uint8],
    lut: NDArray[np.float64],
    params: SegmentationParams,
) -> list[Blob]:
    height, width = shape_hw
    x, y, w, h = cv2.boundingRect(contour)
    # ROI larger than the bbox where the image allows, so that every visible edge has a crack.
    sc = params.detect_scale
    mg = 1 + params.raw_edge_margin_px + sc
    x0, y0 = max(x - mg, 0), max(y - mg, 0)
    x1, y1 = min(x + w + mg, width), min(y + h + mg, height)
    comp = np.zeros((y1 - y0, x1 - x0), dtype=np.uint8)
    cv2.drawContours(comp, [contour], -1, 1, thickness=cv2.FILLED, offset=(-x0, -y0))
    if params.raw_edge_margin_px > 0:
        # The median filter and the opening round the corners where an occluder meets the outline; take
        # the outline from the unfiltered pixels near the filtered blob instead.
        roi_hsv = _u8(cv2.cvtColor(np.ascontiguousarray(raw_rgb[y0:y1, x0:x1]), cv2.COLOR_RGB2HSV))
        roi_masks = [band.mask(roi_hsv) for band in bands]
        near = _u8(cv2.dilate(comp, _kernel(2 * (params.raw_edge_margin_px + sc) + 1)))
        shape = np.zeros_like(comp)
        for bm in roi_masks:
            shape |= (bm > 0).astype(np.uint8)
        shape &= near
    else:
        roi_hsv = hsv[y0:y1, x0:x1]
        roi_masks = [bm[y0:y1, x0:x1] for bm in band_masks]
        shape = comp
    contours, _ = cv2.findContours(shape, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out: list[Blob] = []
    # Several full-resolution parts (a stem splits what the low-resolution mask joined): one blob each.
    for outer in sorted(contours, key=cv2.contourArea, reverse=True):
        b = _describe_part(
            np.asarray(outer, dtype=np.int32),
            (x0, y0),
            comp.shape,
            bands,
            roi_hsv,
            roi_masks,
            raw_rgb,
            lut,
            params,
            shape_hw,
        )
        out.extend(b)
    return out


def _pixel_stats(
    inside: NDArray[np.bool_],
    bands: tuple[HueBand, ...],
    roi_hsv: NDArray[np.uint8],
    roi_masks: list[NDArray[np.uint8]],
    lut: NDArray[np.float64],
) -> tuple[int, NDArray[np.float64], float, float] | None:
    """(stage, stage fractions, ripeness, mean hue) of the pixels in `inside`; None if no band matches."""
    # Per-pixel stage inside the blob: the first band that matches wins.
    free = inside.copy()
    counts = np.zeros(3)
    for band, bm in zip(bands, roi_masks):
        hit = free & (bm > 0)
        counts[band.stage] += np.count_nonzero(hit)
        free &= ~hit
    if counts.sum() <= 0:
        return None
    fractions = counts / counts.sum()
    stage = int(np.argmax(counts))  # ties -> the less ripe stage (argmax takes the first)
    hist = np.bincount(roi_hsv[:, :, 0][inside & ~free], minlength=180)[:180].astype(float)
    return stage, fractions, float(hist @ lut / hist.sum()), _circular_mean_hue(hist)


def _describe_part(
    outer: NDArray[np.int32],
    origin: tuple[int, int],
    roi_shape: tuple[int, ...],
    bands: tuple[HueBand, ...],
    roi_hsv: NDArray[np.uint8],
    roi_masks: list[NDArray[np.uint8]],
    raw_rgb: NDArray[np.uint8],
    lut: NDArray[np.float64],
    params: SegmentationParams,
    shape_hw: tuple[int, int],
) -> list[Blob]:
    """The fruit blob of one outer contour: none (gated), one, or one per fruit of a split cluster."""
    height, width = shape_hw
    x0, y0 = origin
    if cv2.contourArea(outer) + 0.5 * len(outer) < params.min_area_px:
        return []
    filled = np.zeros(roi_shape[:2], dtype=np.uint8)
    cv2.drawContours(filled, [outer], -1, 1, thickness=cv2.FILLED)
    inside = filled.astype(bool)
    area = int(inside.sum())
    if area < params.min_area_px:
        return []
    stats = _pixel_stats(inside, bands, roi_hsv, roi_masks, lut)
    if stats is None:
        return []
    stage, fractions, ripeness, mean_hue = stats
    hull_area = float(cv2.contourArea(cv2.convexHull(outer)))
    solidity = float(area / hull_area) if hull_area > 0 else 0.0
    all_edges = crack_points(inside, (x0, y0))
    radius_px = float(np.sqrt(max(hull_area, area) / np.pi))
    edges = select_fruit_edges(all_edges, radius_px, params)
    n_selected = len(edges)
    edges, ell = _fit_trimmed(edges, params)
    if ell is None:  # too little clean arc: fall back to every edge point
        edges = all_edges
        ell = _fit_ellipse(edges, params.min_fit_points)
    if params.split_clusters and _suspicious_fit(ell, edges, n_selected, solidity, params) and _thick(filled, params):
        hidden, image_hw = None, None
        if params.split_hidden_other_groups:
            hidden, image_hw = _other_groups_mask(roi_hsv, bands, params), shape_hw
        circles = split_circles(
            drop_chord_edges(all_edges, radius_px, params), inside, (x0, y0), params, hidden, image_hw
        )
        if len(circles) > 1:
            return _cluster_blobs(
                circles, all_edges, inside, origin, bands, roi_hsv, roi_masks, raw_rgb, lut, params, shape_hw
            )
        if len(circles) == 1 and params.split_single_outline:
            ell, edges = circles[0]  # one fruit, whose outline passed the fruit tests the ellipse fit failed
    visibility = float(min(1.0, area / ell.area)) if ell is not None and ell.area > 0 else float("nan")
    contrast = edge_contrast(raw_rgb, edges)
    if stage == UNRIPE:
        if (
            ell is None
            or contrast < params.unripe_min_edge_contrast
            or len(edges) < params.unripe_min_outline_fraction * len(all_edges)
        ):
            return []
        ratio = ell.semi_major / ell.semi_minor
        rms = float(np.sqrt(np.mean(ellipse_inset_px(ell, edges) ** 2))) / np.sqrt(
            ell.semi_major * ell.semi_minor
        )
        if (
            solidity < params.unripe_min_solidity
            or ratio > params.unripe_max_axis_ratio
            or rms > params.unripe_max_fit_rms
        ):
            return []  # foliage-like green shape
    mom = cv2.moments(filled, binaryImage=True)
    centroid = (mom["m10"] / mom["m00"] + x0, mom["m01"] / mom["m00"] + y0)
    bx, by, bw, bh = cv2.boundingRect(outer)
    x, y, w, h = bx + x0, by + y0, bw, bh
    touches = x == 0 or y == 0 or x + w >= width or y + h >= height
    return [
        Blob(
            label=0,  # set by segment() to the blob's index
            stage=stage,
            ripeness=ripeness,
            mean_hue=mean_hue,
            area_px=area,
            centroid_uv=(float(centroid[0]), float(centroid[1])),
            bbox=(x, y, w, h),
            contour=(outer.reshape(-1, 2) + np.array([x0, y0])).astype(np.int32),
            edge_uv=edges,
            n_edge_total=len(all_edges),
            ellipse=ell,
            visibility=visibility,
            solidity=solidity,
            edge_contrast=contrast,
            touches_border=bool(touches),
            mask=inside,
            mask_origin=(x0, y0),
            stage_fractions=(float(fractions[0]), float(fractions[1]), float(fractions[2])),
        )
    ]


# --- Cluster splitting -------------------------------------------------------------------------------------
# Overlapping fruit of one colour group form one connected blob. Its outline is the union of the visible
# arcs of each fruit, so RANSAC circle fits on the outline crack points find them one at a time: the circle
# with the most inliers whose disc lies inside the blob (the least occluded fruit, usually the front one),
# then the same on the outline that is left. A leaf's chord or a dent cannot pass as a further fruit: too
# little arc, or a disc outside the blob. Fewer than two fruit found: the blob is left as it was.

_ARC_BINS = 36


def _suspicious_fit(
    ell: Ellipse | None, edges: NDArray[np.float64], n_selected: int, solidity: float, params: SegmentationParams
) -> bool:
    """True when one ellipse is an implausible model of the blob: elongated, a rough fit, the trimming
    dropped much of the hull outline (`edges` kept of `n_selected`), or not solid."""
    if ell is None or solidity < params.split_max_solidity:
        return True
    if len(edges) < params.split_min_kept_frac * n_selected:
        return True
    if ell.semi_major > params.split_min_axis_ratio * ell.semi_minor:
        return True
    r = float(np.sqrt(ell.semi_major * ell.semi_minor))
    rms = float(np.sqrt(np.mean(ellipse_inset_px(ell, edges) ** 2))) if len(edges) else 0.0
    return rms > params.split_min_fit_rms * r


def _mean_radius(ell: Ellipse) -> float:
    return float(np.sqrt(ell.semi_major * ell.semi_minor))


def _thick(filled: NDArray[np.uint8], params: SegmentationParams) -> bool:
    """Whether the blob holds a disc of radius split_min_radius_px (thin shapes such as stems never split)."""
    dist = cv2.distanceTransform(np.pad(filled, 1), cv2.DIST_L2, 3)
    return float(dist.max()) >= params.split_min_radius_px


def _circles_through(
    a: NDArray[np.float64], b: NDArray[np.float64], c: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Circumcircles (K, 3: cx, cy, r) of point triples (K, 2) each; NaN rows for (near) collinear triples."""
    bx, by = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    cx, cy = c[:, 0] - a[:, 0], c[:, 1] - a[:, 1]
    d = 2.0 * (bx * cy - by * cx)
    d = np.where(np.abs(d) > 1e-9, d, np.nan)
    b2, c2 = bx * bx + by * by, cx * cx + cy * cy
    ux = (cy * b2 - by * c2) / d
    uy = (bx * c2 - cx * b2) / d
    return np.stack([ux + a[:, 0], uy + a[:, 1], np.hypot(ux, uy)], axis=1)


def fit_circle(
    points: NDArray[np.float64], weights: NDArray[np.float64] | None = None
) -> tuple[float, float, float] | None:
    """Algebraic (optionally weighted) least-squares circle (Kasa) through (N, 2) points: (cx, cy, r), None
    if degenerate."""
    if len(points) < 3:
        return None
    m = points.mean(axis=0)
    p = points - m
    a = np.column_stack([p, np.ones(len(p))])
    b = (p**2).sum(axis=1)
    if weights is not None:
        sw = np.sqrt(weights)
        a, b = a * sw[:, None], b * sw
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = 0.5 * sol[0], 0.5 * sol[1]
    r2 = sol[2] + cx * cx + cy * cy
    if not np.isfinite(r2) or r2 <= 0:
        return None
    return float(cx + m[0]), float(cy + m[1]), float(np.sqrt(r2))


def _arc_fraction(points: NDArray[np.float64], cx: float, cy: float) -> float:
    """Fraction of 10 degree bins around (cx, cy) that hold at least one point."""
    if len(points) == 0:
        return 0.0
    ang = np.arctan2(points[:, 1] - cy, points[:, 0] - cx)
    bins = np.floor((ang + np.pi) * (_ARC_BINS / (2.0 * np.pi))).astype(int) % _ARC_BINS
    return float(np.count_nonzero(np.bincount(bins, minlength=_ARC_BINS)) / _ARC_BINS)


# Fixed sample pattern of the unit disc: the centre and 4 rings of 8..32 points at equal-area radii.
_DISC_PATTERN = np.concatenate(
    [np.zeros((1, 2))]
    + [
        np.sqrt((k + 0.5) / 4.0)
        * np.stack(
            [
                np.cos(np.arange(8 * (k + 1)) * 2 * np.pi / (8 * (k + 1))),
                np.sin(np.arange(8 * (k + 1)) * 2 * np.pi / (8 * (k + 1))),
            ],
            axis=1,
        )
        for k in range(4)
    ]
)


def _disc_samples(ell: Ellipse) -> NDArray[np.float64]:
    """The fixed disc pattern mapped into an ellipse (image px)."""
    ca, sa = np.cos(ell.angle_rad), np.sin(ell.angle_rad)
    x = _DISC_PATTERN[:, 0] * ell.semi_major
    y = _DISC_PATTERN[:, 1] * ell.semi_minor
    return np.stack([ell.cx + ca * x - sa * y, ell.cy + sa * x + ca * y], axis=1)


def _on_mask(points: NDArray[np.float64], inside: NDArray[np.bool_], origin: tuple[int, int]) -> NDArray[np.bool_]:
    """Whether each image point (u, v) falls on a True pixel of the ROI mask at origin."""
    u = np.rint(points[:, 0] - origin[0]).astype(int)
    v = np.rint(points[:, 1] - origin[1]).astype(int)
    ok = (u >= 0) & (v >= 0) & (u < inside.shape[1]) & (v < inside.shape[0])
    hit = np.zeros(len(points), dtype=bool)
    hit[ok] = inside[v[ok], u[ok]]
    return hit


def _other_groups_mask(
    roi_hsv: NDArray[np.uint8], bands: tuple[HueBand, ...], params: SegmentationParams
) -> NDArray[np.bool_] | None:
    """Pixels of the ROI in a colour band of another group than `bands` (None if there is none)."""
    others = [b for b in params.bands if b not in bands]
    if not others:
        return None
    mask = np.zeros(roi_hsv.shape[:2], dtype=bool)
    for band in others:
        mask |= band.mask(roi_hsv) > 0
    return mask


def _off_image(points: NDArray[np.float64], image_hw: tuple[int, int]) -> NDArray[np.bool_]:
    """Whether each image point (u, v) lies outside an image of (height, width) pixels."""
    u, v = np.rint(points[:, 0]), np.rint(points[:, 1])
    return np.asarray((u < 0) | (v < 0) | (u >= image_hw[1]) | (v >= image_hw[0]), dtype=bool)


def _fit_shaped(points: NDArray[np.float64], shape: Ellipse) -> Ellipse | None:
    """Least-squares ellipse with the axis ratio and angle of `shape` (a circle fit in its normalised frame)."""
    ca, sa = np.cos(shape.angle_rad), np.sin(shape.angle_rad)
    ratio = shape.semi_major / shape.semi_minor
    x = (ca * points[:, 0] + sa * points[:, 1]) / ratio
    y = -sa * points[:, 0] + ca * points[:, 1]
    fit = fit_circle(np.stack([x, y], axis=1))
    if fit is None:
        return None
    xc, yc, r = fit[0] * ratio, fit[1], fit[2]
    return Ellipse(ca * xc - sa * yc, sa * xc + ca * yc, r * ratio, r, shape.angle_rad)


def _refine_fruit(
    points: NDArray[np.float64],
    cx: float,
    cy: float,
    r: float,
    shape: Ellipse | None,
    params: SegmentationParams,
) -> tuple[Ellipse, NDArray[np.bool_]]:
    """Circle hypothesis -> least-squares circle on its inliers, then an ellipse: free on a long enough arc
    (a spheroid, or a sphere off the optical axis, projects to a slightly elongated ellipse) while it stays
    near-circular, else with the axis ratio and angle of `shape` (the cluster's best-seen fruit) if given.
    Returns (model, inlier mask over points)."""

    def tol(radius: float) -> float:  # circle inliers: slack for that elongation, at most twice the ellipse's
        return float(np.clip(params.split_hypothesis_frac * radius, params.split_inlier_px, 2 * params.split_inlier_px))

    res = np.abs(np.hypot(points[:, 0] - cx, points[:, 1] - cy) - r)
    inl = res <= tol(r)
    for strict in (False, True, True):  # then down-weight what is left of a neighbour's outline (Cauchy)
        w = 1.0 / (1.0 + (res[inl] / params.split_inlier_px) ** 2) if strict else None
        fit = fit_circle(points[inl], w)
        if fit is None:
            break
        cx, cy, r = fit
        res = np.abs(np.hypot(points[:, 0] - cx, points[:, 1] - cy) - r)
        inl = res <= (params.split_inlier_px if strict else tol(r))
    ell = Ellipse(cx, cy, r, r, 0.0)
    free = _arc_fraction(points[inl], cx, cy) * 360.0 >= params.split_ellipse_arc_deg
    if not free and shape is None:
        return ell, inl
    n_best, gain = int(inl.sum()), params.split_ellipse_gain  # an ellipse must explain more than the circle
    for _ in range(2):
        if free or shape is None:
            e = _fit_ellipse(points[inl], params.min_fit_points)
        else:
            e = _fit_shaped(points[inl], shape)
        if e is None or e.semi_major > params.split_max_axis_ratio * e.semi_minor:
            break
        inl_e = np.abs(ellipse_inset_px(e, points)) <= params.split_inlier_px
        if inl_e.sum() < gain * n_best:
            break
        ell, inl, n_best, gain = e, inl_e, int(inl_e.sum()), 1.0
    return ell, inl


def _ransac_fruit(
    points: NDArray[np.float64],
    inside: NDArray[np.bool_],
    origin: tuple[int, int],
    hidden: NDArray[np.bool_] | None,
    image_hw: tuple[int, int] | None,
    taken: list[Ellipse],
    r_lo: float,
    r_hi: float,
    rng: np.random.Generator,
    params: SegmentationParams,
) -> tuple[Ellipse, NDArray[np.bool_]] | None:
    """Best fruit outline (ellipse, inlier mask over points) among RANSAC circles that pass the fruit
    tests (radius, arc, inlier density, disc inside the blob and not mostly inside `taken` fruit). Disc
    samples on `hidden` (ROI mask: another group's fruit) or off the image (image_hw) may be hidden: they
    count towards the inside fraction."""
    n = len(points)
    if n < max(params.min_fit_points, 3):
        return None
    idx = rng.integers(0, n, size=(params.split_samples, 3))
    circ = _circles_through(points[idx[:, 0]], points[idx[:, 1]], points[idx[:, 2]])
    circ = circ[np.isfinite(circ).all(axis=1) & (circ[:, 2] >= r_lo) & (circ[:, 2] <= r_hi)]
    if len(circ) == 0:
        return None
    p32, c32 = points.astype(np.float32), circ.astype(np.float32)
    dist = np.abs(np.hypot(p32[None, :, 0] - c32[:, 0:1], p32[None, :, 1] - c32[:, 1:2]) - c32[:, 2:3])
    tol = np.maximum(params.split_inlier_px, params.split_hypothesis_frac * c32[:, 2:3])
    score = (dist <= tol).sum(axis=1)
    # Best hypotheses first (ties by sample order: deterministic); refine each, keep the first that passes;
    # hypotheses near one already refined are skipped (they refine to the same outline).
    tried: list[NDArray[np.float64]] = []
    for k in np.argsort(-score, kind="stable"):
        if score[k] < params.min_fit_points or len(tried) >= params.split_refine:
            break
        c = circ[k]
        if any(np.hypot(c[0] - t[0], c[1] - t[1]) < 0.2 * t[2] and abs(c[2] - t[2]) < 0.2 * t[2] for t in tried):
            continue
        tried.append(c)
        ell, inl = _refine_fruit(points, float(c[0]), float(c[1]), float(c[2]), taken[0] if taken else None, params)
        r = float(np.sqrt(ell.semi_major * ell.semi_minor))
        n_in = int(inl.sum())
        if not (r_lo <= r <= r_hi) or n_in < params.min_fit_points:
            continue
        arc = _arc_fraction(points[inl], ell.cx, ell.cy)
        expected = 8.0 * r * arc  # crack points per px of outline: 4 / pi on average
        if arc * 360.0 < params.split_min_arc_deg or n_in < params.split_min_density * expected:
            continue
        if any(
            np.hypot(ell.cx - t.cx, ell.cy - t.cy) < params.split_min_separation * max(r, _mean_radius(t))
            for t in taken
        ):
            continue  # (nearly) concentric with a fruit already found: the same fruit fitted again
        samples = _disc_samples(ell)
        free = np.ones(len(samples), dtype=bool)
        for t in taken:
            free &= ellipse_inset_px(t, samples) < 0.0
        in_blob = _on_mask(samples, inside, origin)
        on = in_blob
        if hidden is not None:
            on = on | _on_mask(samples, hidden, origin)
        if image_hw is not None:
            on = on | _off_image(samples, image_hw)
        min_inside = params.split_min_inside if taken else params.split_min_inside_first
        if on.mean() < min_inside or (in_blob & free).mean() < params.split_min_own:
            continue
        return ell, inl
    return None


def split_circles(
    outline: NDArray[np.float64],
    inside: NDArray[np.bool_],
    origin: tuple[int, int],
    params: SegmentationParams,
    hidden: NDArray[np.bool_] | None = None,
    image_hw: tuple[int, int] | None = None,
) -> list[tuple[Ellipse, NDArray[np.float64]]]:
    """Fruit outlines (near-circular ellipse, inlier outline points) of a cluster blob, least occluded first.

    `outline` are the blob's crack points (image px), `inside` its filled mask in the ROI at `origin`.
    Each found fruit's inliers and the outline inside it are removed before the next fit; at most
    params.split_max_fruit fruit. The result is empty unless the fruit found cover split_min_cover of the
    blob. Deterministic (RNG seeded with params.split_seed). `hidden` (ROI mask, pixels of another colour
    group) and `image_hw` (the image size), if given, mark where a fruit's disc may be hidden (see
    _ransac_fruit); the caller passes them when params.split_hidden_other_groups is set.
    """
    rng = np.random.default_rng(params.split_seed)
    area = int(inside.sum())
    vv, uu = np.nonzero(inside)
    if params.split_max_radius_frac > 0 and len(vv) >= 3:
        _, r_enc = cv2.minEnclosingCircle(np.stack([uu, vv], axis=1).astype(np.float32))
        r_hi = params.split_max_radius_frac * max(float(r_enc) + 0.5, float(np.sqrt(area / np.pi)))
    else:
        r_hi = 1.05 * float(np.sqrt(area / np.pi))
    r_lo = params.split_min_radius_px
    out: list[tuple[Ellipse, NDArray[np.float64]]] = []
    pts = outline
    for _ in range(params.split_max_fruit):
        if len(pts) < params.split_min_density * 8.0 * r_lo * params.split_min_arc_deg / 360.0:
            break  # too little outline left for another fruit's arc
        found = _ransac_fruit(pts, inside, origin, hidden, image_hw, [e for e, _ in out], r_lo, r_hi, rng, params)
        if found is None:
            break
        ell, inl = found
        out.append((ell, pts[inl]))
        if len(out) == 1:
            r = float(np.sqrt(ell.semi_major * ell.semi_minor))
            r_lo = max(r_lo, r / params.split_max_radius_ratio)
            r_hi = min(r_hi, r * params.split_max_radius_ratio)
        pts = pts[~inl & (ellipse_inset_px(ell, pts) < -params.split_inlier_px)]
    if len(out) < 2:
        return out
    pix = np.stack([uu + origin[0], vv + origin[1]], axis=1).astype(float)
    covered = np.zeros(len(pix), dtype=bool)
    for ell, _ in out:
        covered |= ellipse_inset_px(ell, pix) >= -0.5
    return out if covered.mean() >= params.split_min_cover else []


def _cluster_blobs(
    fruit: list[tuple[Ellipse, NDArray[np.float64]]],
    outline: NDArray[np.float64],
    inside: NDArray[np.bool_],
    origin: tuple[int, int],
    bands: tuple[HueBand, ...],
    roi_hsv: NDArray[np.uint8],
    roi_masks: list[NDArray[np.uint8]],
    raw_rgb: NDArray[np.uint8],
    lut: NDArray[np.float64],
    params: SegmentationParams,
    shape_hw: tuple[int, int],
) -> list[Blob]:
    """One Blob per fruit outline (in the given order): the blob pixels inside it (overlaps: see
    split_front_area_ratio)."""
    height, width = shape_hw
    x0, y0 = origin
    vv, uu = np.nonzero(inside)
    pix = np.stack([uu + x0, vv + y0], axis=1).astype(float)
    order: list[int] = []
    for k in range(len(fruit)):  # in detection order, but behind any fruit clearly smaller than itself
        r = fruit[k][0].area
        pos = next((i for i, j in enumerate(order) if r > params.split_front_area_ratio * fruit[j][0].area), len(order))
        order.insert(pos, k)
    owner = np.full(len(pix), -1)
    for k in order:
        owner[(owner < 0) & (ellipse_inset_px(fruit[k][0], pix) >= -0.5)] = k
    out: list[Blob] = []
    for k, (ell, edges) in enumerate(fruit):
        sel = owner == k
        own = np.zeros_like(inside)
        own[vv[sel], uu[sel]] = True
        area = int(sel.sum())
        if area < params.min_area_px:
            continue
        stats = _pixel_stats(own, bands, roi_hsv, roi_masks, lut)
        if stats is None:
            continue
        stage, fractions, ripeness, mean_hue = stats
        contrast = edge_contrast(raw_rgb, edges)
        if stage == UNRIPE and contrast < params.unripe_min_edge_contrast:
            continue
        own_u8 = own.astype(np.uint8)
        contours, _ = cv2.findContours(own_u8, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        outer = max(contours, key=cv2.contourArea)
        hull_area = float(cv2.contourArea(cv2.convexHull(outer)))
        mom = cv2.moments(own_u8, binaryImage=True)
        bx, by, bw, bh = cv2.boundingRect(own_u8)
        x, y = bx + x0, by + y0
        n_near = int(np.count_nonzero(ellipse_inset_px(ell, outline) >= -params.split_inlier_px))
        out.append(
            Blob(
                label=0,
                stage=stage,
                ripeness=ripeness,
                mean_hue=mean_hue,
                area_px=area,
                centroid_uv=(mom["m10"] / mom["m00"] + x0, mom["m01"] / mom["m00"] + y0),
                bbox=(x, y, bw, bh),
                contour=(outer.reshape(-1, 2) + np.array([x0, y0])).astype(np.int32),
                edge_uv=edges,
                n_edge_total=max(n_near, len(edges)),
                ellipse=ell,
                visibility=float(min(1.0, area / ell.area)),
                solidity=float(area / hull_area) if hull_area > 0 else 0.0,
                edge_contrast=contrast,
                touches_border=bool(x == 0 or y == 0 or x + bw >= width or y + bh >= height),
                mask=own,
                mask_origin=(x0, y0),
                stage_fractions=(float(fractions[0]), float(fractions[1]), float(fractions[2])),
                cluster_size=len(fruit),
            )
        )
    return out


_STAGE_BGR = {UNRIPE: (0, 200, 0), TURNING: (0, 165, 255), RIPE: (0, 0, 255)}


def draw_blobs(
    image_rgb: NDArray[np.uint8], blobs: tuple[Blob, ...] | list[Blob], labels: list[str] | None = None
) -> NDArray[np.uint8]:
    """Annotated copy of an RGB image: contours, fitted ellipses, centres and optional text per blob."""
    out = np.ascontiguousarray(image_rgb[:, :, ::-1].copy())  # draw in BGR, return RGB
    for i, b in enumerate(blobs):
        colour = _STAGE_BGR.get(b.stage, (255, 255, 255))
        cv2.polylines(out, [b.contour.reshape(-1, 1, 2)], True, (255, 255, 255), 1)
        if b.ellipse is not None:
            e = b.ellipse
            cv2.ellipse(
                out,
                ((e.cx, e.cy), (2 * e.semi_major, 2 * e.semi_minor), float(np.rad2deg(e.angle_rad))),
                colour,
                2,
            )
        cu, cv_ = b.center_uv
        cv2.drawMarker(out, (int(round(cu)), int(round(cv_))), colour, cv2.MARKER_CROSS, 10, 2)
        text = labels[i] if labels is not None and i < len(labels) else STAGE_NAMES.get(b.stage, "?")
        cv2.putText(out, text, (b.bbox[0], max(12, b.bbox[1] - 4)), cv2.FONT_HERSHEY_SIMPLEX, 0.45, colour, 1)
    return np.ascontiguousarray(out[:, :, ::-1])
