"""Sphere silhouettes under a pinhole camera: the exact projection and its inverse (the viewing cone).

A sphere of radius R whose centre is at range rho from the camera centre is seen under a circular cone
of half-angle alpha = asin(R / rho) around the ray to its centre. In the image that cone is an ellipse
(a circle only on the optical axis): the blob centre is not the projection of the sphere centre, and
f*D/d_image is sqrt(rho^2 - R^2), not rho. Fitting the cone itself undoes both effects exactly: the unit
rays through the silhouette edge lie on a small circle of the unit sphere, i.e. on the plane
n . r = cos(alpha), so a total-least-squares plane fit to the unit rays gives the axis n and alpha.
A partial (occluded) arc still determines the plane, which is why the fit works on visible contours.

Units: pixels for image quantities, radians for angles, metres for the sphere. Optical frame (z forward).
No rclpy import.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from picker_core.camera import PinholeCamera


class SilhouetteFitError(ValueError):
    """The silhouette points do not determine a viewing cone (too few, degenerate, behind the camera)."""


@dataclass(frozen=True)
class Ellipse:
    """Image ellipse: centre, semi-axes (px, major >= minor), major-axis angle from +u towards +v (rad)."""

    cx: float
    cy: float
    semi_major: float
    semi_minor: float
    angle_rad: float

    @property
    def area(self) -> float:
        return float(np.pi * self.semi_major * self.semi_minor)

    @property
    def eccentricity(self) -> float:
        if self.semi_major <= 0:
            return 0.0
        ratio = min(1.0, self.semi_minor / self.semi_major)
        return float(np.sqrt(1.0 - ratio * ratio))

    @property
    def center(self) -> tuple[float, float]:
        return (self.cx, self.cy)

    def axis_lengths_xy(self) -> tuple[float, float]:
        """Full axis lengths (px) ordered as (axis closer to image u, axis closer to image v)."""
        c = abs(np.cos(self.angle_rad))
        if c >= np.sqrt(0.5):
            return (2.0 * self.semi_major, 2.0 * self.semi_minor)
        return (2.0 * self.semi_minor, 2.0 * self.semi_major)

    def points(self, n: int) -> NDArray[np.float64]:
        """n points (N,2) on the ellipse, evenly spaced in the parametric angle."""
        t = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
        ca, sa = np.cos(self.angle_rad), np.sin(self.angle_rad)
        x = self.semi_major * np.cos(t)
        y = self.semi_minor * np.sin(t)
        return np.stack([self.cx + ca * x - sa * y, self.cy + sa * x + ca * y], axis=1)

    @classmethod
    def from_cv2(cls, rect: tuple[Sequence[float], Sequence[float], float]) -> Ellipse:
        """From cv2.fitEllipse's ((cx, cy), (width, height), angle_deg); width/height are full axes."""
        (cx, cy), (w, h), ang = rect
        if w >= h:
            return cls(float(cx), float(cy), float(w) / 2.0, float(h) / 2.0, _wrap_half_pi(np.deg2rad(ang)))
        return cls(
            float(cx), float(cy), float(h) / 2.0, float(w) / 2.0, _wrap_half_pi(np.deg2rad(ang + 90.0))
        )


def _wrap_half_pi(angle_rad: float) -> float:
    """An axis direction is defined modulo pi: map to (-pi/2, pi/2]."""
    a = float(np.mod(angle_rad + np.pi / 2, np.pi) - np.pi / 2)
    return a if a > -np.pi / 2 else a + np.pi


def conic_to_ellipse(conic: NDArray[np.float64]) -> Ellipse:
    """Ellipse from a symmetric 3x3 conic C with [u v 1] C [u v 1]^T = 0."""
    c = np.asarray(conic, dtype=float)
    m2 = c[:2, :2]
    try:
        centre = np.linalg.solve(m2, -c[:2, 2])
    except np.linalg.LinAlgError as exc:
        raise SilhouetteFitError("conic has no centre (parabola or degenerate)") from exc
    h = np.append(centre, 1.0)
    f0 = float(h @ c @ h)
    lam, vec = np.linalg.eigh(m2)
    if not (lam[0] * lam[1] > 0 and f0 * lam[0] < 0):
        raise SilhouetteFitError(f"conic is not a real ellipse (eigenvalues {lam}, value at centre {f0:.3g})")
    axes = np.sqrt(-f0 / lam)  # eigh sorts ascending: for lam < 0 flip so that major comes first
    order = np.argsort(-axes)
    major_vec = vec[:, order[0]]
    angle = _wrap_half_pi(float(np.arctan2(major_vec[1], major_vec[0])))
    return Ellipse(float(centre[0]), float(centre[1]), float(axes[order[0]]), float(axes[order[1]]), angle)


