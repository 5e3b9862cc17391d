"""Cruise path of the greenhouse map: aisles as polylines, turn-around (transfer) legs between them.

Frames: `map` (x along the aisles, y left, z up), metres and radians. Each aisle is driven along its
polyline; `s` is the arc length from the aisle's start in the travel direction and `lateral` the signed
offset to the left of the travel direction, so (s - s_robot, lateral) are the arm-base x, y of a fruit when
the robot stands on the aisle centre line (Shi: "the robot travels in the middle of the aisle").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from picker_core.params import param
from picker_core.planning.errors import PlanningConfigError, PlanningError

MIN_SEGMENT_M = 1e-6


def wrap_angle(a: float) -> float:
    """Angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Pose2D:
    """Planar pose of base_link in map (m, m, rad)."""

    x: float
    y: float
    yaw: float


@dataclass(frozen=True)
class Projection:
    s: float  # arc length of the closest point (m), unclamped beyond the ends (extrapolated)
    lateral: float  # signed distance to the left of the travel direction (m)
    heading: float  # travel direction at that point (rad, map)


class Polyline:
    """A 2-D polyline in map; arc length `s` from the first point."""

    def __init__(self, points: Sequence[Sequence[float]] | NDArray[np.float64]) -> None:
        p = np.asarray(points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
            raise PlanningError(f"a polyline needs >= 2 (x, y) points, got shape {p.shape}")
        if not np.all(np.isfinite(p)):
            raise PlanningError("polyline points must be finite")
        seg = np.diff(p, axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        if np.any(lengths < MIN_SEGMENT_M):
            i = int(np.argmin(lengths))
            raise PlanningError(f"polyline segment {i} has zero length at {p[i].tolist()}")
        self.points: NDArray[np.float64] = p
        self._seg = seg
        self._len = lengths
        self._cum = np.concatenate([[0.0], np.cumsum(lengths)])
        self._heading = np.arctan2(seg[:, 1], seg[:, 0])

    @property
    def length(self) -> float:
        return float(self._cum[-1])

    @property
    def start(self) -> tuple[float, float]:
        return float(self.points[0, 0]), float(self.points[0, 1])

    @property
    def end(self) -> tuple[float, float]:
        return float(self.points[-1, 0]), float(self.points[-1, 1])

    def reversed(self) -> Polyline:
        return Polyline(self.points[::-1].copy())

    def _segment_of(self, s: float) -> int:
        return int(np.clip(np.searchsorted(self._cum, s, side="right") - 1, 0, len(self._len) - 1))

    def point_at(self, s: float) -> tuple[float, float]:
        """Point at arc length s (extrapolated along the first/last segment outside [0, length])."""
        i = self._segment_of(s)
        u = (s - self._cum[i]) / self._len[i]
        q = self.points[i] + u * self._seg[i]
        return float(q[0]), float(q[1])

    def heading_at(self, s: float) -> float:
        return float(self._heading[self._segment_of(s)])

    def project(self, x: float, y: float) -> Projection:
        """Closest point on the polyline (the end segments extend to infinity so s may be < 0 or > length)."""
        q = np.array([x, y], dtype=float)
        d = q - self.points[:-1]
        u = np.einsum("ij,ij->i", d, self._seg) / self._len**2
        n = len(self._len)
        lo = np.where(np.arange(n) == 0, -np.inf, 0.0)
        hi = np.where(np.arange(n) == n - 1, np.inf, 1.0)
        u = np.clip(u, lo, hi)
        foot = self.points[:-1] + u[:, None] * self._seg
        dist = np.hypot(*(q - foot).T)
        i = int(np.argmin(dist))
        t = self._seg[i] / self._len[i]
        rel = q - foot[i]
        lateral = float(t[0] * rel[1] - t[1] * rel[0])
        return Projection(s=float(self._cum[i] + u[i] * self._len[i]), lateral=lateral,
                          heading=float(self._heading[i]))


@dataclass(frozen=True)
class Leg:
    """One drive of the cruise path. Aisle legs carry the aisle index; transfer legs (turn-arounds,
    the drive to the first aisle) have aisle = None and no stops."""

    line: Polyline
    aisle: int | None
    name: str


def aisles_from_layout(centres_y: Sequence[float], x_start: float, x_end: float) -> list[Polyline]:
    """Straight aisles along +x at the given centre lines (the greenhouse_tomato layout)."""
    if not centres_y:
        raise PlanningError("the map has no aisles (aisle_centres_y is empty)")
    if not (math.isfinite(x_start) and math.isfinite(x_end) and x_end > x_start):
        raise PlanningError(f"aisle x range must satisfy x_start < x_end, got [{x_start}, {x_end}]")
    return [Polyline([[x_start, float(y)], [x_end, float(y)]]) for y in centres_y]


def cruise_legs(aisles: Sequence[Polyline], *, serpentine: bool = True) -> list[Leg]:
    """Aisles in order, every other one reversed when `serpentine` (boustrophedon), joined by straight
    transfer legs from the end of one aisle to the start of the next (rotation in place at the corners)."""
    if not aisles:
        raise PlanningError("no aisles to plan a cruise path through")
    legs: list[Leg] = []
    for i, line in enumerate(aisles):
        driven = line.reversed() if serpentine and i % 2 == 1 else line
        if legs:
            prev_end = legs[-1].line.end
            if math.dist(prev_end, driven.start) > MIN_SEGMENT_M:
                legs.append(Leg(Polyline([prev_end, driven.start]), None, f"turn {i - 1}->{i}"))
        legs.append(Leg(driven, i, f"aisle {i}"))
    return legs


@dataclass(frozen=True)
class CruiseParams:
    """The greenhouse map the planner cruises (chassis_planner parameters, same names); it must match the
    scenario (scripts/harvest.sh passes the scenario's layout, picker_eval.scenario_map)."""

    aisle_centres_y: tuple[float, ...] = field(default=(0.0,), metadata=param(
        "map y of every aisle centre line (m), in cruise order"))
    # The first reliable survey view starts 1.05 m ahead of the arm base.
    aisle_x_range: tuple[float, ...] = field(default=(-1.1, 7.1), metadata=param(
        "map x where each aisle starts and ends (m); the start must lie >= 1.1 m before the first fruit"))
    serpentine: bool = field(default=True, metadata=param("reverse every other aisle (boustrophedon)"))

    def legs(self) -> list[Leg]:
        """The cruise path: the aisles with the transfer legs between them."""
        if len(self.aisle_x_range) != 2:
            raise PlanningConfigError(f"aisle_x_range needs 2 values, got {list(self.aisle_x_range)}")
        return cruise_legs(aisles_from_layout(self.aisle_centres_y, *self.aisle_x_range), serpentine=self.serpentine)


def path_poses(legs: Sequence[Leg]) -> list[Pose2D]:
    """Vertices of the whole cruise path with the heading of the segment they start (for nav_msgs/Path);
    corners appear twice (arrival heading, departure heading) because the chassis turns in place."""
    poses: list[Pose2D] = []
    for leg in legs:
        pts = leg.line.points
        for k in range(len(pts) - 1):
            h = math.atan2(pts[k + 1, 1] - pts[k, 1], pts[k + 1, 0] - pts[k, 0])
            poses.append(Pose2D(float(pts[k, 0]), float(pts[k, 1]), h))
            poses.append(Pose2D(float(pts[k + 1, 0]), float(pts[k + 1, 1]), h))
    return poses
