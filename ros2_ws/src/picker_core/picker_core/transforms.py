"""Rigid transforms as 4x4 homogeneous matrices, and a small frame tree (pure, no rclpy).

Naming: `a_T_b` maps coordinates in frame b to frame a (p_a = a_T_b @ p_b). Quaternions are (x, y, z, w)
like geometry_msgs. Units: metres, radians.
"""

from __future__ import annotations

import bisect
import builtins
import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

Matrix4 = NDArray[np.float64]


class TransformError(LookupError):
    """A frame is unknown or two frames are not connected."""


class ExtrapolationError(TransformError):
    """The requested time is newer than an edge's newest sample (its /tf may still be on its way)."""


class HistoryGapError(TransformError):
    """The requested time falls between two samples too far apart to interpolate (samples were lost, e.g. a
    subscriber's queue overflowed while its node was busy), or before the buffer's history."""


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


def interpolate_transform(a: Matrix4, b: Matrix4, f: float) -> Matrix4:
    """(1 - f) a + f b for rigid transforms: translation lerp, rotation slerp; f in [0, 1]."""
    qa = np.asarray(matrix_to_quaternion(a[:3, :3]), dtype=float)
    qb = np.asarray(matrix_to_quaternion(b[:3, :3]), dtype=float)
    dot = float(qa @ qb)
    if dot < 0.0:  # the shorter way round
        qb, dot = -qb, -dot
    if dot > 0.9995:
        q = qa + f * (qb - qa)
    else:
        theta = math.acos(min(1.0, dot))
        q = (math.sin((1.0 - f) * theta) * qa + math.sin(f * theta) * qb) / math.sin(theta)
    q /= np.linalg.norm(q)
    out = np.eye(4)
    out[:3, :3] = quaternion_to_matrix(q)
    out[:3, 3] = (1.0 - f) * a[:3, 3] + f * b[:3, 3]
    return out


class TransformBuffer:
    """Transforms with history (like tf2's buffer): each moving edge keeps its last `history` samples and is
    interpolated at the requested time; static edges hold one value. A time newer than an edge's newest
    sample by at most `max_extrapolation_s` uses that sample (no extrapolation), newer beyond it raises
    ExtrapolationError; older than its oldest sample, or between two samples more than `max_gap_s` apart,
    raises HistoryGapError: interpolating across lost samples of a joint that moved in between gives a
    wrong pose (seen: a stereo pair ranged 10.7 cm low, the lift interpolated over 4 s of lost /tf)."""

    RESET_JUMP_S = 1.0  # a sample this much older than the newest means time restarted

    def __init__(self, history: int = 400, max_extrapolation_s: float = 0.05, max_gap_s: float = 0.5) -> None:
        if history < 2:
            raise ValueError(f"history must be >= 2 samples, got {history}")
        if not max_gap_s > 0:
            raise ValueError(f"max_gap_s must be > 0, got {max_gap_s}")
        self.history = history
        self.max_extrapolation_s = max_extrapolation_s
        self.max_gap_s = max_gap_s
        self._static: dict[str, StampedTransform] = {}
        self._moving: dict[str, list[StampedTransform]] = {}
        self.latest = TransformTree()

    def set(self, tf: StampedTransform) -> None:
        self.latest.set(tf)  # validates
        if tf.static:
            self._static[tf.child] = tf
            self._moving.pop(tf.child, None)
            return
        samples = self._moving.setdefault(tf.child, [])
        if samples and tf.stamp_s < samples[-1].stamp_s - self.RESET_JUMP_S:
            samples.clear()  # time went far back (sim reset, bag loop): start over
        if not samples or tf.stamp_s > samples[-1].stamp_s:
            samples.append(tf)  # the usual case, O(1) on the /tf callback
        else:
            times = [x.stamp_s for x in samples]
            i = bisect.bisect_left(times, tf.stamp_s)  # a late sample (out-of-order delivery) goes in its place
            if i < len(samples) and samples[i].stamp_s == tf.stamp_s:
                samples[i] = tf
            else:
                samples.insert(i, tf)
        if len(samples) > self.history:
            del samples[: len(samples) - self.history]

    def _edge_at(self, child: str, t_s: float) -> StampedTransform:
        samples = self._moving[child]
        if t_s >= samples[-1].stamp_s:
            if t_s - samples[-1].stamp_s > self.max_extrapolation_s:
                raise ExtrapolationError(
                    f"{samples[-1].parent!r} -> {child!r} at {t_s:.3f} s: newest sample {samples[-1].stamp_s:.3f} s"
                )
            return samples[-1]
        if t_s < samples[0].stamp_s:
            raise HistoryGapError(
                f"{samples[0].parent!r} -> {child!r} at {t_s:.3f} s: older than the buffer ({samples[0].stamp_s:.3f} s)"
            )
        times = [s.stamp_s for s in samples]
        i = bisect.bisect_right(times, t_s)  # samples[i-1].stamp <= t < samples[i].stamp
        a, b = samples[i - 1], samples[i]
        if b.stamp_s - a.stamp_s > self.max_gap_s:
            raise HistoryGapError(
                f"{a.parent!r} -> {child!r} at {t_s:.3f} s: no samples between {a.stamp_s:.3f} s and {b.stamp_s:.3f} s"
            )
        f = (t_s - a.stamp_s) / (b.stamp_s - a.stamp_s)
        return StampedTransform(a.parent, child, interpolate_transform(a.parent_T_child, b.parent_T_child, f),
                                t_s, False)

    def lookup(self, target: str, source: str, t_s: float | None = None) -> Matrix4:
        """target_T_source at time t_s (s); None = the latest of every edge."""
        if t_s is None:
            return self.latest.lookup(target, source)
        # Only the edges between the two frames and their common ancestor are evaluated (others, e.g. a
        # slow map -> odom, may be stale without harm).
        ct, cs = self.latest._chain(target), self.latest._chain(source)
        common = next((f for f in cs if f in set(ct)), None)
        if common is None:
            return self.latest.lookup(target, source)  # raises with the known frames
        needed = set(ct[: ct.index(common)]) | set(cs[: cs.index(common)])
        tree = TransformTree()
        for child in needed:
            tree.set(self._static[child] if child in self._static else self._edge_at(child, t_s))
        return tree.lookup(target, source)
