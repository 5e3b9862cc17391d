"""Estimates in the truth frame: transform lookups at a time from the recorded /tf and /tf_static (nearest
sample per edge), falling back to the odometry pose (map = odom) when /tf has no path."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray
from picker_core.transforms import StampedTransform, TransformError, TransformTree

from .run_data import Estimate, RunData


class TfHistory:
    """Transform lookups at a time from recorded /tf and /tf_static (nearest sample per edge)."""

    def __init__(self, edges: dict[str, list[tuple[float, str, NDArray[np.float64], bool]]]) -> None:
        self._edges = {c: sorted(v, key=lambda e: e[0]) for c, v in edges.items() if v}
        self._times = {c: np.array([e[0] for e in v]) for c, v in self._edges.items()}

    def tree_at(self, t_s: float) -> TransformTree:
        tree = TransformTree()
        for child, samples in self._edges.items():
            times = self._times[child]
            i = int(np.clip(np.searchsorted(times, t_s), 0, len(times) - 1))
            if i > 0 and abs(times[i - 1] - t_s) <= abs(times[i] - t_s):
                i -= 1
            ts, parent, m, static = samples[i]
            try:
                tree.set(StampedTransform(parent, child, m, ts, static))
            except TransformError:
                continue
        return tree


def _odom_tree(odom: Sequence[tuple[float, float, float, float]], t_s: float) -> TransformTree | None:
    if not odom:
        return None
    times = np.array([o[0] for o in odom])
    i = int(np.argmin(np.abs(times - t_s)))
    _t, x, y, yaw = odom[i]
    m = np.eye(4)
    m[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    m[:2, 3] = [x, y]
    tree = TransformTree()
    tree.set(StampedTransform("odom", "base_link", m, t_s, False))
    tree.set(StampedTransform("map", "odom", np.eye(4), t_s, True))
    return tree


def estimates_in_truth_frame(data: RunData) -> list[tuple[Estimate, NDArray[np.float64]]]:
    """Each estimate with its position in the truth frame (via /tf at its stamp, else odom, else as is)."""
    tf = TfHistory(data.tf_edges)
    out: list[tuple[Estimate, NDArray[np.float64]]] = []
    cache: dict[tuple[float, str], NDArray[np.float64] | None] = {}
    for e in data.estimates:
        key = (e.t_s, e.frame)
        if key not in cache:
            cache[key] = _lookup(tf, data, data.truth_frame, e.frame, e.t_s)
        m = cache[key]
        if m is None:
            continue
        out.append((e, (m @ np.append(e.position, 1.0))[:3]))
    return out


def _lookup(tf: TfHistory, data: RunData, target: str, source: str, t_s: float) -> NDArray[np.float64] | None:
    if target == source or not source:
        return np.eye(4)
    for tree in (tf.tree_at(t_s), _odom_tree(data.odom, t_s)):
        if tree is None:
            continue
        try:
            return tree.lookup(target, source)
        except TransformError:
            continue
    return None
