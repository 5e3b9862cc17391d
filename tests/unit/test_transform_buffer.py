"""TransformBuffer: lookups at a stamp interpolate moving edges (translation lerp, rotation slerp), static
edges are timeless, and times outside the buffered window are refused rather than guessed."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.transforms import (
    ExtrapolationError,
    HistoryGapError,
    StampedTransform,
    TransformBuffer,
    TransformError,
    make_transform,
    rpy_to_matrix,
)


def _lift(z: float, t: float) -> StampedTransform:
    return StampedTransform("base_link", "lift_link", make_transform((0.0, 0.0, z), np.eye(3)), t, False)


def _yaw(a: float, t: float) -> StampedTransform:
    return StampedTransform("lift_link", "waist_link", make_transform((0.1, 0, 0), rpy_to_matrix(0, 0, a)), t, False)


@pytest.fixture
def buf() -> TransformBuffer:
    b = TransformBuffer(history=10, max_extrapolation_s=0.05)
    b.set(StampedTransform("lift_link", "cam", make_transform((0.2, 0.0, 0.0), np.eye(3)), 0.0, True))
    for k in range(5):  # the lift rises 0.1 m per 0.1 s; the waist turns 0.2 rad per 0.1 s
        b.set(_lift(0.1 * k, 0.1 * k))
        b.set(_yaw(0.2 * k, 0.1 * k))
    return b


def test_interpolates_between_samples(buf: TransformBuffer) -> None:
    t = buf.lookup("base_link", "cam", 0.25)
    assert t[:3, 3] == pytest.approx([0.2, 0.0, 0.25])
    w = buf.lookup("lift_link", "waist_link", 0.25)
    assert math.atan2(w[1, 0], w[0, 0]) == pytest.approx(0.5)
    assert w[:3, :3] @ w[:3, :3].T == pytest.approx(np.eye(3))


def test_latest_and_short_extrapolation(buf: TransformBuffer) -> None:
    assert buf.lookup("base_link", "cam")[2, 3] == pytest.approx(0.4)
    assert buf.lookup("base_link", "cam", 0.43)[2, 3] == pytest.approx(0.4)  # newest sample, not extrapolated
    with pytest.raises(ExtrapolationError, match="newest sample"):
        buf.lookup("base_link", "cam", 0.5)
    with pytest.raises(HistoryGapError, match="older than the buffer"):
        buf.lookup("base_link", "cam", -0.1)


def test_no_interpolation_across_lost_samples(buf: TransformBuffer) -> None:
    """The lift rose 0.4 m -> 1.2 m and stopped while a busy subscriber lost /tf: the stretch between the two
    samples it kept is refused, not interpolated (that gave a stereo pair ranged 10.7 cm low)."""
    buf.set(_lift(1.2, 1.4))  # the next sample kept is 1.0 s after the last one
    with pytest.raises(HistoryGapError, match="no samples between 0.400 s and 1.400 s"):
        buf.lookup("base_link", "cam", 1.3)
    assert issubclass(HistoryGapError, TransformError) and issubclass(ExtrapolationError, TransformError)
    assert buf.lookup("base_link", "cam", 1.4)[2, 3] == pytest.approx(1.2)  # at a sample: fine
    wide = TransformBuffer(max_gap_s=2.0)
    wide.set(_lift(0.4, 0.4))
    wide.set(_lift(1.2, 1.4))
    assert wide.lookup("base_link", "lift_link", 0.9)[2, 3] == pytest.approx(0.8)
    with pytest.raises(ValueError, match="max_gap_s"):
        TransformBuffer(max_gap_s=0.0)


def test_history_is_bounded_and_time_going_back_restarts(buf: TransformBuffer) -> None:
    for k in range(5, 20):
        buf.set(_lift(0.1 * k, 0.1 * k))
    with pytest.raises(TransformError):
        buf.lookup("base_link", "cam", 0.3)  # dropped from the 10-sample history
    buf.set(_lift(0.0, 0.0))  # sim reset
    assert buf.lookup("base_link", "cam", 0.0)[2, 3] == pytest.approx(0.0)


def test_a_late_sample_is_inserted_in_order(buf: TransformBuffer) -> None:
    buf.set(_lift(0.6, 0.6))
    buf.set(_lift(0.5, 0.5))  # delivered after the newer one
    assert buf.lookup("base_link", "cam", 0.55)[2, 3] == pytest.approx(0.55)


def test_only_the_edges_on_the_chain_matter(buf: TransformBuffer) -> None:
    # The waist edge is stale at t = 1.0 but not needed between base_link and the camera.
    for k in range(5, 11):
        buf.set(_lift(0.1 * k, 0.1 * k))
    assert buf.lookup("base_link", "cam", 1.0)[2, 3] == pytest.approx(1.0)
    with pytest.raises(TransformError):
        buf.lookup("base_link", "waist_link", 1.0)


def test_edges_above_the_common_ancestor_are_not_needed(buf: TransformBuffer) -> None:
    buf.set(StampedTransform("odom", "base_link", np.eye(4), 0.0, False))  # stale parent of base_link
    for k in range(5, 11):
        buf.set(_lift(0.1 * k, 0.1 * k))
    assert buf.lookup("base_link", "cam", 1.0)[2, 3] == pytest.approx(1.0)
    with pytest.raises(TransformError):
        buf.lookup("odom", "cam", 1.0)
