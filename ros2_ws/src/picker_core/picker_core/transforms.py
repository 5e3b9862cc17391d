"""Rigid transforms as 4x4 homogeneous matrices, and a small frame tree (pure, no rclpy).

Naming: `a_T_b` maps coordinates in frame b to frame a (p_a = a_T_b @ p_b). Quaternions are (x, y, z, w)
like geometry_msgs. Units: metres, radians.
"""

from __future__ import annotations

import builtins
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Matrix4 = NDArray[np.float64]


class TransformError(LookupError):
    """A frame is unknown or two frames are not connected."""


def rot_x(a: float) -> NDArray[np.float64]:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> NDArray[np.float64]:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(a: float) -> NDArray[np.float64]:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rpy_to_matrix(roll: float, pitch: float, yaw: float) -> NDArray[np.float64]:
    """URDF/REP 103 fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    return rot_z(yaw) @ rot_y(pitch) @ rot_x(roll)


def make_transform(xyz: ArrayLike = (0.0, 0.0, 0.0), rotation: ArrayLike | None = None) -> Matrix4:
    """4x4 from a translation and an optional 3x3 rotation."""
    t = np.eye(4)
    if rotation is not None:
        t[:3, :3] = np.asarray(rotation, dtype=float)
    t[:3, 3] = np.asarray(xyz, dtype=float)
    return t


def invert(a_T_b: Matrix4) -> Matrix4:
    r = a_T_b[:3, :3]
    out = np.eye(4)
    out[:3, :3] = r.T
    out[:3, 3] = -r.T @ a_T_b[:3, 3]
    return out


def apply(a_T_b: Matrix4, points_b: ArrayLike) -> NDArray[np.float64]:
    """Transform (N,3) or (3,) points from frame b to frame a."""
    p = np.asarray(points_b, dtype=float)
    return p @ a_T_b[:3, :3].T + a_T_b[:3, 3]


def quaternion_to_matrix(q: ArrayLike) -> NDArray[np.float64]:
    x, y, z, w = (float(v) for v in np.asarray(q, dtype=float))
    n = x * x + y * y + z * z + w * w
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"quaternion {q!r} is not finite or has zero norm")
    s = 2.0 / n
    return np.array(
        [
            [1 - s * (y * y + z * z), s * (x * y - z * w), s * (x * z + y * w)],
            [s * (x * y + z * w), 1 - s * (x * x + z * z), s * (y * z - x * w)],
            [s * (x * z - y * w), s * (y * z + x * w), 1 - s * (x * x + y * y)],
        ]
    )


def matrix_to_quaternion(r: ArrayLike) -> NDArray[np.float64]:
    """3x3 rotation to a unit quaternion (x, y, z, w) with w >= 0."""
    m = np.asarray(r, dtype=float)[:3, :3]
    tr = np.trace(m)
    if tr > 0:
        s = np.sqrt(tr + 1.0) * 2
        q = [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = np.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2
        q = [0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s, (m[2, 1] - m[1, 2]) / s]
    elif m[1, 1] > m[2, 2]:
        s = np.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2
        q = [(m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s, (m[0, 2] - m[2, 0]) / s]
    else:
        s = np.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2
        q = [(m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s, (m[1, 0] - m[0, 1]) / s]
    qa = np.asarray(q)
    qa /= np.linalg.norm(qa)
    return -qa if qa[3] < 0 else qa


def yaw_of(a_T_b: Matrix4) -> float:
    return float(np.arctan2(a_T_b[1, 0], a_T_b[0, 0]))


# Optical frame (z forward, x right, y down) relative to a body frame (x forward, y left, z up).
BODY_R_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True)
class StampedTransform:
    parent: str
    child: str
    parent_T_child: Matrix4
    stamp_s: float
    static: bool


class TransformTree:
    """Latest transform per child frame (a tree, like tf2 without history); lookups walk to a common root."""

    MAX_DEPTH = 64

    def __init__(self) -> None:
        self._edges: dict[str, StampedTransform] = {}

    def set(self, tf: StampedTransform) -> None:
        if tf.parent == tf.child:
            raise TransformError(f"frame {tf.child!r} cannot be its own parent")
        if not np.all(np.isfinite(tf.parent_T_child)):
            raise TransformError(f"non-finite transform {tf.parent!r} -> {tf.child!r}")
        self._edges[tf.child] = tf

    def set_many(self, tfs: Iterable[StampedTransform]) -> None:
        for tf in tfs:
            self.set(tf)

    def frames(self) -> builtins.set[str]:
        return set(self._edges) | {e.parent for e in self._edges.values()}

    def _chain(self, frame: str) -> list[str]:
        chain = [frame]
        for _ in range(self.MAX_DEPTH):
            edge = self._edges.get(chain[-1])
            if edge is None:
                return chain
            chain.append(edge.parent)
        raise TransformError(f"frame tree deeper than {self.MAX_DEPTH} (a loop?) at {frame!r}")

    def _root_T(self, chain: list[str]) -> Matrix4:
        t = np.eye(4)
        for child in chain[:-1]:
            t = self._edges[child].parent_T_child @ t
        return t

    def lookup(self, target: str, source: str) -> Matrix4:
        """target_T_source."""
        if target == source:
            return np.eye(4)
        ct, cs = self._chain(target), self._chain(source)
        common = next((f for f in cs if f in set(ct)), None)
        if common is None:
            known = sorted(self.frames())
            raise TransformError(f"no transform between {target!r} and {source!r} (known frames: {known})")
        ct, cs = ct[: ct.index(common) + 1], cs[: cs.index(common) + 1]
        return invert(self._root_T(ct)) @ self._root_T(cs)

    def stamp_of(self, child: str) -> float | None:
        e = self._edges.get(child)
        return None if e is None else e.stamp_s