def _cone_conic(
    axis_cam: NDArray[np.float64], half_angle_rad: float, camera: PinholeCamera
) -> NDArray[np.float64]:
    a = np.asarray(axis_cam, dtype=float)
    a = a / np.linalg.norm(a)
    m3 = np.outer(a, a) - np.cos(half_angle_rad) ** 2 * np.eye(3)
    k_inv = np.linalg.inv(camera.K)
    return k_inv.T @ m3 @ k_inv


def cone_image_ellipse(
    axis_cam: NDArray[np.float64], half_angle_rad: float, camera: PinholeCamera
) -> Ellipse:
    """Image ellipse of a circular viewing cone (axis in the optical frame, half-angle in rad)."""
    a = np.asarray(axis_cam, dtype=float)
    a = a / np.linalg.norm(a)
    if np.arccos(np.clip(a[2], -1.0, 1.0)) + half_angle_rad >= np.pi / 2:
        raise SilhouetteFitError("cone reaches the camera plane: its image is not an ellipse")
    return conic_to_ellipse(_cone_conic(a, half_angle_rad, camera))


def sphere_image_ellipse(centre_cam: NDArray[np.float64], radius_m: float, camera: PinholeCamera) -> Ellipse:
    """Exact image of a sphere (centre in the optical frame, m) under the pinhole camera."""
    c = np.asarray(centre_cam, dtype=float)
    rho = float(np.linalg.norm(c))
    if rho <= radius_m:
        raise SilhouetteFitError(
            f"camera is inside the sphere (range {rho:.4f} m <= radius {radius_m:.4f} m)"
        )
    return cone_image_ellipse(c / rho, float(np.arcsin(radius_m / rho)), camera)


def sphere_image_centre(
    centre_cam: NDArray[np.float64], radius_m: float, camera: PinholeCamera
) -> tuple[float, float]:
    """Centre (u, v) px of sphere_image_ellipse in closed form: the silhouette cone of half-angle alpha
    around a ray at angle theta from the optical axis meets the normalised image plane in an ellipse whose
    major axis runs radially from tan(theta - alpha) to tan(theta + alpha); pixels are an affine map of that
    plane (tests/unit/test_segmentation_fast.py holds it to the conic's centre)."""
    x, y, z = (float(v) for v in centre_cam)
    rho = math.sqrt(x * x + y * y + z * z)
    if rho <= radius_m or z <= 0:
        raise SilhouetteFitError(f"sphere is not in front of the camera (range {rho:.4f} m, radius {radius_m:.4f} m)")
    xn, yn = x / z, y / z
    r = math.hypot(xn, yn)
    if r < 1e-12:
        return camera.cx, camera.cy
    theta, alpha = math.atan(r), math.asin(radius_m / rho)
    if theta + alpha >= math.pi / 2:
        raise SilhouetteFitError("cone reaches the camera plane: its image is not an ellipse")
    rc = 0.5 * (math.tan(theta - alpha) + math.tan(theta + alpha)) / r
    return camera.cx + camera.fx * xn * rc, camera.cy + camera.fy * yn * rc


