"""StampOrder: out-of-order and far-future stamps are refused per stream; zero stamps pass; a clock reset
starts afresh."""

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


def test_a_stamp_far_ahead_is_refused_and_does_not_block_the_genuine_stream() -> None:
    o = StampOrder(max_ahead_s=2.0)
    assert o.accept("odom", 10.0, 10.0)
    assert not o.accept("odom", 1e6, 10.02)  # a fuzzed stamp: were it kept, every real one would be "old"
    assert o.accept("odom", 10.04, 10.04) and o.accept("odom", 11.5, 10.06)  # ahead by less than the latency
    assert not o.accept("odom", 5.0, 0.0)  # no clock yet: a stamped message cannot be placed
