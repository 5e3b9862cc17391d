"""The recent odom poses by stamp: where the robot was when a view taken while driving was captured.

Linear interpolation between samples (heading across the +-pi seam the short way); a stamp older than the
history or more than POSE_EXTRAPOLATE_S past its newest sample has no pose. A stamp that goes back in time
(another clock: a reset, a replay) starts the history again. Test: test_pose_at_interpolates_odom_and_
refuses_stamps_outside_it (tests/unit/test_planning_harvest.py).
"""

from __future__ import annotations

import bisect
import math

from picker_core.planning.cruise import Pose2D, wrap_angle

POSE_HISTORY = 2000  # samples kept (40 s at 50 Hz)
POSE_EXTRAPOLATE_S = 0.1  # a stamp this far past the newest sample takes that sample


class PoseHistory:
    def __init__(self) -> None:
        self._t: list[float] = []
        self._pose: list[Pose2D] = []

    def add(self, stamp_s: float, pose: Pose2D) -> None:
        """The pose measured at `stamp_s`; a second sample of the newest stamp replaces it."""
        if self._t and stamp_s <= self._t[-1]:
            if stamp_s < self._t[-1]:
                self._t.clear()
                self._pose.clear()
            else:
                self._pose[-1] = pose
                return
        self._t.append(stamp_s)
        self._pose.append(pose)
        if len(self._t) > 2 * POSE_HISTORY:  # trimmed in batches, not per sample
            del self._t[:-POSE_HISTORY]
            del self._pose[:-POSE_HISTORY]

    def at(self, stamp_s: float) -> Pose2D | None:
        """The pose at `stamp_s` (linear between samples); None outside the history."""
        ts = self._t
        if not ts or not math.isfinite(stamp_s) or stamp_s < ts[0] or stamp_s > ts[-1] + POSE_EXTRAPOLATE_S:
            return None
        i = bisect.bisect_left(ts, stamp_s)
        if i >= len(ts):
            return self._pose[-1]
        if ts[i] == stamp_s or i == 0:
            return self._pose[i]
        a, b = self._pose[i - 1], self._pose[i]
        f = (stamp_s - ts[i - 1]) / (ts[i] - ts[i - 1])
        return Pose2D(a.x + f * (b.x - a.x), a.y + f * (b.y - a.y), wrap_angle(a.yaw + f * wrap_angle(b.yaw - a.yaw)))
