"""Binocular ripeness and ranging by blob matching (Shi et al. 2020 §3.3, eq. 10-11).

Each fruit blob is segmented in both rectified images (picker_core.segmentation), matched left<->right
(epipolar tolerance, disparity range, size and colour similarity, one-to-one), and ranged with
z = fx*B/d, x = B*(u_l - cx)/d, y = B*(v - cy)/d (picker_core.camera.StereoCamera.triangulate).

The pixel pair (u_l, u_r) is the projection of the sphere centre in each camera, found from the viewing
cone of the visible silhouette (picker_core.silhouette): blob centroids or ellipse centres are biased by
perspective (the silhouette is not centred on the projected centre) and by occlusion; the cone axis is
neither. Occluders hide different arcs in the two views (parallax), and a tomato is not a sphere, so
independent fits can disagree by pixels: each view's fitted ellipse is therefore also placed on the other
view's kept outline by a 1-D disparity search (align_ellipses); pairs whose two alignments disagree, or that
share no visible flank, are dropped, and the aligned disparity replaces the cone one when they differ.
A residual range error model error(z) = a * z^b (Shi eq. 11) is fitted on the depth_sweep
scenario (picker_tools.calibrate_stereo_range) and subtracted.

Only pixels enter: nothing here knows the simulator. Units: metres, pixels. No rclpy import.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.camera import StereoCamera
from picker_core.segmentation import Blob, Segmentation, SegmentationParams, segment
from picker_core.silhouette import Ellipse, SilhouetteFitError, ViewCone, fit_view_cone, sphere_image_ellipse
from picker_core.transforms import Matrix4, apply


class StereoError(ValueError):
    """Inconsistent stereo input (image sizes, parameters, calibration)."""


@dataclass(frozen=True)
class StereoMatchParams:
    """Left<->right blob association limits (pixels, OpenCV hue units)."""

    epipolar_tol_px: float = 3.0  # |v_left - v_right| limit ...
    epipolar_tol_frac: float = 0.15  # ... widened to this fraction of the blob radius (occluded fits)
    min_disparity_px: float = 2.0
    max_disparity_px: float = 800.0
    max_radius_ratio: float = 1.5
    max_hue_diff: float = 12.0
    min_visibility: float = 0.15  # blobs showing less of their fitted ellipse are not ranged
    min_arc_coverage: float = 0.25  # cone fits on less of the outline fall back to ellipse centres
    # Ranged "fruit" outside this diameter range (m) are clusters or fragments, not one fruit: dropped.
    min_diameter_m: float = 0.03
    max_diameter_m: float = 0.15
    # Fruit cut by an image border in either view (touching it and showing less than border_min_visibility
    # of the fitted outline) are ranged from a partial outline: dropped (another stop sees them whole).
    drop_border_fruit: bool = True
    border_min_visibility: float = 0.9
    # A fruit split from a cluster blob (segmentation cluster splitting) is not matched with an unsplit blob
    # whose fitted ellipse is this elongated: that is the same cluster left whole in the other view.
    cluster_max_axis_ratio: float = 1.3
    # Occlusion-robust disparity: each view's cone is placed on the other view's kept edge points by a 1-D
    # disparity search (trimmed-mean cost); fruit whose two alignments disagree by more than align_tol_px
    # are dropped (view-dependent occlusion biased one of the fits). align_tol_px <= 0 disables this.
    align_tol_px: float = 1.0
    align_search_px: float = 8.0  # half-width of the search around the independent-fit disparity
    align_step_px: float = 0.5
    align_keep_frac: float = 0.6  # fraction of edge points (smallest residuals) in the search cost
    align_inlier_px: float = 1.0  # least inlier band (px) of the sub-pixel least-squares refinement
    align_iterations: int = 4
    align_band_mads: float = 3.0  # refinement inliers: |residual| within this many robust sigmas
    align_keep_cone_px: float = 0.3  # the exact cone (sphere) disparity is kept when within this of the aligned one
    align_perspective_px2: float = 2.5e-4  # both limits above are at least this times the radius^2 (px)
    min_shared_flank: float = 0.3  # least coverage of one outline flank (left or right) seen in both views
    min_edge_points: int = 12  # fewer kept outline points in either view: not ranged

    def __post_init__(self) -> None:
        if not 0 < self.min_disparity_px < self.max_disparity_px:
            raise StereoError(f"need 0 < min_disparity_px < max_disparity_px, got {self}")
        if self.max_radius_ratio < 1.0 or self.epipolar_tol_px <= 0 or self.max_hue_diff <= 0:
            raise StereoError(f"invalid match tolerances: {self}")
        if not 0 < self.min_diameter_m < self.max_diameter_m:
            raise StereoError(f"need 0 < min_diameter_m < max_diameter_m, got {self}")


@dataclass(frozen=True)
class RangeCorrection:
    """Shi eq. 11 error model: error_m = a * z_m ** b, subtracted from the measured depth z (m)."""

    a: float = 0.0
    b: float = 1.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.a) and np.isfinite(self.b)):
            raise StereoError(f"range correction must be finite, got a={self.a} b={self.b}")

    def error_m(self, z_m: NDArray[np.float64] | float) -> NDArray[np.float64]:
        return self.a * np.power(np.asarray(z_m, dtype=float), self.b)

    def apply(self, points_cam: NDArray[np.float64]) -> NDArray[np.float64]:
        """Correct (N,3) optical-frame points along their rays so that z becomes z - error(z)."""
        p = np.atleast_2d(np.asarray(points_cam, dtype=float))
        z = p[:, 2]
        scale = (z - self.error_m(z)) / z
        return p * scale[:, None]

    @classmethod
    def fit(
        cls, z_m: NDArray[np.float64], error_m: NDArray[np.float64], b_grid: NDArray[np.float64] | None = None
    ) -> RangeCorrection:
        """Least squares over a grid of exponents b, with the closed-form a for each b (deterministic)."""
        z = np.asarray(z_m, dtype=float).reshape(-1)
        e = np.asarray(error_m, dtype=float).reshape(-1)
        if len(z) < 3 or len(z) != len(e) or np.any(z <= 0):
            raise StereoError(f"need >= 3 positive depths with one error each, got {len(z)} / {len(e)}")
        grid = np.arange(0.0, 4.0001, 0.01) if b_grid is None else np.asarray(b_grid, dtype=float)
        best = (np.inf, 0.0, 1.0)
        for b in grid:
            zb = np.power(z, b)
            a = float(zb @ e / (zb @ zb))
            sse = float(np.sum((e - a * zb) ** 2))
            if sse < best[0] - 1e-18:
                best = (sse, a, float(b))
        return cls(a=best[1], b=best[2])

    @classmethod
    def from_mapping(cls, d: Mapping[str, object]) -> RangeCorrection:
        """From the `model` mapping of config/stereo_range_correction.yaml ({a, b}, z and error in m)."""
        try:
            return cls(a=float(d["a"]), b=float(d["b"]))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as exc:
            raise StereoError(f"range correction needs numeric keys a and b, got {dict(d)!r}") from exc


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
    fruits: tuple[StereoFruit, ...]
    left: Segmentation
    right: Segmentation
    n_dropped: int  # matched pairs that could not be ranged (disparity, fit)


def _hue_diff(a: float, b: float) -> float:
    d = abs(a - b) % 180.0
    return min(d, 180.0 - d)


def _whole_cluster(b: Blob, params: StereoMatchParams) -> bool:
    """An unsplit blob elongated like several fruit side by side."""
    e = b.ellipse
    return b.cluster_size == 1 and e is not None and e.semi_major > params.cluster_max_axis_ratio * e.semi_minor


def match_candidates(
    left: Sequence[Blob], right: Sequence[Blob], params: StereoMatchParams
) -> list[tuple[float, int, int]]:
    """Every plausible (cost, left index, right index) pair, by increasing cost (ties by index): on the
    epipolar line within tolerance, disparity in range, radii and hues alike. A split fruit and a cluster
    left whole in the other view are never paired."""
    cands: list[tuple[float, int, int]] = []
    for i, bl in enumerate(left):
        ul, vl = bl.center_uv
        rl = bl.radius_px
        for j, br in enumerate(right):
            if (bl.cluster_size > 1 and _whole_cluster(br, params)) or (
                br.cluster_size > 1 and _whole_cluster(bl, params)
            ):
                continue
            ur, vr = br.center_uv
            rr = br.radius_px
            tol = max(params.epipolar_tol_px, params.epipolar_tol_frac * max(rl, rr))
            dv = abs(vl - vr)
            d = ul - ur
            if dv > tol or not params.min_disparity_px <= d <= params.max_disparity_px:
                continue
            ratio = max(rl, rr) / max(min(rl, rr), 1e-9)
            dh = _hue_diff(bl.mean_hue, br.mean_hue)
            if ratio > params.max_radius_ratio or dh > params.max_hue_diff:
                continue
            cost = dv / tol + np.log(ratio) / np.log(params.max_radius_ratio) + dh / params.max_hue_diff
            cands.append((float(cost), i, j))
    cands.sort()
    return cands


def match_blobs(
    left: Sequence[Blob], right: Sequence[Blob], params: StereoMatchParams
) -> list[tuple[int, int, float]]:
    """One-to-one (left index, right index, cost) pairs, greedy on increasing cost (match_candidates).

    Every blob is matched on its own, split cluster fruit too (each has its own centre, radius and hue)."""
    used_l: set[int] = set()
    used_r: set[int] = set()
    out: list[tuple[int, int, float]] = []
    for cost, i, j in match_candidates(left, right, params):
        if i in used_l or j in used_r:
            continue
        used_l.add(i)
        used_r.add(j)
        out.append((i, j, cost))
    return out


def _cone_or_none(blob: Blob, cam_fit: StereoCamera, left: bool, min_cov: float) -> ViewCone | None:
    cam = cam_fit.left if left else cam_fit.right
    try:
        cone = fit_view_cone(blob.edge_uv, cam)
    except SilhouetteFitError:
        return None
    return cone if cone.arc_coverage >= min_cov else None


def _search_shift(
    resid: Callable[[NDArray[np.float64]], NDArray[np.float64]], d0: float, params: StereoMatchParams
) -> tuple[float, float] | None:
    """(disparity, inlier rms px) minimising the residuals resid(d) -> (G, N) px of a 1-D shift model.

    Grid search on a trimmed mean of |residual| around d0, then Gauss-Newton on the inliers (band of
    align_band_mads robust sigmas, at least align_inlier_px), at most align_iterations steps."""
    w = params.align_search_px
    grid = d0 + np.arange(-w, w + 0.5 * params.align_step_px, params.align_step_px)
    grid = grid[grid >= params.min_disparity_px]
    if len(grid) == 0:
        return None
    a = np.abs(resid(grid))
    k = max(1, int(np.ceil(params.align_keep_frac * a.shape[1])))
    if k < a.shape[1]:
        a = np.partition(a, k - 1, axis=1)
    d = float(grid[int(np.argmin(a[:, :k].mean(axis=1)))])
    h = 0.01
    band = params.align_inlier_px
    for _ in range(params.align_iterations):
        rr = resid(np.array([d - h, d, d + h]))
        band = max(params.align_inlier_px, params.align_band_mads * 1.4826 * float(np.median(np.abs(rr[1]))))
        inl = np.abs(rr[1]) <= band
        jac = (rr[2] - rr[0])[inl] / (2.0 * h)
        jj = float(jac @ jac)
        if jj <= 1e-12:
            break
        step = float(np.clip(-(jac @ rr[1][inl]) / jj, -1.0, 1.0))
        d += step
        if abs(step) < 1e-4:
            break
    if not np.isfinite(d) or d < params.min_disparity_px:
        return None
    r = resid(np.array([d]))[0]
    r = r[np.abs(r) <= band]
    return d, (float(np.sqrt(np.mean(r * r))) if len(r) else float("inf"))


def ellipse_shift_residuals(
    ellipse: Ellipse, edge_uv: NDArray[np.float64], shifts_u: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Sampson distances (G, N) px of the edge points moved by each u shift to the ellipse (> 0 outside)."""
    ca, sa = np.cos(ellipse.angle_rad), np.sin(ellipse.angle_rad)
    x, y = edge_uv[:, 0] - ellipse.cx, edge_uv[:, 1] - ellipse.cy
    xr = (ca * x + sa * y)[None, :] + ca * shifts_u[:, None]
    yr = (ca * y - sa * x)[None, :] - sa * shifts_u[:, None]
    a2, b2 = ellipse.semi_major**2, max(ellipse.semi_minor, 1e-6) ** 2
    f = xr * xr / a2 + yr * yr / b2 - 1.0
    g = 2.0 * np.sqrt((xr / a2) ** 2 + (yr / b2) ** 2)
    return np.asarray(f / np.maximum(g, 1e-9), dtype=float)


