"""Cluster splitting: the fruit outlines in one blob of overlapping fruit, by RANSAC circle fits.

Overlapping fruit of one colour group form one connected blob. Its outline is the union of the visible
arcs of each fruit, so RANSAC circle fits on the outline crack points find them one at a time: the circle
with the most inliers whose disc lies inside the blob (the least occluded fruit, usually the front one),
then the same on the outline that is left. A leaf's chord or a dent cannot pass as a further fruit: too
little arc, or a disc outside the blob. Fewer than two fruit found: the blob is left as it was.
`suspicious_fit` and `thick` decide which blobs are tested at all.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.fits import ellipse_inset_px, fit_circle, fit_ellipse, mean_radius
from picker_core.segmentation.params import SegmentationParams, SplitParams
from picker_core.silhouette import Ellipse

_ARC_BINS = 36
HYPOTHESIS_SLACK = 0.5
# The best PRESCREEN_FACTOR x split_refine hypotheses are pre-screened, with tests PRESCREEN_SLACK as strict.
PRESCREEN_FACTOR = 8
PRESCREEN_SLACK = 1.0
PRESCREEN_DISC_SLACK = 0.15
SUPPORT_MARGIN_RADII = 3.0


def suspicious_fit(
    ell: Ellipse | None, edges: NDArray[np.float64], n_selected: int, solidity: float, params: SplitParams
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


def could_be_cluster(outer: NDArray[np.int32], area: float, solidity: float, params: SplitParams) -> bool:
    """Whether a blob (outer contour, filled area px, solidity) is solid and round enough to be a cluster of
    at most split_max_fruit fruit (split_min_solidity, split_min_fill); else it is never tested."""
    if solidity < params.split_min_solidity:
        return False
    _, r_enc = cv2.minEnclosingCircle(outer)
    return area >= params.split_min_fill * np.pi * (float(r_enc) + 0.5) ** 2


def thick(filled: NDArray[np.uint8], params: SplitParams) -> bool:
    """Whether the blob holds a disc of radius split_min_radius_px (thin shapes such as stems never split)."""
    padded = cv2.copyMakeBorder(filled, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)  # np.pad costs ~20x more
    dist = cv2.distanceTransform(padded, cv2.DIST_L2, 3)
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


def _batch_circles(points: NDArray[np.float64], masks: NDArray[np.bool_]) -> NDArray[np.float64]:
    """Least-squares (Kasa) circle (cx, cy, r) on the points of each mask row (K, N) at once; NaN rows when
    degenerate (fits.fit_circle, one row at a time)."""
    m = np.add.reduce(points, axis=0) / len(points)
    x, y = points[:, 0] - m[0], points[:, 1] - m[1]
    z = x * x + y * y
    feats = np.stack([np.ones_like(x), x, y, x * x, x * y, y * y, z, x * z, y * z], axis=1)
    s1, sx, sy, sxx, sxy, syy, sz, sxz, syz = (masks.astype(np.float64) @ feats).T
    a = np.stack([np.stack([sxx, sxy, sx], -1), np.stack([sxy, syy, sy], -1), np.stack([sx, sy, s1], -1)], 1)
    b = np.stack([sxz, syz, sz], -1)
    det = np.linalg.det(a)
    good = np.abs(det) > 1e-12 * np.maximum(np.abs(sxx * syy * s1), 1e-300)
    sol = np.full((len(masks), 3), np.nan)
    if np.any(good):
        sol[good] = np.linalg.solve(a[good], b[good][:, :, None])[:, :, 0]
    cx, cy = 0.5 * sol[:, 0], 0.5 * sol[:, 1]
    r2 = sol[:, 2] + cx * cx + cy * cy
    r = np.sqrt(np.where(r2 > 0, r2, np.nan))
    return np.stack([cx + m[0], cy + m[1], r], axis=1)


class _Support:
    """Where a fruit's disc may lie: on the blob, on `hidden` pixels (another group's fruit) or off the image
    (either when given), as one mask covering every disc the cluster test can sample (the blob's box and
    SUPPORT_MARGIN_RADII largest radii around it)."""

    def __init__(
        self,
        inside: NDArray[np.bool_],
        origin: tuple[int, int],
        hidden: tuple[NDArray[np.bool_], tuple[int, int]] | None,
        image_hw: tuple[int, int] | None,
        r_hi: float,
    ) -> None:
        m = int(np.ceil(SUPPORT_MARGIN_RADII * r_hi)) + 2
        h, w = inside.shape
        ox, oy = origin[0] - m, origin[1] - m
        mask = np.zeros((h + 2 * m, w + 2 * m), dtype=bool)
        mask[m : m + h, m : m + w] = inside
        if hidden is not None:
            hm, (hx, hy) = hidden
            x0, y0 = max(hx, ox), max(hy, oy)
            x1, y1 = min(hx + hm.shape[1], ox + mask.shape[1]), min(hy + hm.shape[0], oy + mask.shape[0])
            if x1 > x0 and y1 > y0:
                mask[y0 - oy : y1 - oy, x0 - ox : x1 - ox] |= hm[y0 - hy : y1 - hy, x0 - hx : x1 - hx]
        if image_hw is not None:
            ih, iw = image_hw
            mask[: max(-oy, 0)] = True
            mask[max(ih - oy, 0) :] = True
            mask[:, : max(-ox, 0)] = True
            mask[:, max(iw - ox, 0) :] = True
        self.mask, self.origin = mask, (ox, oy)

    def disc_on(self, circ: NDArray[np.float64]) -> NDArray[np.float64]:
        """Per circle (K, 3): fraction of its disc samples where the disc may lie."""
        samples = (circ[:, None, :2] + _DISC_PATTERN[None, :, :] * circ[:, None, 2:3]).reshape(-1, 2)
        return np.asarray(_on_mask(samples, self.mask, self.origin).reshape(len(circ), -1).mean(axis=1), dtype=float)

    def on(self, samples: NDArray[np.float64]) -> NDArray[np.bool_]:
        return _on_mask(samples, self.mask, self.origin)


def _prescreen(
    points: NDArray[np.float64],
    circ: NDArray[np.float64],
    inliers: NDArray[np.bool_],
    support: _Support,
    min_inside: float,
    params: SegmentationParams,
) -> NDArray[np.bool_]:
    """Which circle hypotheses (K, 3) could refine to a fruit: a disc mostly off the blob is dropped as it is
    (PRESCREEN_DISC_SLACK below the refined test); the rest are refitted once on their inliers (the first
    step of _refine_fruit) and must pass the arc and disc tests of _ransac_fruit, all hypotheses at once."""
    ok = support.disc_on(circ) >= min_inside - PRESCREEN_DISC_SLACK
    idx = np.nonzero(ok)[0]
    if len(idx) == 0:
        return ok
    fit = _batch_circles(points, inliers[idx])
    valid = np.asarray(np.isfinite(fit).all(axis=1), dtype=bool)
    fit = np.where(valid[:, None], fit, circ[idx])
    k = len(fit)
    p32, f32 = points.astype(np.float32), fit.astype(np.float32)
    dx, dy = p32[None, :, 0] - f32[:, 0:1], p32[None, :, 1] - f32[:, 1:2]
    strict = np.asarray(np.abs(np.hypot(dx, dy) - f32[:, 2:3]) <= params.split_inlier_px, dtype=bool)
    bins = (np.floor((np.arctan2(dy, dx) + np.float32(np.pi)) * np.float32(_ARC_BINS / (2.0 * np.pi)))
            .astype(np.int64) % _ARC_BINS)
    rows = np.broadcast_to(np.arange(k)[:, None] * _ARC_BINS, bins.shape)
    hist = np.bincount((rows + bins)[strict], minlength=k * _ARC_BINS).reshape(k, _ARC_BINS)
    arc = np.count_nonzero(hist, axis=1) / _ARC_BINS
    good = valid & (arc * 360.0 >= PRESCREEN_SLACK * params.split_min_arc_deg)
    good &= support.disc_on(fit) >= min_inside - (1.0 - PRESCREEN_SLACK)
    ok[idx] = good
    return ok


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


def _fit_shaped(points: NDArray[np.float64], shape: Ellipse) -> Ellipse | None:
    """Least-squares ellipse with the axis ratio and angle of `shape` (a circle fit in its normalised frame)."""
    ca, sa = math.cos(shape.angle_rad), math.sin(shape.angle_rad)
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
        return min(max(params.split_hypothesis_frac * radius, params.split_inlier_px), 2 * params.split_inlier_px)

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
    n_best, gain = int(np.count_nonzero(inl)), params.split_ellipse_gain  # an ellipse must explain more than the circle
    for _ in range(2):
        if free or shape is None:
            e = fit_ellipse(points[inl], params.min_fit_points)
        else:
            e = _fit_shaped(points[inl], shape)
        if e is None or e.semi_major > params.split_max_axis_ratio * e.semi_minor:
            break
        inl_e = np.abs(ellipse_inset_px(e, points)) <= params.split_inlier_px
        n_e = int(np.count_nonzero(inl_e))
        if n_e < gain * n_best:
            break
        ell, inl, n_best, gain = e, inl_e, n_e, 1.0
    return ell, inl


def _ransac_fruit(
    points: NDArray[np.float64],
    inside: NDArray[np.bool_],
    origin: tuple[int, int],
    support: _Support,
    taken: list[Ellipse],
    r_lo: float,
    r_hi: float,
    rng: np.random.Generator,
    params: SegmentationParams,
) -> tuple[Ellipse, NDArray[np.bool_]] | None:
    """Best fruit outline (ellipse, inlier mask over points) among RANSAC circles that pass the fruit
    tests (radius, arc, inlier density, disc inside the blob and not mostly inside `taken` fruit). Disc
    samples where `support` says a disc may be hidden (another group's fruit, off the image) count towards
    the inside fraction."""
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
    # A fruit needs split_min_density x 8 r x (split_min_arc_deg / 360) inliers: hypotheses with less than
    # half of that (their tolerance is the wider one) cannot refine to a fruit and are never refined.
    need = HYPOTHESIS_SLACK * params.split_min_density * 8.0 * circ[:, 2] * params.split_min_arc_deg / 360.0
    score = np.where(score >= need, score, 0)
    order = np.argsort(-score, kind="stable")[: PRESCREEN_FACTOR * params.split_refine]
    order = order[score[order] >= params.min_fit_points]
    if len(order) == 0:
        return None
    min_inside = params.split_min_inside if taken else params.split_min_inside_first
    ok = _prescreen(points, circ[order], dist[order] <= tol[order], support, min_inside, params)
    passed = np.zeros_like(score)
    passed[order[ok]] = score[order[ok]]  # only pre-screened hypotheses that pass are refined
    score = passed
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
            np.hypot(ell.cx - t.cx, ell.cy - t.cy) < params.split_min_separation * max(r, mean_radius(t))
            for t in taken
        ):
            continue  # (nearly) concentric with a fruit already found: the same fruit fitted again
        samples = _disc_samples(ell)
        free = np.ones(len(samples), dtype=bool)
        for t in taken:
            free &= ellipse_inset_px(t, samples) < 0.0
        in_blob = _on_mask(samples, inside, origin)
        on = support.on(samples)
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
    hidden_origin: tuple[int, int] | None = None,
) -> list[tuple[Ellipse, NDArray[np.float64]]]:
    """Fruit outlines (near-circular ellipse, inlier outline points) of a cluster blob, least occluded first.

    `outline` are the blob's crack points (image px), `inside` its filled mask in the ROI at `origin`.
    Each found fruit's inliers and the outline inside it are removed before the next fit; at most
    params.split_max_fruit fruit. The result is empty unless the fruit found cover split_min_cover of the
    blob. Deterministic (RNG seeded with params.split_seed). `hidden` (ROI mask, pixels of another colour
    group, at `hidden_origin`, default `origin`) and `image_hw` (the image size), if given, mark where a fruit's
    disc may be hidden (see _ransac_fruit); the caller passes them when params.split_hidden_other_groups is set.
    """
    hid = None if hidden is None else (hidden, origin if hidden_origin is None else hidden_origin)
    rng = np.random.default_rng(params.split_seed)
    area = int(inside.sum())
    vv, uu = np.nonzero(inside)
    if params.split_max_radius_frac > 0 and len(vv) >= 3:
        _, r_enc = cv2.minEnclosingCircle(np.stack([uu, vv], axis=1).astype(np.float32))
        r_hi = params.split_max_radius_frac * max(float(r_enc) + 0.5, float(np.sqrt(area / np.pi)))
    else:
        r_hi = 1.05 * float(np.sqrt(area / np.pi))
    r_lo = params.split_min_radius_px
    support = _Support(inside, origin, hid, image_hw, r_hi)
    out: list[tuple[Ellipse, NDArray[np.float64]]] = []
    pts = outline
    for _ in range(params.split_max_fruit):
        if len(pts) < params.split_min_density * 8.0 * r_lo * params.split_min_arc_deg / 360.0:
            break  # too little outline left for another fruit's arc
        found = _ransac_fruit(pts, inside, origin, support, [e for e, _ in out], r_lo, r_hi, rng, params)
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
