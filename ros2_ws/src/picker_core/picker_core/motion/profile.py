"""Time-optimal rest-to-rest motion under speed and acceleration limits (pure, no rclpy).

One axis: the trapezoid (bang-coast-bang) profile is the minimum-time move of distance d from rest to rest
with |v| <= v_max and |a| <= a_max: t = d/v_max + v_max/a_max when the axis reaches its speed limit
(d >= v_max^2/a_max), else the triangle t = 2 sqrt(d/a_max).
Several axes on a straight joint-space line: q(t) = q0 + (q1 - q0) s(t) with one scalar profile s: 0 -> 1
whose limits are the tightest of the axes' (v_j/|d_j|, a_j/|d_j|); `LineProfile` samples it into
trajectory points. Units: whatever the limits use (m or rad, per s, per s^2).
Tests: tests/unit/test_motion_profile.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


class MotionError(ValueError):
    """Limits that cannot describe a motion (non-positive, non-finite, mismatched sizes)."""


def _check_limits(v_max: float, a_max: float) -> None:
    if not (math.isfinite(v_max) and v_max > 0 and math.isfinite(a_max) and a_max > 0):
        raise MotionError(f"speed and acceleration limits must be finite and > 0, got {v_max}, {a_max}")


def trapezoid_time(distance: float, v_max: float, a_max: float) -> float:
    """Minimum time (s) of a rest-to-rest move of |distance| under the speed and acceleration limits."""
    _check_limits(v_max, a_max)
    d = abs(float(distance))
    if not math.isfinite(d):
        raise MotionError(f"distance must be finite, got {distance}")
    if d * a_max >= v_max * v_max:
        return d / v_max + v_max / a_max
    return 2.0 * math.sqrt(d / a_max)


def trapezoid_position(t: float, distance: float, v_max: float, a_max: float) -> float:
    """Position at time t (s) of the minimum-time move of `distance` (signed) from 0, held after the end."""
    _check_limits(v_max, a_max)
    d = abs(float(distance))
    sign = 1.0 if distance >= 0 else -1.0
    total = trapezoid_time(d, v_max, a_max)
    t = min(max(float(t), 0.0), total)
    v_peak = min(v_max, math.sqrt(d * a_max))
    t_acc = v_peak / a_max
    if t <= t_acc:
        s = 0.5 * a_max * t * t
    elif t <= total - t_acc:
        s = 0.5 * a_max * t_acc * t_acc + v_peak * (t - t_acc)
    else:
        r = total - t
        s = d - 0.5 * a_max * r * r
    return sign * min(s, d)


@dataclass(frozen=True)
class LineProfile:
    """The minimum-time move along the straight joint-space line from q0 to q1, every joint within its
    speed and acceleration limits (one scalar trapezoid s: 0 -> 1 shared by all joints)."""

    q0: FloatArray
    q1: FloatArray
    s_speed: float  # the scalar profile's limits (1/s, 1/s^2)
    s_accel: float
    duration_s: float

    @classmethod
    def plan(cls, q0: ArrayLike, q1: ArrayLike, v_max: ArrayLike, a_max: ArrayLike) -> LineProfile:
        a0 = np.asarray(q0, dtype=float).reshape(-1)
        a1 = np.asarray(q1, dtype=float).reshape(-1)
        v = np.asarray(v_max, dtype=float).reshape(-1)
        a = np.asarray(a_max, dtype=float).reshape(-1)
        if not (a0.shape == a1.shape == v.shape == a.shape):
            raise MotionError(f"q0, q1 and the limits need one value per joint, got {a0.shape}, {a1.shape}, "
                              f"{v.shape}, {a.shape}")
        if not (np.all(np.isfinite(a0)) and np.all(np.isfinite(a1))):
            raise MotionError("joint positions must be finite")
        if np.any(~np.isfinite(v)) or np.any(v <= 0) or np.any(~np.isfinite(a)) or np.any(a <= 0):
            raise MotionError(f"limits must be finite and > 0, got {v.tolist()}, {a.tolist()}")
        d = np.abs(a1 - a0)
        moving = d > 0.0
        if not np.any(moving):
            return cls(a0, a1, math.inf, math.inf, 0.0)
        s_speed = float(np.min(v[moving] / d[moving]))
        s_accel = float(np.min(a[moving] / d[moving]))
        return cls(a0, a1, s_speed, s_accel, trapezoid_time(1.0, s_speed, s_accel))

    def at(self, t: float) -> FloatArray:
        """Joint positions at t (s) since the start (q1 after the end)."""
        if self.duration_s <= 0.0:
            return self.q1.copy()
        s = trapezoid_position(t, 1.0, self.s_speed, self.s_accel)
        return np.asarray(self.q0 + (self.q1 - self.q0) * s, dtype=float)

    def points(self, period_s: float) -> tuple[list[float], list[FloatArray]]:
        """(times s, positions) every `period_s` along the profile, the last point at its end (q1). A
        receiver that interpolates linearly between the points follows the profile within
        a_max * period_s^2 / 8 per joint."""
        if not (math.isfinite(period_s) and period_s > 0):
            raise MotionError(f"sample period must be finite and > 0, got {period_s}")
        if self.duration_s <= 0.0:
            return [0.0], [self.q1.copy()]
        n = max(1, math.ceil(self.duration_s / period_s - 1e-9))
        times = [self.duration_s * k / n for k in range(1, n + 1)]
        return times, [self.at(t) for t in times[:-1]] + [self.q1.copy()]