def sphere_mask(centre_cam: NDArray[np.float64], radius_m: float, camera: PinholeCamera) -> NDArray[np.bool_]:
    """Exact rasterisation (pixel centre inside the silhouette) of a sphere, full image size."""
    mask = np.zeros((camera.height, camera.width), dtype=bool)
    c = np.asarray(centre_cam, dtype=float)
    rho = float(np.linalg.norm(c))
    if rho <= radius_m or c[2] <= 0:
        raise SilhouetteFitError("sphere is not fully in front of the camera")
    ell = sphere_image_ellipse(c, radius_m, camera)
    r = ell.semi_major + 2.0
    u0, u1 = int(np.floor(ell.cx - r)), int(np.ceil(ell.cx + r))
    v0, v1 = int(np.floor(ell.cy - r)), int(np.ceil(ell.cy + r))
    u0, v0 = max(u0, 0), max(v0, 0)
    u1, v1 = min(u1, camera.width - 1), min(v1, camera.height - 1)
    if u1 < u0 or v1 < v0:
        return mask
    uu, vv = np.meshgrid(np.arange(u0, u1 + 1, dtype=float), np.arange(v0, v1 + 1, dtype=float))
    x = (uu - camera.cx) / camera.fx
    y = (vv - camera.cy) / camera.fy
    dot = (x * c[0] + y * c[1] + c[2]) / (rho * np.sqrt(x * x + y * y + 1.0))
    mask[v0 : v1 + 1, u0 : u1 + 1] = dot > np.sqrt(1.0 - (radius_m / rho) ** 2)
    return mask


@dataclass(frozen=True)
class ViewCone:
    """Circular viewing cone of a sphere: unit axis (optical frame) and half-angle (rad)."""

    axis: NDArray[np.float64]
    half_angle_rad: float
    rms_residual_rad: float
    n_points: int
    arc_coverage: float  # fraction (0..1) of the 360 deg around the axis that holds edge points

    def range_to_centre(self, radius_m: float) -> float:
        """Distance camera centre -> sphere centre (m) for a sphere of the given radius."""
        return float(radius_m / np.sin(self.half_angle_rad))

    def centre(self, radius_m: float) -> NDArray[np.float64]:
        """Sphere centre in the optical frame (m) for a sphere of the given radius."""
        return self.axis * self.range_to_centre(radius_m)

    def centre_uv(self, camera: PinholeCamera) -> tuple[float, float]:
        """Projection (px) of the sphere centre."""
        uv = camera.project(self.axis.reshape(1, 3))[0]
        return (float(uv[0]), float(uv[1]))

    def image_ellipse(self, camera: PinholeCamera) -> Ellipse:
        return cone_image_ellipse(self.axis, self.half_angle_rad, camera)


def _cross(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """3-vector cross product (np.cross costs ~40x more for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def fit_view_cone(
    edge_uv: NDArray[np.float64], camera: PinholeCamera, min_points: int = 6, coverage_bins: int = 36
) -> ViewCone:
    """Fit the circular viewing cone to silhouette edge points (N,2 px), occluded arcs allowed."""
    uv = np.asarray(edge_uv, dtype=float).reshape(-1, 2)
    if len(uv) < min_points:
        raise SilhouetteFitError(f"{len(uv)} edge points, need at least {min_points}")
    rays = camera.ray(uv)
    rays /= np.linalg.norm(rays, axis=1, keepdims=True)
    mean = rays.mean(axis=0)
    dev = rays - mean
    lam, vec = np.linalg.eigh(dev.T @ dev)
    if lam[1] <= 1e-12 * max(lam[2], 1e-300):
        raise SilhouetteFitError("edge points are collinear on the image: the cone is undetermined")
    n = vec[:, 0]
    if n @ mean < 0:
        n = -n
    cos_a = float(n @ mean)
    if not 0.0 < cos_a < 1.0 or n[2] <= 0:
        raise SilhouetteFitError(f"fitted cone is degenerate (cos alpha {cos_a:.6f}, axis z {n[2]:.3f})")
    alpha = float(np.arccos(cos_a))
    resid = (rays @ n - cos_a) / np.sin(alpha)
    # Coverage: angular positions of the points around the axis.
    ref = np.array([0.0, 1.0, 0.0]) if abs(n[1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    e1 = _cross(n, ref)
    e1 /= np.linalg.norm(e1)
    e2 = _cross(n, e1)
    phi = np.arctan2(rays @ e2, rays @ e1)
    bins = np.floor((phi + np.pi) / (2 * np.pi) * coverage_bins).astype(np.int64) % coverage_bins
    n_bins = int(np.count_nonzero(np.bincount(bins, minlength=coverage_bins)))  # np.unique costs ~30x more
    return ViewCone(
        axis=n,
        half_angle_rad=alpha,
        rms_residual_rad=float(np.sqrt(np.mean(resid * resid))),
        n_points=len(uv),
        arc_coverage=float(n_bins / coverage_bins),
    )
