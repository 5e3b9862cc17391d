"""Hand-camera features of the target fruit from pixels, with the shared segmentation (no rclpy).

The blob is found by picker_core.segmentation (Shi's HSV pipeline). Its centre is the projection of the
sphere centre from the viewing cone fitted to the visible edge (picker_core.silhouette): exact off-axis
and still valid when the image border or a leaf cuts the outline (the crack edge points stop at the
border). Area: the fitted outline's area (keeps growing once the fruit overflows the image).
When the fruit covers the whole image (the last centimetres) or its outline cannot be fitted, no
features are returned and `fills_view` tells the loop to finish blind along the optical axis.
Target choice: the blob nearest to the tracked position (previous step), else to the projection of the
global estimate, gated in position and in apparent size (the previous blob's, else the estimate's range
with the diameter prior): in a dense canopy the fruit behind the target are near it in the image but
several times smaller. Never simulator truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from picker_core.camera import PinholeCamera
from picker_core.segmentation import RIPE, TURNING, Blob, SegmentationParams, segment
from picker_core.servo.types import ImageFeatures
from picker_core.silhouette import SilhouetteFitError, fit_view_cone


@dataclass(frozen=True)
class HandFeatureParams:
    segmentation: SegmentationParams = field(default_factory=SegmentationParams)
    stages: tuple[int, ...] = (RIPE, TURNING)  # blobs of these stages can be the target
    # A blob farther than this from the tracked/predicted position is not the target (130 px: a 5 cm global
    # error seen from the preferred pre-position).
    gate_px: float = 130.0
    min_arc_coverage: float = 0.2  # fraction of the outline needed for the cone fit
    # With an expected apparent radius (the estimate's range and the diameter prior), a blob whose radius
    # is off by more than this factor is another fruit (in a dense canopy: the ones behind, 3-10x smaller
    # from the pre-position), and within the gate the cost is distance / gate_px + |ln(r / r_expected)|.
    size_ratio_max: float = 2.5


@dataclass(frozen=True)
class HandObservation:
    """Features of the chosen blob plus what the loop needs to keep tracking it."""

    features: ImageFeatures | None
    n_blobs: int
    range_m: float  # camera -> fruit centre (m) from the cone and the diameter prior; NaN if unknown
    fills_view: bool  # the fruit covers the whole image (no edge left): the final, blind centimetres
    radius_px: float = math.nan  # the chosen blob's apparent radius (px): the size gate of the next image


def _blob_radius_px(b: Blob) -> float:
    if b.ellipse is not None:
        return math.sqrt(b.ellipse.semi_major * b.ellipse.semi_minor)
    return math.sqrt(b.area_px / math.pi)


def _pick_blob(
    blobs: list[Blob],
    anchor: tuple[float, float] | None,
    gate_px: float,
    expected_radius_px: float = math.nan,
    size_ratio_max: float = math.inf,
) -> Blob | None:
    """The target among `blobs`: nearest to `anchor` within gate_px; with an expected radius, only blobs
    of about that size, ranked by distance and size mismatch together. No anchor: the largest blob."""
    if not blobs:
        return None
    if anchor is None:
        return max(blobs, key=lambda b: b.area_px)
    sized = math.isfinite(expected_radius_px) and expected_radius_px > 0
    best, best_cost = None, math.inf
    for b in blobs:
        d = math.hypot(b.center_uv[0] - anchor[0], b.center_uv[1] - anchor[1])
        if d > gate_px:
            continue
        cost = d / gate_px
        if sized:
            mismatch = abs(math.log(max(_blob_radius_px(b), 1e-6) / expected_radius_px))
            if mismatch > math.log(size_ratio_max):
                continue
            cost += mismatch
        if cost < best_cost:
            best, best_cost = b, cost
    return best


def hand_features(
    image_rgb: NDArray[np.uint8],
    camera: PinholeCamera,
    params: HandFeatureParams,
    anchor_uv: tuple[float, float] | None,
    diameter_m: float = math.nan,
    stamp_s: float = math.nan,
    expected_radius_px: float = math.nan,
) -> HandObservation:
    """Segment one hand-camera image and describe the target blob (None when it is not seen).
    `expected_radius_px` (NaN: unknown) is where the target's apparent size is expected to be (see
    expected_radius_px()); it keeps the servo off smaller fruit behind the target."""
    seg = segment(image_rgb, params.segmentation)
    blobs = [b for b in seg.blobs if b.stage in params.stages]
    h, w = image_rgb.shape[:2]
    fills = bool(seg.blobs) and max(b.area_px for b in seg.blobs) >= 0.97 * w * h
    blob = None if fills else _pick_blob(
        blobs, anchor_uv, params.gate_px, expected_radius_px, params.size_ratio_max
    )
    if blob is None or blob.ellipse is None:
        return HandObservation(features=None, n_blobs=len(blobs), range_m=math.nan, fills_view=fills)
    u, v = blob.center_uv
    area = blob.ellipse.area if blob.ellipse is not None else float(blob.area_px)
    rng_m = math.nan
    try:
        cone = fit_view_cone(blob.edge_uv, camera)
        if cone.arc_coverage >= params.min_arc_coverage:
            u, v = cone.centre_uv(camera)
            if math.isfinite(diameter_m) and diameter_m > 0:
                rng_m = cone.range_to_centre(0.5 * diameter_m)
    except SilhouetteFitError:
        pass  # keep the ellipse centre
    vis = blob.visibility if math.isfinite(blob.visibility) else 1.0
    feats = ImageFeatures(
        u=float(u),
        v=float(v),
        area=float(area),
        visible_fraction=float(vis),
        touches_border=blob.touches_border,
        stamp_s=stamp_s,
    )
    return HandObservation(
        features=feats, n_blobs=len(blobs), range_m=rng_m, fills_view=fills, radius_px=_blob_radius_px(blob)
    )


def expected_radius_px(camera: PinholeCamera, target_cam: NDArray[np.float64], diameter_m: float) -> float:
    """Apparent radius (px) of a sphere of diameter_m centred at target_cam (optical frame, m); NaN when it
    is behind the camera or the diameter is unknown."""
    z = float(target_cam[2])
    if not (math.isfinite(diameter_m) and diameter_m > 0 and z > 0.5 * diameter_m):
        return math.nan
    return float(0.5 * (camera.fx + camera.fy) * 0.5 * diameter_m / z)
