"""Ranging of matched blobs: a segmented rectified pair -> fruit positions, diameters and stages.

The pixel pair (u_l, u_r) is the projection of the sphere centre in each camera, found from the viewing
cone of the visible silhouette (picker_core.silhouette): blob centroids or ellipse centres are biased by
perspective (the silhouette is not centred on the projected centre) and by occlusion; the cone axis is
neither. Pairs whose two outline alignments (align.py) disagree, or that share no visible flank, are
dropped, and the aligned disparity replaces the cone one when they differ. Then the range correction
(correction.py) and the diameter gate apply; z = fx*B/d, x = B*(u_l - cx)/d, y = B*(v - cy)/d
(picker_core.camera.StereoCamera.triangulate).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from picker_core.camera import StereoCamera
from picker_core.segmentation import Blob, Segmentation, SegmentationParams, segment
from picker_core.silhouette import SilhouetteFitError, ViewCone, fit_view_cone, sphere_image_centre
from picker_core.stereo.align import align_ellipses, consensus_outlines, flank_coverage
from picker_core.stereo.correction import RangeCorrection
from picker_core.stereo.match import match_candidates
from picker_core.stereo.params import StereoError, StereoMatchParams
from picker_core.transforms import Matrix4, apply


@dataclass(frozen=True)
class StereoFruit:
    """One ranged fruit. Positions in metres; `position_base` is None without a base transform."""

    position_left: NDArray[np.float64]  # left optical frame, after range correction
    position_left_raw: NDArray[np.float64]  # before range correction
    position_base: NDArray[np.float64] | None
    diameter_m: float
    disparity_px: float
    uv_left: tuple[float, float]  # projection of the fruit centre in the left image
    stage: int
    ripeness: float
    confidence: float  # 0..1: least visible-area ratio of the two views times the match quality
    left_index: int
    right_index: int
    used_cone: bool  # False when an ellipse-centre fallback ranged this fruit


@dataclass(frozen=True)
class StereoResult:
    """The ranged fruit of one pair and both views' segmentations."""

    fruits: tuple[StereoFruit, ...]
    left: Segmentation
    right: Segmentation
    n_dropped: int  # matched pairs that could not be ranged (disparity, fit)

def _cone_or_none(blob: Blob, cam_fit: StereoCamera, left: bool, min_cov: float) -> ViewCone | None:
    """The viewing cone of the blob's kept outline, if it fits and covers at least min_cov of the outline."""
    cam = cam_fit.left if left else cam_fit.right
    try:
        cone = fit_view_cone(blob.edge_uv, cam)
    except SilhouetteFitError:
        return None
    return cone if cone.arc_coverage >= min_cov else None


def _perspective_offsets(
    centre_left: NDArray[np.float64], radius_m: float, stereo: StereoCamera
) -> tuple[float, float, float] | None:
    """(du left, du right, dv left) px: sphere image-ellipse centre minus projected sphere centre."""
    c_r = centre_left - np.array([stereo.baseline_m, 0.0, 0.0])
    try:
        el = sphere_image_centre(centre_left, radius_m, stereo.left)
        er = sphere_image_centre(c_r, radius_m, stereo.right)
    except SilhouetteFitError:
        return None
    x, y, z = (float(v) for v in centre_left)
    ul, vl = stereo.left.fx * x / z + stereo.left.cx, stereo.left.fy * y / z + stereo.left.cy
    ur = stereo.right.fx * float(c_r[0]) / z + stereo.right.cx
    return el[0] - ul, er[0] - ur, el[1] - vl


