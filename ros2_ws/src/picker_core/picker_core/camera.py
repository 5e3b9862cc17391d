"""Pinhole camera model shared by the simulator (rendering) and perception (projection, ranging).

Conventions: ROS optical frame (z forward, x right, y down), pixels (u right, v down), pixel centres
at integer coordinates (OpenCV convention: the centre of the top-left pixel is (0, 0)).
Units: metres and pixels. This module has no rclpy import; nodes build a `PinholeCamera` once from a
CameraInfo message (see picker_common.images.camera_from_info) and then use plain math.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


class CameraModelError(ValueError):
    """A camera model is inconsistent or a projection is impossible."""


@dataclass(frozen=True)
class PinholeCamera:
    """Distortion-free pinhole camera; `tx` is P[0,3] (= -fx*B for a right stereo camera)."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    tx: float = 0.0

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise CameraModelError(f"image size must be positive, got {self.width}x{self.height}")
        if not (np.isfinite(self.fx) and np.isfinite(self.fy) and self.fx > 0 and self.fy > 0):
            raise CameraModelError(f"focal lengths must be finite and > 0, got fx={self.fx} fy={self.fy}")

    @classmethod
    def from_fov(cls, width: int, height: int, hfov_rad: float) -> PinholeCamera:
        """Square pixels, principal point at the image centre."""
        fx = (width / 2.0) / np.tan(hfov_rad / 2.0)
        return cls(width, height, fx, fx, (width - 1) / 2.0, (height - 1) / 2.0)

    @property
    def K(self) -> NDArray[np.float64]:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def P(self) -> NDArray[np.float64]:
        return np.array(
            [[self.fx, 0.0, self.cx, self.tx], [0.0, self.fy, self.cy, 0.0], [0.0, 0.0, 1.0, 0.0]]
        )

    @property
    def baseline_m(self) -> float:
        """Stereo baseline implied by tx (0 for a left or mono camera)."""
        return -self.tx / self.fx

    @property
    def vfov_rad(self) -> float:
        return float(2.0 * np.arctan((self.height / 2.0) / self.fy))

    @property
    def hfov_rad(self) -> float:
        return float(2.0 * np.arctan((self.width / 2.0) / self.fx))

    def project(self, points_cam: NDArray[np.float64]) -> NDArray[np.float64]:
        """Project (N,3) points in this camera's optical frame to (N,2) pixels. z must be > 0."""
        p = np.atleast_2d(np.asarray(points_cam, dtype=float))
        z = p[:, 2]
        if np.any(z <= 0):
            raise CameraModelError("cannot project points at or behind the camera (z <= 0)")
        u = self.fx * p[:, 0] / z + self.cx
        v = self.fy * p[:, 1] / z + self.cy
        return np.stack([u, v], axis=1)

    def ray(self, uv: NDArray[np.float64]) -> NDArray[np.float64]:
        """(N,2) pixels to (N,3) rays with z = 1 in the optical frame (eq. 8: A^-1 [u v 1]^T)."""
        q = np.atleast_2d(np.asarray(uv, dtype=float))
        return np.stack(
            [(q[:, 0] - self.cx) / self.fx, (q[:, 1] - self.cy) / self.fy, np.ones(len(q))], axis=1
        )

    def backproject(self, uv: NDArray[np.float64], depth: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """Pixels and depth along the optical axis (m) to (N,3) points in the optical frame."""
        return self.ray(uv) * np.asarray(depth, dtype=float).reshape(-1, 1)

    def gl_projection_matrix(self, near: float, far: float) -> NDArray[np.float64]:
        """Column-major-flattenable OpenGL projection matrix that renders exactly this K.

        Returned as a 4x4 row-major matrix for clip = M @ [x, y, z, 1] in the OpenGL camera frame
        (x right, y up, looking down -z). Pixel centres land on integer (u, v) like OpenCV.
        """
        w, h = float(self.width), float(self.height)
        m = np.zeros((4, 4))
        m[0, 0] = 2.0 * self.fx / w
        m[1, 1] = 2.0 * self.fy / h
        # u = fx x/z + cx with pixel centres at integers: NDC x = (2(u + 0.5)/w) - 1.
        m[0, 2] = 1.0 - 2.0 * (self.cx + 0.5) / w
        m[1, 2] = 2.0 * (self.cy + 0.5) / h - 1.0
        m[2, 2] = -(far + near) / (far - near)
        m[2, 3] = -2.0 * far * near / (far - near)
        m[3, 2] = -1.0
        return m


@dataclass(frozen=True)
class StereoCamera:
    """A rectified pair: right camera displaced by +baseline along the left camera's x axis."""

    left: PinholeCamera
    right: PinholeCamera

    def __post_init__(self) -> None:
        if (self.left.width, self.left.height) != (self.right.width, self.right.height):
            raise CameraModelError("left and right image sizes differ")
        if self.baseline_m <= 0:
            raise CameraModelError(f"right camera P[0,3] must be -fx*B with B > 0, got tx={self.right.tx}")

    @property
    def baseline_m(self) -> float:
        return self.right.baseline_m

    def depth_from_disparity(self, disparity_px: NDArray[np.float64] | float) -> NDArray[np.float64]:
        """z = fx*B/d (m); d must be > 0."""
        d = np.asarray(disparity_px, dtype=float)
        if np.any(d <= 0):
            raise CameraModelError("disparity must be > 0")
        return self.left.fx * self.baseline_m / d

    def triangulate(self, uv_left: NDArray[np.float64], disparity_px: NDArray[np.float64]) -> NDArray[np.float64]:
        """Shi eq. 10 in the left optical frame: z = fB/d, x = B(u_l - cx)/d, y = B(v - cy)/d * fx/fy."""
        uv = np.atleast_2d(np.asarray(uv_left, dtype=float))
        d = np.asarray(disparity_px, dtype=float).reshape(-1)
        z = self.depth_from_disparity(d)
        return self.left.backproject(uv, z)
