"""Ellipse and circle fits to outline points, and the signed distance of points to an ellipse.

The fitted ellipse centre, not the raw centroid, is the fruit centre; `fit_trimmed` drops what is left of
an occluder's edge (points far inside the first fit) and of stems or leaf tips (far outside) and refits.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.params import FitParams
from picker_core.silhouette import Ellipse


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


def fit_ellipse(points: NDArray[np.float64], min_points: int) -> Ellipse | None:
    """cv2.fitEllipse on at least max(min_points, 5) points; None when it fails or is degenerate."""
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


def fit_trimmed(
    edges: NDArray[np.float64], params: FitParams
) -> tuple[NDArray[np.float64], Ellipse | None]:
    """Ellipse fit, then drop points far inside (occluder edges) or outside (stems) and refit."""
    ell = fit_ellipse(edges, params.min_fit_points)
    for _ in range(params.trim_iterations):
        if ell is None:
            break
        inset = ellipse_inset_px(ell, edges)
        inner = (inset > params.trim_px) | (inset < -params.trim_outside_px)
        if not inner.any() or len(edges) - int(inner.sum()) < params.min_fit_points:
            break
        edges = edges[~inner]
        ell = fit_ellipse(edges, params.min_fit_points)
    return edges, ell


def mean_radius(ell: Ellipse) -> float:
    """Radius of the circle of the ellipse's area (px)."""
    return float(np.sqrt(ell.semi_major * ell.semi_minor))


def fit_circle(
    points: NDArray[np.float64], weights: NDArray[np.float64] | None = None
) -> tuple[float, float, float] | None:
    """Algebraic (optionally weighted) least-squares circle (Kasa) through (N, 2) points: (cx, cy, r), None
    if degenerate. Solved from the 3x3 normal equations of the centred points by Cramer's rule (the
    solution of fit_circle_lstsq to rounding: tests/unit/test_segmentation_fast.py)."""
    n = len(points)
    if n < 3:
        return None
    m = np.add.reduce(points, axis=0) / n
    a = np.empty((n, 4))
    a[:, :2] = points - m
    a[:, 2] = 1.0
    a[:, 3] = a[:, 0] * a[:, 0] + a[:, 1] * a[:, 1]
    aw = a if weights is None else a * weights[:, None]
    (sxx, sxy, sx), (_, syy, sy), (_, _, s1), (rx, ry, r1) = (aw.T @ a[:, :3]).tolist()
    det = sxx * (syy * s1 - sy * sy) - sxy * (sxy * s1 - sy * sx) + sx * (sxy * sy - syy * sx)
    if not abs(det) > 1e-12 * max(abs(sxx * syy * s1), 1e-300):
        return None
    u = (rx * (syy * s1 - sy * sy) - sxy * (ry * s1 - sy * r1) + sx * (ry * sy - syy * r1)) / det
    v = (sxx * (ry * s1 - sy * r1) - rx * (sxy * s1 - sy * sx) + sx * (sxy * r1 - ry * sx)) / det
    w = (sxx * (syy * r1 - ry * sy) - sxy * (sxy * r1 - ry * sx) + rx * (sxy * sy - syy * sx)) / det
    cx, cy = 0.5 * u, 0.5 * v
    r2 = w + cx * cx + cy * cy
    if not (math.isfinite(r2) and r2 > 0):
        return None
    return float(cx + m[0]), float(cy + m[1]), math.sqrt(r2)


def fit_circle_lstsq(
    points: NDArray[np.float64], weights: NDArray[np.float64] | None = None
) -> tuple[float, float, float] | None:
    """The reference of fit_circle: the same circle by an SVD least-squares solve (slower)."""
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