def range_pair(
    bl: Blob,
    br: Blob,
    stereo: StereoCamera,
    params: StereoMatchParams,
    correction: RangeCorrection,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float, tuple[float, float], bool] | None:
    """(corrected point, raw point, diameter m, disparity px, uv_left, used_cone) or None if not rangeable."""
    if min(len(bl.edge_uv), len(br.edge_uv)) < params.min_edge_points:
        return None
    if bl.ellipse is not None and br.ellipse is not None:
        bl, br = consensus_outlines(bl, br, bl.ellipse.cx - br.ellipse.cx, params)
    cl = _cone_or_none(bl, stereo, True, params.min_arc_coverage)
    cr = _cone_or_none(br, stereo, False, params.min_arc_coverage)
    used_cone = cl is not None and cr is not None
    if cl is not None and cr is not None:
        ul, vl = cl.centre_uv(stereo.left)
        ur, vr = cr.centre_uv(stereo.right)
    else:
        (ul, vl), (ur, vr) = bl.center_uv, br.center_uv
    d = (ul - stereo.left.cx) - (ur - stereo.right.cx)
    if not np.isfinite(d) or d < params.min_disparity_px or d > params.max_disparity_px:
        return None
    v = 0.5 * (vl + vr)
    raw = stereo.triangulate(np.array([[ul, v]]), np.array([d]))[0]
    if params.min_shared_flank > 0:
        # Disjoint visible flanks (e.g. a stem in front of different halves): the disparity would rest on
        # the extrapolated outline width only.
        fl, fr = flank_coverage(bl), flank_coverage(br)
        if max(min(fl[0], fr[0]), min(fl[1], fr[1])) < params.min_shared_flank:
            return None
    if params.align_tol_px > 0 and not (bl.touches_border or br.touches_border):
        # View-dependent occlusion: each view's ellipse placed on the other view's outline, cross-checked
        # (border-cut outlines are left to drop_border_fruit). Views of near fruit differ in shape by
        # perspective (~ radius^2): both limits grow with it.
        r_px = 0.5 * (bl.radius_px + br.radius_px)
        persp = params.align_perspective_px2 * r_px * r_px
        al = align_ellipses(bl, br, float(d), params)
        if al is None or abs(al[0] - al[2]) > max(params.align_tol_px, persp):
            return None
        w_lr, w_rl = 1.0 / max(al[1], 0.05) ** 2, 1.0 / max(al[3], 0.05) ** 2
        d_ell = (w_lr * al[0] + w_rl * al[2]) / (w_lr + w_rl)
        el, er = bl.ellipse, br.ellipse
        if el is None or er is None:
            return None
        u_ell = (w_lr * el.cx + w_rl * (er.cx + al[2])) / (w_lr + w_rl)
        v_ell = 0.5 * (el.cy + er.cy)
        # Ellipse centres are not the projected sphere centre (perspective): undo it (second-order small).
        p0 = stereo.triangulate(np.array([[u_ell, v_ell]]), np.array([d_ell]))[0]
        off = _perspective_offsets(p0, float(np.linalg.norm(p0)) * r_px / np.hypot(stereo.left.fx, r_px), stereo)
        if off is None:
            return None
        d_al = d_ell - (off[0] - off[1])
        if abs(d_al - d) > max(params.align_keep_cone_px, persp) or not used_cone:
            ul, vl, d = u_ell - off[0], v_ell - off[2], d_al
            if d < params.min_disparity_px or d > params.max_disparity_px:
                return None
            raw = stereo.triangulate(np.array([[ul, vl]]), np.array([d]))[0]
    corrected = correction.apply(raw)[0]
    if not np.all(np.isfinite(corrected)) or corrected[2] <= 0:
        return None
    if used_cone and cl is not None and cr is not None:
        right_centre = corrected - np.array([stereo.baseline_m, 0.0, 0.0])
        diam = float(
            np.linalg.norm(corrected) * np.sin(cl.half_angle_rad)
            + np.linalg.norm(right_centre) * np.sin(cr.half_angle_rad)
        )
    else:
        diam = float(corrected[2] * (bl.radius_px + br.radius_px) / stereo.left.fx)
    return corrected, raw, diam, float(d), (float(ul), float(vl)), used_cone


# The ranged disparity of a pair differs from its blob-centre disparity by the cone and alignment
# corrections (a few px): a pair whose centre disparity puts it beyond FAR_SLACK x max_depth_m is not
# ranged (tests/unit/test_segmentation_fast.py: the same fruit as ranging every pair).
FAR_SLACK = 1.15


