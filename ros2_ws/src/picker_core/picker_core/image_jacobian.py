"""Image Jacobians (interaction matrices) of the hand-camera features, derived from picker_core.camera.

Conventions (the papers' signs differ from each other; these are derived here and checked by finite
differences in tests/unit/test_image_jacobian.py):
- The camera moves with body twist [v; w] expressed in its own optical frame (z forward, x right, y down);
  the observed point P = (X, Y, Z) is fixed in the world, so in the camera frame dP/dt = -v - w x P.
- Pixels u = fx X/Z + cx, v = fy Y/Z + cy (picker_core.camera.PinholeCamera).

Point feature in pixels (x = X/Z, y = Y/Z):
    du/dt = fx * [-vx/Z + x vz/Z + x y wx - (1 + x^2) wy + y wz]
    dv/dt = fy * [-vy/Z + y vz/Z + (1 + y^2) wx - x y wy - x wz]
So a camera moving towards +x (right) moves the image of a point to the left, and moving forward spreads
points away from the principal point; Mehta 2014 eq. 23/24 and Mehta 2019 eq. 19/20 both agree with the
translational part when their u, v are read relative to the principal point.

Area feature of a sphere of radius R centred at P (small-sphere limit, normalized image units):
    a = pi R^2 D / Z^3,  D = |P|;  the pixel area is a * fx * fy.
    da/dt = (a/Z) [-x/rho^2, -y/rho^2, 3 - 1/rho^2, 3 y Z, -3 x Z, 0] . [v; w],  rho^2 = 1 + x^2 + y^2
On the optical axis this is da/dt = 2 a vz / Z: the area grows as the camera approaches (Shi's area feature).
`sphere_image_area` gives the exact area of the projected ellipse (conic of the silhouette cone).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_core.camera import CameraModelError, PinholeCamera

FloatArray = NDArray[np.float64]


def normalized_point_interaction(x: float, y: float, depth: float) -> FloatArray:
    """2x6 matrix L with d(x, y)/dt = L @ [v; w] for normalized x = X/Z, y = Y/Z at depth Z (m)."""
    if not (math.isfinite(depth) and depth > 0.0):
        raise CameraModelError(f"point depth must be finite and > 0, got {depth}")
    iz = 1.0 / depth
    return np.array(
        [
            [-iz, 0.0, x * iz, x * y, -(1.0 + x * x), y],
            [0.0, -iz, y * iz, 1.0 + y * y, -x * y, -x],
        ]
    )


def point_interaction(camera: PinholeCamera, uv: ArrayLike, depth: float) -> FloatArray:
    """2x6 pixel interaction matrix: d(u, v)/dt (px/s) = L @ [v (m/s); w (rad/s)] (camera body twist)."""
    u, v = (float(a) for a in np.asarray(uv, dtype=float).reshape(2))
    x = (u - camera.cx) / camera.fx
    y = (v - camera.cy) / camera.fy
    return np.diag([camera.fx, camera.fy]) @ normalized_point_interaction(x, y, depth)


def translational_split(camera: PinholeCamera, uv: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """(J1, j2) with d(u, v)/dt = (1/Z) (-J1 @ [vx, vy] + j2 * vz) for w = 0.

    J1 = diag(fx, fy) (Mehta's J'_v) and j2 = (u - cx, v - cy) (Mehta 2014's J''_v, 2019's -J''_v).
    """
    p = np.asarray(uv, dtype=float).reshape(2)
    return np.diag([camera.fx, camera.fy]), np.array([p[0] - camera.cx, p[1] - camera.cy])


def sphere_area_normalized(center_cam: ArrayLike, radius: float) -> float:
    """Small-sphere area model a = pi R^2 D / Z^3 in normalized image units (px^2 / (fx fy))."""
    p = np.asarray(center_cam, dtype=float).reshape(3)
    if p[2] <= 0.0:
        raise CameraModelError("sphere centre must be in front of the camera (Z > 0)")
    return float(math.pi * radius * radius * np.linalg.norm(p) / p[2] ** 3)


def sphere_area_interaction(x: float, y: float, depth: float, area: float) -> FloatArray:
    """1x6 row: d(area)/dt = L @ [v; w] for a sphere image of `area` (any unit: px^2 or normalized) whose
    centre is at normalized (x, y) and depth Z = `depth` m (see the module docstring for the derivation)."""
    if not (math.isfinite(depth) and depth > 0.0):
        raise CameraModelError(f"sphere depth must be finite and > 0, got {depth}")
    rho2 = 1.0 + x * x + y * y
    k = area / depth
    return k * np.array([-x / rho2, -y / rho2, 3.0 - 1.0 / rho2, 3.0 * y * depth, -3.0 * x * depth, 0.0])


def sphere_image_area(camera: PinholeCamera, center_cam: ArrayLike, radius: float) -> float:
    """Exact area (px^2) of the ellipse a sphere projects to (silhouette cone cut by the image plane).

    Silhouette rays m = (x, y, 1) satisfy (m.c)^2 = |m|^2 (|c|^2 - R^2): the conic M = k I - c c^T with
    k = |c|^2 - R^2; its area is pi * (-det M) / det(M_2x2)^(3/2) in normalized units.
    """
    c = np.asarray(center_cam, dtype=float).reshape(3)
    k = float(c @ c - radius * radius)
    if k <= 0.0:
        raise CameraModelError("camera is inside the sphere")
    if c[2] * c[2] <= radius * radius:
        raise CameraModelError("sphere silhouette is not an ellipse (sphere crosses the camera plane)")
    m = k * np.eye(3) - np.outer(c, c)
    det2 = float(np.linalg.det(m[:2, :2]))
    det3 = float(np.linalg.det(m))
    if det2 <= 0.0:
        raise CameraModelError("sphere silhouette is not an ellipse")
    return float(math.pi * (-det3) / det2**1.5 * camera.fx * camera.fy)