def align_ellipses(
    bl: Blob, br: Blob, d0: float, params: StereoMatchParams
) -> tuple[float, float, float, float] | None:
    """Occlusion-robust ellipse-centre disparity: (d left->right, rms, d right->left, rms) or None.

    Each view's fitted ellipse (its occlusion-filtered outline model) is placed on the other view's kept
    edge points by a 1-D search over the horizontal shift: occluders that differ between the views then
    bias at most one of the two estimates, which the caller cross-checks."""
    el, er = bl.ellipse, br.ellipse
    if el is None or er is None or el.semi_minor <= 0 or er.semi_minor <= 0:
        return None
    pl = np.asarray(bl.edge_uv, dtype=float).reshape(-1, 2)
    pr = np.asarray(br.edge_uv, dtype=float).reshape(-1, 2)
    lr = _search_shift(lambda d: ellipse_shift_residuals(el, pr, d), d0, params)
    rl = _search_shift(lambda d: ellipse_shift_residuals(er, pl, -d), d0, params)
    if lr is None or rl is None:
        return None
    return lr[0], lr[1], rl[0], rl[1]


def _flank_coverage(blob: Blob, bins: int = 9) -> tuple[float, float]:
    """Fractions of the left and right flanks (within 45 deg of -u and +u around the ellipse centre) that
    hold kept edge points: only flanks fix the horizontal position of an outline."""
    e = blob.ellipse
    if e is None or len(blob.edge_uv) == 0:
        return 0.0, 0.0
    phi = np.degrees(np.arctan2(blob.edge_uv[:, 1] - e.cy, blob.edge_uv[:, 0] - e.cx))
    right = phi[np.abs(phi) < 45.0]
    left = np.mod(phi[np.abs(phi) > 135.0], 360.0) - 180.0
    return (
        len(np.unique(np.floor((left + 45.0) / 90.0 * bins))) / bins,
        len(np.unique(np.floor((right + 45.0) / 90.0 * bins))) / bins,
    )


