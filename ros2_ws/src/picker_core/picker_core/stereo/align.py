"""Occlusion-robust disparity: each view's fitted ellipse placed on the other view's kept outline.

Occluders hide different arcs in the two views (parallax), and a tomato is not a sphere, so independent
fits can disagree by pixels. A 1-D search over the horizontal shift (trimmed-mean cost, then Gauss-Newton
on the inliers) places each view's ellipse on the other view's edge points: a view-dependent occluder
biases at most one of the two estimates, which the caller cross-checks (ranging.range_pair).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation import Blob, fit_ellipse
from picker_core.segmentation.fits import mean_radius
from picker_core.silhouette import Ellipse
from picker_core.stereo.params import StereoMatchParams


def _median(a: NDArray[np.float64]) -> float:
    """np.median of a 1-D array (the same value) by a partial sort: no reduction machinery per call."""
    n = len(a)
    if n == 0:
        return float("nan")
    h = n // 2
    if n % 2:
        return float(np.partition(a, h)[h])
    part = np.partition(a, (h - 1, h))
    return float(0.5 * (part[h - 1] + part[h]))


class _ShiftModel:
    """The edge points of one view moved by sign * d along u onto the other view's ellipse: Sampson residuals
    (px) and their exact derivative with respect to d, for any number of shifts at once."""

    def __init__(self, ellipse: Ellipse, edge_uv: NDArray[np.float64], sign: float) -> None:
        ca, sa = math.cos(ellipse.angle_rad), math.sin(ellipse.angle_rad)
        x, y = edge_uv[:, 0] - ellipse.cx, edge_uv[:, 1] - ellipse.cy
        self.x0, self.y0 = ca * x + sa * y, ca * y - sa * x
        self.dx, self.dy = sign * ca, -sign * sa  # d(xr)/dd, d(yr)/dd
        self.ia2, self.ib2 = 1.0 / ellipse.semi_major**2, 1.0 / max(ellipse.semi_minor, 1e-6) ** 2

    def residuals(self, shifts: NDArray[np.float64]) -> NDArray[np.float64]:
        xr = self.x0[None, :] + self.dx * shifts[:, None]
        yr = self.y0[None, :] + self.dy * shifts[:, None]
        f = xr * xr * self.ia2 + yr * yr * self.ib2 - 1.0
        g = 2.0 * np.sqrt((xr * self.ia2) ** 2 + (yr * self.ib2) ** 2)
        return np.asarray(f / np.maximum(g, 1e-9), dtype=float)

    def residual_and_slope(self, d: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        xr, yr = self.x0 + self.dx * d, self.y0 + self.dy * d
        f = xr * xr * self.ia2 + yr * yr * self.ib2 - 1.0
        ax, by = xr * self.ia2, yr * self.ib2
        n = np.maximum(np.sqrt(ax * ax + by * by), 0.5e-9)
        g = 2.0 * n
        df = 2.0 * (ax * self.dx + by * self.dy)
        dg = 2.0 * (ax * self.dx * self.ia2 + by * self.dy * self.ib2) / n
        return f / g, (df * g - f * dg) / (g * g)


def _search_shift(model: _ShiftModel, d0: float, params: StereoMatchParams) -> tuple[float, float] | None:
    """(disparity, inlier rms px) minimising the model's residuals over the shift d.

    Grid search on a trimmed mean of |residual| around d0, then Gauss-Newton on the inliers (band of
    align_band_mads robust sigmas, at least align_inlier_px), at most align_iterations steps."""
    w = params.align_search_px
    grid = d0 + np.arange(-w, w + 0.5 * params.align_step_px, params.align_step_px)
    grid = grid[grid >= params.min_disparity_px]
    if len(grid) == 0:
        return None
    a = np.abs(model.residuals(grid))
    k = max(1, int(np.ceil(params.align_keep_frac * a.shape[1])))
    if k < a.shape[1]:
        a = np.partition(a, k - 1, axis=1)
    d = float(grid[int(np.argmin(a[:, :k].mean(axis=1)))])
    band = params.align_inlier_px
    for _ in range(params.align_iterations):
        r, jac = model.residual_and_slope(d)
        band = max(params.align_inlier_px, params.align_band_mads * 1.4826 * _median(np.abs(r)))
        inl = np.abs(r) <= band
        jac = jac[inl]
        jj = float(jac @ jac)
        if jj <= 1e-12:
            break
        step = min(max(-float(jac @ r[inl]) / jj, -1.0), 1.0)
        d += step
        if abs(step) < 1e-4:
            break
    if not math.isfinite(d) or d < params.min_disparity_px:
        return None
    r = model.residuals(np.array([d]))[0]
    r = r[np.abs(r) <= band]
    return d, (math.sqrt(float(np.mean(r * r))) if len(r) else float("inf"))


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
    lr = _search_shift(_ShiftModel(el, pr, 1.0), d0, params)
    rl = _search_shift(_ShiftModel(er, pl, -1.0), d0, params)
    if lr is None or rl is None:
        return None
    return lr[0], lr[1], rl[0], rl[1]


def consensus_outlines(bl: Blob, br: Blob, d0: float, params: StereoMatchParams) -> tuple[Blob, Blob]:
    """The two blobs with only the outline points that the other view confirms, and ellipses refitted to them.

    A fruit's outline is the same in both views up to the disparity; what one view alone shows is not the
    fruit: a neighbour merged into its blob by parallax, a leaf's edge seen only there. Each view's ellipse,
    placed on the other view's points (align's shift search), keeps the points within consensus_band_px of
    it (at least the perspective allowance of align_perspective_px2); then both ellipses are refitted and
    the test repeated from all points, consensus_iterations times. Blobs that would keep less than
    consensus_min_kept of their points, or too few to fit, are returned as they were."""
    if params.consensus_iterations <= 0 or bl.ellipse is None or br.ellipse is None:
        return bl, br
    pl = np.asarray(bl.edge_uv, dtype=float).reshape(-1, 2)
    pr = np.asarray(br.edge_uv, dtype=float).reshape(-1, 2)
    el, er, d = bl.ellipse, br.ellipse, float(d0)
    keep_l = np.ones(len(pl), dtype=bool)
    keep_r = np.ones(len(pr), dtype=bool)
    for _ in range(params.consensus_iterations):
        mr, ml = _ShiftModel(el, pr, 1.0), _ShiftModel(er, pl, -1.0)
        lr, rl = _search_shift(mr, d, params), _search_shift(ml, d, params)
        if lr is None or rl is None:
            return bl, br
        res_r = mr.residuals(np.array([lr[0]]))[0]
        res_l = ml.residuals(np.array([rl[0]]))[0]
        band = max(params.consensus_band_px, params.align_perspective_px2 * mean_radius(el) * mean_radius(er))
        keep_r = np.abs(res_r) <= band
        keep_l = np.abs(res_l) <= band
        if min(keep_l.mean(), keep_r.mean()) < params.consensus_min_kept:
            return bl, br
        new_l = fit_ellipse(pl[keep_l], params.min_edge_points)
        new_r = fit_ellipse(pr[keep_r], params.min_edge_points)
        if new_l is None or new_r is None:
            return bl, br
        el, er, d = new_l, new_r, 0.5 * (lr[0] + rl[0])
    if keep_l.all() and keep_r.all():
        return bl, br
    return _with_outline(bl, pl[keep_l], el), _with_outline(br, pr[keep_r], er)


def _with_outline(b: Blob, edges: NDArray[np.float64], ell: Ellipse) -> Blob:
    return replace(b, edge_uv=edges, ellipse=ell, visibility=float(min(1.0, b.area_px / ell.area)))


def flank_coverage(blob: Blob, bins: int = 9) -> tuple[float, float]:
    """Fractions of the left and right flanks (within 45 deg of -u and +u around the ellipse centre) that
    hold kept edge points: only flanks fix the horizontal position of an outline."""
    e = blob.ellipse
    if e is None or len(blob.edge_uv) == 0:
        return 0.0, 0.0
    phi = np.degrees(np.arctan2(blob.edge_uv[:, 1] - e.cy, blob.edge_uv[:, 0] - e.cx))
    right = phi[np.abs(phi) < 45.0]
    left = np.mod(phi[np.abs(phi) > 135.0], 360.0) - 180.0
    return _bins_hit(left, bins), _bins_hit(right, bins)


def _bins_hit(phi: NDArray[np.float64], bins: int) -> float:
    """Fraction of the `bins` bins of -45..45 deg that hold an angle of phi (deg, all within that range)."""
    if len(phi) == 0:
        return 0.0
    k = np.floor((phi + 45.0) / 90.0 * bins).astype(np.int64)
    return float(np.count_nonzero(np.bincount(k - k.min())) / bins)
