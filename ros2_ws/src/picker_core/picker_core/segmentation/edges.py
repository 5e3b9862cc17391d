"""Sub-pixel outline points of a blob and the ones that belong to the fruit, not to an occluder.

Edge points are the "cracks" between an inside and an outside pixel (midpoint of the two pixel centres):
unbiased for the true edge, unlike the boundary pixel centres of cv2.findContours (half a pixel inside).
Occlusion (App. A of Mehta & Burks 2014): a convex occluder (leaf, stem) dents the fruit blob, and a
straight one cuts a chord. Only edge points on the blob's convex hull and not on a long hull edge (a
chord or a bridge over a dent) are kept for fitting.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from picker_core.segmentation.params import EdgeParams


def crack_points(mask: NDArray[np.bool_], offset_xy: tuple[int, int] = (0, 0)) -> NDArray[np.float64]:
    """Midpoints between 4-neighbour inside/outside pixel centres (M, 2) in (u, v), shifted by offset."""
    m = mask.astype(bool)
    hy, hx = np.nonzero(m[:, :-1] != m[:, 1:])
    vy, vx = np.nonzero(m[:-1, :] != m[1:, :])
    u = np.concatenate([hx + 0.5, vx.astype(float)]) + offset_xy[0]
    v = np.concatenate([hy.astype(float), vy + 0.5]) + offset_xy[1]
    return np.stack([u, v], axis=1)


def hull_edge_tests(
    points: NDArray[np.float64], radius_px: float, params: EdgeParams
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]] | None:
    """Per edge point: (on the convex hull, its hull edge is longer than a fruit arc allows); None if no hull."""
    if len(points) < 3:
        return None
    hull = cv2.convexHull(points.astype(np.float32)).reshape(-1, 2).astype(float)
    k = len(hull)
    if k < 3:
        return None
    # Each point belongs to the hull edge that the ray from the hull centroid through it crosses (points
    # near the hull are nearest that edge; points deep inside a dent face a long bridge edge anyway).
    cx, cy = (np.add.reduce(hull, axis=0) / k).tolist()
    ang = np.arctan2(hull[:, 1] - cy, hull[:, 0] - cx)
    order = ang.argsort()
    hull, ang = hull[order], ang[order]
    edge = np.empty_like(hull)
    edge[:-1] = hull[1:] - hull[:-1]
    edge[-1] = hull[0] - hull[-1]
    length = np.sqrt(edge[:, 0] * edge[:, 0] + edge[:, 1] * edge[:, 1])
    den = np.maximum(length, 1e-12)
    nearest = (ang.searchsorted(np.arctan2(points[:, 1] - cy, points[:, 0] - cx), side="right") - 1) % k
    d = points - hull[nearest]
    e = edge[nearest]
    dn = den[nearest]
    dmin = np.abs(d[:, 0] * (-e[:, 1] / dn) + d[:, 1] * (e[:, 0] / dn))
    chord_len = max(params.chord_min_px, math.sqrt(8.0 * radius_px * params.chord_sagitta_px))
    return dmin <= params.hull_tol_px, length[nearest] > chord_len


def hull_edge_tests_reference(
    points: NDArray[np.float64], radius_px: float, params: EdgeParams
) -> tuple[NDArray[np.bool_], NDArray[np.bool_]] | None:
    """The reference of hull_edge_tests (the same tests, written plainly; slower)."""
    if len(points) < 3:
        return None
    hull = cv2.convexHull(points.astype(np.float32)).reshape(-1, 2).astype(float)
    if len(hull) < 3:
        return None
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
    points: NDArray[np.float64], radius_px: float, params: EdgeParams
) -> NDArray[np.float64]:
    """Keep the edge points that lie on the convex hull and not along a chord or a bridge over a dent."""
    tests = hull_edge_tests(points, radius_px, params)
    if tests is None:
        return points
    on_hull, long_edge = tests
    return points[on_hull & ~long_edge]


def drop_chord_edges(
    points: NDArray[np.float64], radius_px: float, params: EdgeParams
) -> NDArray[np.float64]:
    """Drop only the edge points along a long straight hull edge (an occluder's chord); unlike
    select_fruit_edges keep those inside the hull (the notches between the fruit of a cluster)."""
    tests = hull_edge_tests(points, radius_px, params)
    if tests is None:
        return points
    on_hull, long_edge = tests
    return points[~(on_hull & long_edge)]


def edge_contrast(rgb: NDArray[np.uint8], edge_uv: NDArray[np.float64]) -> float:
    """Mean RGB L1 difference between the two pixels on either side of each crack point (points that are not
    cracks, such as the pixel centres of an occluding edge inside a blob, are left out)."""
    u, v = edge_uv[:, 0], edge_uv[:, 1]
    horiz = (u % 1.0) != 0.0  # (x + 0.5, y): pixels (x, y) and (x + 1, y)
    crack = horiz != ((v % 1.0) != 0.0)
    if not crack.all():
        u, v, horiz = u[crack], v[crack], horiz[crack]
    if len(u) == 0:
        return 0.0
    ua = np.where(horiz, np.floor(u), u).astype(int)
    va = np.where(horiz, v, np.floor(v)).astype(int)
    ub = np.where(horiz, ua + 1, ua)
    vb = np.where(horiz, va, va + 1)
    a = rgb[va, ua].astype(np.int32)
    b = rgb[vb, ub].astype(np.int32)
    return float(np.abs(a - b).sum(axis=1).mean())