def _perspective_offsets(
    centre_left: NDArray[np.float64], radius_m: float, stereo: StereoCamera
) -> tuple[float, float, float] | None:
    """(du left, du right, dv left) px: sphere image-ellipse centre minus projected sphere centre."""
    c_r = centre_left - np.array([stereo.baseline_m, 0.0, 0.0])
    try:
        el = sphere_image_ellipse(centre_left, radius_m, stereo.left)
        er = sphere_image_ellipse(c_r, radius_m, stereo.right)
    except SilhouetteFitError:
        return None
    ul, vl = stereo.left.project(centre_left.reshape(1, 3))[0]
    ur = stereo.right.project(c_r.reshape(1, 3))[0][0]
    return float(el.cx - ul), float(er.cx - ur), float(el.cy - vl)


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
        fl, fr = _flank_coverage(bl), _flank_coverage(br)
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


def _range_checked(
    bl: Blob, br: Blob, stereo: StereoCamera, params: StereoMatchParams, correction: RangeCorrection
) -> tuple[NDArray[np.float64], NDArray[np.float64], float, float, tuple[float, float], bool] | None:
    """range_pair, and None when the diameter is implausible."""
    r = range_pair(bl, br, stereo, params, correction)
    if r is None or not params.min_diameter_m <= r[2] <= params.max_diameter_m:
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
        r = _range_checked(bl, br, stereo, params, correction)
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
        h, w = self.stereo.left.height, self.stereo.left.width
        for name, img in (("left", left_rgb), ("right", right_rgb)):
            if img.shape[:2] != (h, w):
                raise StereoError(f"{name} image is {img.shape[1]}x{img.shape[0]}, camera_info says {w}x{h}")
        sl = segment(left_rgb, self.seg)
        sr = segment(right_rgb, self.seg)
        fruits, dropped = range_fruits(sl, sr, self.stereo, self.match, self.correction, base_T_left)
        return StereoResult(tuple(fruits), sl, sr, dropped)