def far_disparity_px(stereo: StereoCamera, params: StereoMatchParams) -> float:
    """Least blob-centre disparity (px) of a pair worth ranging; -inf when max_depth_m excludes nothing
    above min_disparity_px."""
    d = stereo.left.fx * stereo.baseline_m / (params.max_depth_m * FAR_SLACK)
    return d if d > params.min_disparity_px else -np.inf


def beyond_range(bl: Blob, br: Blob, stereo: StereoCamera, d_far: float) -> bool:
    """The pair's blob-centre disparity is below d_far (far_disparity_px): too far to publish."""
    return bool(bl.center_uv[0] - br.center_uv[0] - (stereo.left.cx - stereo.right.cx) < d_far)


def _range_checked(
    bl: Blob, br: Blob, stereo: StereoCamera, params: StereoMatchParams, correction: RangeCorrection
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float, tuple[float, float], bool] | None:
    """range_pair, and None when the diameter is implausible."""
    r = range_pair(bl, br, stereo, params, correction)
    if r is None or not params.min_diameter_m <= r[2] <= params.max_diameter_m or r[0][2] > params.max_depth_m:
        return None
    return r


def range_fruits(
    left: Segmentation,
    right: Segmentation,
    stereo: StereoCamera,
    params: StereoMatchParams,
    correction: RangeCorrection,
    base_T_left: Matrix4 | None = None,
) -> tuple[list[StereoFruit], int]:
    """Match and range the blobs of a segmented pair; (fruits, number of matched pairs dropped)."""

    def usable(b: Blob) -> bool:
        return bool(np.isfinite(b.visibility) and b.visibility >= params.min_visibility)

    def expanded(blobs: Sequence[Blob]) -> tuple[list[Blob], list[int]]:
        """Usable blobs, each followed by its usable parts (one group: the segmentation index)."""
        out, group = [], []
        for k, blob in enumerate(blobs):
            if usable(blob):
                members = [blob, *filter(usable, blob.parts)]
                out += members
                group += [k] * len(members)
        return out, group

    d_far = far_disparity_px(stereo, params)
    lb, li = expanded(left.blobs)
    rb, ri = expanded(right.blobs)
    fruits: list[StereoFruit] = []
    dropped = 0
    # Greedy on increasing cost, as match_blobs, but a merged blob and its parts (one group) are
    # alternatives: a pair that does not range consumes only its two blobs, one that ranges its two groups.
    tried_l: set[int] = set()
    tried_r: set[int] = set()
    done_l: set[int] = set()
    done_r: set[int] = set()
    for cost, i, j in match_candidates(lb, rb, params):
        if i in tried_l or j in tried_r or li[i] in done_l or ri[j] in done_r:
            continue
        tried_l.add(i)
        tried_r.add(j)
        bl, br = lb[i], rb[j]
        if params.drop_border_fruit and any(
            b.touches_border and b.visibility < params.border_min_visibility for b in (bl, br)
        ):
            dropped += 1
            continue
        # Far pairs count as pairs that did not range (ranging would reject them at max_depth_m).
        r = None if beyond_range(bl, br, stereo, d_far) else _range_checked(bl, br, stereo, params, correction)
        if r is None:
            dropped += 1
            continue
        done_l.add(li[i])
        done_r.add(ri[j])
        p, raw, diam, d, uv, used_cone = r
        pb = apply(base_T_left, p) if base_T_left is not None else None
        vis = min(bl.visibility, br.visibility)
        conf = float(np.clip(vis, 0.0, 1.0) * np.exp(-cost / 3.0) * (1.0 if used_cone else 0.5))
        # Ripeness from the left and right pixel statistics (area-weighted), stage by the stronger view.
        w = bl.area_px + br.area_px
        ripeness = (bl.ripeness * bl.area_px + br.ripeness * br.area_px) / w
        fr = np.add(bl.stage_fractions, br.stage_fractions)
        stage = int(np.argmax(fr))
        fruits.append(
            StereoFruit(p, raw, pb, diam, d, uv, stage, float(ripeness), conf, li[i], ri[j], used_cone)
        )
    fruits.sort(key=lambda f: (f.position_left[2], f.left_index))
    return fruits, dropped


