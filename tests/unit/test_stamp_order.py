"""StampOrder: out-of-order stamps are refused per stream; zero stamps pass; a clock reset starts afresh."""

from __future__ import annotations

import math

from picker_core.stamp_order import StampOrder


def test_out_of_order_messages_are_refused_per_stream_and_a_clock_reset_starts_afresh() -> None:
    o = StampOrder()
    assert o.accept("joints", 10.0, 10.0) and o.accept("joints", 10.0, 10.1) and o.accept("joints", 10.5, 10.5)
    assert not o.accept("joints", 9.0, 10.6)  # a replay of an older message
    assert o.accept("odom", 9.0, 10.6)  # another stream has its own order
    assert o.accept("joints", 0.0, 10.7)  # unstamped
    assert not o.accept("joints", math.nan, 10.7) and o.dropped == {"joints": 2}
    assert o.accept("joints", 0.5, 0.5)  # sim time restarted (a reset): the old stamps no longer count
    assert not o.accept("joints", 0.4, 0.6)
