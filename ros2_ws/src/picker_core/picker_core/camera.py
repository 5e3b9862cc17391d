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
    """Pinhole camera; `tx` is P[0,3] (= -fx*B for a right stereo camera). `d` is the lens distortion of
    the raw image (camera_info D, plumb_bob k1, k2, p1, p2, k3; empty = none): `rectify` maps a raw image
    to the pinhole image that project/ray/backproject describe."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    tx: float = 0.0
    d: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0:
            raise CameraModelError(f"image size must be positive, got {self.width}x{self.height}")
        if not (np.isfinite(self.fx) and np.isfinite(self.fy) and self.fx > 0 and self.fy > 0):
            raise CameraModelError(f"focal lengths must be finite and > 0, got fx={self.fx} fy={self.fy}")

    @property
    def distorted(self) -> bool:
        return any(v != 0.0 for v in self.d)

    def rectify(self, image: NDArray[np.uint8]) -> NDArray[np.uint8]:
        """The pinhole (undistorted) image of a raw image taken through the lens `d`; the image itself when
        there is no distortion. The remap tables are cached per model."""
        if not self.distorted:
            return image
        mx, my = _rectify_maps(self)
        import cv2  # noqa: PLC0415 - only distorted cameras need OpenCV here

        out = np.asarray(cv2.remap(image, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE), np.uint8)
        return out

    def distort_points(self, uv: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pinhole pixels (N,2) to where the lens puts them in the raw image (plumb_bob)."""
        q = np.atleast_2d(np.asarray(uv, dtype=float))
        x, y = (q[:, 0] - self.cx) / self.fx, (q[:, 1] - self.cy) / self.fy
        xd, yd = plumb_bob(x, y, self.d)
        return np.stack([xd * self.fx + self.cx, yd * self.fy + self.cy], axis=1)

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


def plumb_bob(
    x: NDArray[np.float64], y: NDArray[np.float64], d: tuple[float, ...]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """OpenCV's plumb_bob distortion of normalised image coordinates (d = k1, k2, p1, p2[, k3])."""
    k1, k2, p1, p2, k3 = (tuple(d) + (0.0,) * 5)[:5]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return (
        x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
        y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
    )


_MAPS: dict[PinholeCamera, tuple[NDArray[np.float32], NDArray[np.float32]]] = {}


def _rectify_maps(cam: PinholeCamera) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """For every pinhole pixel, where it is in the raw (distorted) image."""
    if cam not in _MAPS:
        if len(_MAPS) > 16:
            _MAPS.clear()
        u, v = np.meshgrid(np.arange(cam.width, dtype=float), np.arange(cam.height, dtype=float))
        xd, yd = plumb_bob((u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, cam.d)
        _MAPS[cam] = ((xd * cam.fx + cam.cx).astype(np.float32), (yd * cam.fy + cam.cy).astype(np.float32))
    return _MAPS[cam]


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