# Right-view windows: a matching blob's centre lies within the epipolar tolerance, its outline within
# WINDOW_RADII of its radius, which is within max_radius_ratio of the left one's; its disparity puts the
# ranged diameter inside [min_diameter_m, max_diameter_m] up to WINDOW_DIAMETER_SLACK (the cone diameter is
# not 2 z r / fx exactly).
WINDOW_RADII = 1.5
WINDOW_DIAMETER_SLACK = 1.5


def match_windows(
    left: Segmentation, stereo: StereoCamera, params: StereoMatchParams
) -> Callable[[tuple[int, int, int, int], frozenset[int]], bool]:
    """Which right-view boxes (x, y, w, h) of a colour group (its stages) can hold a blob that matches a
    usable left blob (or one of its parts) of such a stage: the right view is described only there
    (segment's `want`). Hue bands do not overlap, so blobs of different groups never match."""
    boxes, stages = [], []
    b_m, ratio = stereo.baseline_m, params.max_radius_ratio
    d_far = stereo.left.fx * b_m / params.max_depth_m  # disparity at max_depth_m
    for b in left.blobs:
        for m in (b, *b.parts):
            if not (np.isfinite(m.visibility) and m.visibility >= params.min_visibility):
                continue
            (u, v), r = m.center_uv, m.radius_px
            reach = WINDOW_RADII * ratio * r
            tol = max(params.epipolar_tol_px, params.epipolar_tol_frac * ratio * r)
            # d = f B / z and the diameter D = 2 z r / f: d = 2 r B / D.
            d_lo = max(params.min_disparity_px, 2.0 * r * b_m / (WINDOW_DIAMETER_SLACK * params.max_diameter_m),
                       d_far / WINDOW_DIAMETER_SLACK)
            d_hi = min(params.max_disparity_px, 2.0 * r * b_m * WINDOW_DIAMETER_SLACK / params.min_diameter_m)
            if d_hi < d_lo:
                continue  # farther than max_depth_m whatever it matches
            boxes.append((u - d_hi - reach, v - tol - reach, u - d_lo + reach, v + tol + reach))
            stages.append(m.stage)
    by_stages: dict[frozenset[int], NDArray[np.float64]] = {}
    win = np.array(boxes, dtype=float).reshape(-1, 4)
    stage = np.array(stages, dtype=np.int64)

    def want(box: tuple[int, int, int, int], group_stages: frozenset[int]) -> bool:
        w_g = by_stages.get(group_stages)
        if w_g is None:
            w_g = by_stages[group_stages] = win[[s in group_stages for s in stage]]
        x, y, w, h = box
        return bool(np.any((w_g[:, 0] <= x + w) & (w_g[:, 2] >= x) & (w_g[:, 1] <= y + h) & (w_g[:, 3] >= y)))

    return want


class StereoRipenessRanger:
    """Segment a rectified RGB pair, then match and range the fruit (one call per frame)."""

    def __init__(
        self,
        stereo: StereoCamera,
        seg: SegmentationParams,
        match: StereoMatchParams,
        correction: RangeCorrection | None = None,
    ) -> None:
        self.stereo = stereo
        self.seg = seg
        self.match = match
        self.correction = correction if correction is not None else RangeCorrection()

    def process(
        self, left_rgb: NDArray[np.uint8], right_rgb: NDArray[np.uint8], base_T_left: Matrix4 | None = None
    ) -> StereoResult:
        """Segment both images, match and range; StereoError when an image size differs from the model."""
        h, w = self.stereo.left.height, self.stereo.left.width
        for name, img in (("left", left_rgb), ("right", right_rgb)):
            if img.shape[:2] != (h, w):
                raise StereoError(f"{name} image is {img.shape[1]}x{img.shape[0]}, camera_info says {w}x{h}")
        sl = segment(left_rgb, self.seg)
        sr = segment(right_rgb, self.seg, want=match_windows(sl, self.stereo, self.match))
        fruits, dropped = range_fruits(sl, sr, self.stereo, self.match, self.correction, base_T_left)
        return StereoResult(tuple(fruits), sl, sr, dropped)
