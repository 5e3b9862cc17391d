"""Drop stamped messages that come out of order (pure): a late duplicate, a replay, a stale retransmission.

A node keeps one `StampOrder` and asks `accept(stream, stamp_s, now_s)` for every stamped input: a message
stamped before the newest one accepted on the same stream is refused, so a replayed old joint state or
odometry cannot move the node's view back in time. A message stamped more than `max_ahead_s` after the
node's own time is refused too: accepted, it would make every genuine message after it look out of order.
A zero stamp (unstamped: `ros2 topic pub`) is always accepted. The node's own clock going back (a simulator
reset restarts sim time) starts every stream afresh.
Tests: tests/unit/test_stamp_order.py.
"""

from __future__ import annotations

import math


class StampOrder:
    def __init__(self, max_ahead_s: float = 2.0) -> None:
        self.max_ahead_s = max_ahead_s  # generous: the sender's clock may run ahead of ours by the latency
        self._latest: dict[str, float] = {}
        self._now = -math.inf
        self.dropped: dict[str, int] = {}  # refused messages per stream

    def accept(self, stream: str, stamp_s: float, now_s: float) -> bool:
        """Whether a message of `stream` stamped `stamp_s` (s) is in order, at the node's time `now_s` (s)."""
        if now_s < self._now:
            self._latest.clear()  # the clock jumped back: a new timeline
        self._now = now_s
        if stamp_s == 0.0:
            return True
        last = self._latest.get(stream)
        if not math.isfinite(stamp_s) or stamp_s > now_s + self.max_ahead_s or (last is not None and stamp_s < last):
            self.dropped[stream] = self.dropped.get(stream, 0) + 1
            return False
        self._latest[stream] = stamp_s
        return True
