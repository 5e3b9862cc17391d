"""Time-optimal rest-to-rest profiles: the closed-form trapezoid, its sampled positions, the joint-space line."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.motion.profile import LineProfile, MotionError, trapezoid_position, trapezoid_time


def test_trapezoid_time_closed_form_both_regimes() -> None:
    # Reaches the speed limit: d/v + v/a.
    assert trapezoid_time(1.0, 0.5, 2.0) == pytest.approx(1.0 / 0.5 + 0.5 / 2.0)
    # Too short to reach it: the triangle 2 sqrt(d/a).
    assert trapezoid_time(0.05, 0.5, 2.0) == pytest.approx(2.0 * math.sqrt(0.05 / 2.0))
    # The two meet at d = v^2/a.
    d = 0.5**2 / 2.0
    assert trapezoid_time(d, 0.5, 2.0) == pytest.approx(2.0 * math.sqrt(d / 2.0))
    assert trapezoid_time(-1.0, 0.5, 2.0) == trapezoid_time(1.0, 0.5, 2.0)
    assert trapezoid_time(0.0, 0.5, 2.0) == 0.0


@pytest.mark.parametrize("d", [0.01, 0.0625, 0.3, 2.0, -0.7])
def test_trapezoid_position_respects_the_limits_and_arrives(d: float) -> None:
    v, a = 0.5, 2.0
    t_end = trapezoid_time(d, v, a)
    ts = np.linspace(0.0, t_end, 2001)
    x = np.array([trapezoid_position(t, d, v, a) for t in ts])
    dt = ts[1] - ts[0]
    vel = np.diff(x) / dt
    acc = np.diff(vel) / dt
    assert x[0] == 0.0 and x[-1] == pytest.approx(d, abs=1e-12)
    assert np.max(np.abs(vel)) <= v * (1 + 1e-6)
    assert np.max(np.abs(acc)) <= a * 1.01
    assert np.all(np.diff(x) * math.copysign(1.0, d) >= -1e-12)  # monotone
    assert trapezoid_position(t_end + 1.0, d, v, a) == pytest.approx(d)


def test_line_profile_is_limited_by_the_tightest_joint_and_stays_on_the_line() -> None:
    q0, q1 = np.array([0.0, 0.0, 1.0]), np.array([0.2, -1.5, 1.0])
    v, a = np.array([0.5, 1.5, 1.2]), np.array([3.0, 10.0, 8.0])
    prof = LineProfile.plan(q0, q1, v, a)
    per_joint = max(trapezoid_time(0.2, 0.5, 3.0), trapezoid_time(1.5, 1.5, 10.0))
    assert prof.duration_s >= per_joint - 1e-12
    # The waist limits both the speed and the acceleration of the line here: exactly its own trapezoid.
    assert prof.duration_s == pytest.approx(trapezoid_time(1.5, 1.5, 10.0))
    times, pts = prof.points(0.05)
    assert times[-1] == pytest.approx(prof.duration_s) and np.allclose(pts[-1], q1)
    assert all(b > a_ for a_, b in zip(times, times[1:]))
    for p in pts:  # every sample on the straight line q0 + s (q1 - q0), s in [0, 1]
        s = (p[1] - q0[1]) / (q1[1] - q0[1])
        assert 0.0 <= s <= 1.0 + 1e-12
        assert np.allclose(p, q0 + s * (q1 - q0))
    ts = np.linspace(0.0, prof.duration_s, 801)
    qs = np.array([prof.at(t) for t in ts])
    vel = np.diff(qs, axis=0) / (ts[1] - ts[0])
    assert np.all(np.max(np.abs(vel), axis=0) <= v * (1 + 1e-6))


def test_line_profile_no_motion_and_bad_input() -> None:
    prof = LineProfile.plan([0.1, 0.2], [0.1, 0.2], [1.0, 1.0], [1.0, 1.0])
    assert prof.duration_s == 0.0 and prof.points(0.05) == ([0.0], [pytest.approx(np.array([0.1, 0.2]))])
    with pytest.raises(MotionError):
        LineProfile.plan([0.0], [1.0], [0.0], [1.0])
    with pytest.raises(MotionError):
        LineProfile.plan([0.0, 1.0], [1.0], [1.0], [1.0])
    with pytest.raises(MotionError):
        trapezoid_time(1.0, 1.0, math.nan)