@dataclass(frozen=True)
class SgbmParams:
    """OpenCV StereoSGBM baseline (dense disparity), used only for comparison in the benchmark."""

    num_disparities: int = 192  # multiple of 16
    block_size: int = 5
    uniqueness_ratio: int = 5
    min_valid_fraction: float = 0.2  # of the blob's pixels


def sgbm_disparity(
    left_rgb: NDArray[np.uint8], right_rgb: NDArray[np.uint8], params: SgbmParams
) -> NDArray[np.float32]:
    """Dense disparity (px, NaN where invalid) of a rectified pair with OpenCV StereoSGBM."""
    if params.num_disparities % 16 != 0 or params.num_disparities <= 0:
        raise StereoError(f"num_disparities must be a positive multiple of 16, got {params.num_disparities}")
    gl = cv2.cvtColor(left_rgb, cv2.COLOR_RGB2GRAY)
    gr = cv2.cvtColor(right_rgb, cv2.COLOR_RGB2GRAY)
    bs = params.block_size
    sgbm = cv2.StereoSGBM.create(
        minDisparity=0,
        numDisparities=params.num_disparities,
        blockSize=bs,
        P1=8 * bs * bs,
        P2=32 * bs * bs,
        uniquenessRatio=params.uniqueness_ratio,
        mode=cv2.STEREO_SGBM_MODE_SGBM,
    )
    disp = sgbm.compute(gl, gr).astype(np.float32) / 16.0
    disp[disp <= 0] = np.nan
    return disp


def sgbm_range_blobs(
    left: Segmentation, disparity: NDArray[np.float32], stereo: StereoCamera, params: SgbmParams
) -> list[tuple[int, NDArray[np.float64]]]:
    """Baseline: median dense disparity over each left blob, at the blob centre (left optical frame)."""
    out: list[tuple[int, NDArray[np.float64]]] = []
    for k, b in enumerate(left.blobs):
        x0, y0 = b.mask_origin
        m = b.mask
        d = disparity[y0 : y0 + m.shape[0], x0 : x0 + m.shape[1]][m]
        d = d[np.isfinite(d)]
        if len(d) < params.min_valid_fraction * max(int(m.sum()), 1):
            continue
        dm = float(np.median(d))
        out.append((k, stereo.triangulate(np.array([b.center_uv]), np.array([dm]))[0]))
    return out
