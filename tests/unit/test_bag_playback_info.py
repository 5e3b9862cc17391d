"""Pure parts of the player and of `ros2 bag info`: playback timing, topic plan and latched prelude, and the
bag info text in the genuine Jazzy layout."""

from __future__ import annotations

from pathlib import Path

import pytest
from picker_bag.info import format_bag_info
from picker_bag.playback import (
    PlaybackClock,
    PlaybackError,
    PlaybackOptions,
    latched_prelude,
    plan_topics,
)
from picker_bag.qos import DURABILITY_TRANSIENT_LOCAL, QosSpec
from picker_bag.reader import read_info
from picker_bag.types import TypeRegistry
from picker_bag.writer import TopicSpec, write_bag


class FakeClock:
    def __init__(self) -> None:
        self.ns = 0

    def __call__(self) -> int:
        return self.ns


def test_playback_clock_rate_pause_and_step_anchor() -> None:
    now = FakeClock()
    c = PlaybackClock(2.0, now)
    c.anchor(10_000_000_000)
    assert c.due_wall_ns(11_000_000_000) == 500_000_000  # 1 s of bag at rate 2 -> 0.5 s of wall time
    now.ns = 250_000_000
    assert c.bag_now_ns() == 10_500_000_000
    c.pause()
    now.ns = 5_000_000_000
    assert c.bag_now_ns() == 10_500_000_000  # frozen while paused
    c.resume()
    assert c.due_wall_ns(11_000_000_000) == 5_000_000_000 + 250_000_000
    c.anchor(12_000_000_000)  # a step re-anchors: that message is "now"
    assert c.due_wall_ns(12_000_000_000) == now.ns
    with pytest.raises(PlaybackError):
        PlaybackClock(0.0, now)


@pytest.fixture(scope="module")
def small_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    reg = TypeRegistry()
    ts = reg.store
    s = ts.types["std_msgs/msg/String"]
    clock = ts.types["rosgraph_msgs/msg/Clock"]
    time_t = ts.types["builtin_interfaces/msg/Time"]
    msgs = []
    for k in range(20):
        t = 10**9 + k * 10**8
        msgs.append(("/chatter", t, bytes(ts.serialize_cdr(s(data=f"{k}"), "std_msgs/msg/String"))))
        msgs.append(
            (
                "/clock",
                t,
                bytes(ts.serialize_cdr(clock(clock=time_t(sec=k, nanosec=0)), "rosgraph_msgs/msg/Clock")),
            )
        )
    msgs.append(("/static", 10**9 + 5, bytes(ts.serialize_cdr(s(data="latched"), "std_msgs/msg/String"))))
    msgs.sort(key=lambda m: m[1])
    topics = [
        TopicSpec("/chatter", "std_msgs/msg/String", (QosSpec(),)),
        TopicSpec("/clock", "rosgraph_msgs/msg/Clock", (QosSpec(),)),
        TopicSpec(
            "/static", "std_msgs/msg/String", (QosSpec(durability=DURABILITY_TRANSIENT_LOCAL, depth=1),)
        ),
    ]
    bag = tmp_path_factory.mktemp("play") / "small"
    write_bag(bag, reg, topics, msgs)
    return bag


def test_plan_topics(small_bag: Path) -> None:
    info = read_info(small_bag)
    plan = plan_topics(info, PlaybackOptions())
    assert plan.recorded_clock and set(plan.topic_names) == {"/chatter", "/clock", "/static"}
    assert plan.latched_topics == ("/static",) and plan.start_ns == info.start_ns
    only = plan_topics(info, PlaybackOptions(topics=("/chatter",)))
    assert only.topic_names == ("/chatter",) and not only.recorded_clock
    with pytest.raises(PlaybackError, match="/nope.*it has: /chatter, /clock, /static"):
        plan_topics(info, PlaybackOptions(topics=("/nope",)))
    with pytest.raises(PlaybackError, match="past the end"):
        plan_topics(info, PlaybackOptions(start_offset_s=100.0))
    late = plan_topics(info, PlaybackOptions(start_offset_s=1.0))
    assert late.start_ns == info.start_ns + 10**9


def test_latched_prelude() -> None:
    msgs = [("/a", "t", 1, b"1"), ("/s", "t", 2, b"s1"), ("/s", "t", 3, b"s2"), ("/a", "t", 9, b"9")]
    assert latched_prelude(msgs, ["/s"], start_ns=5) == [("/s", "t", 3, b"s2")]
    assert latched_prelude(msgs, ["/s"], start_ns=2) == []


def test_bag_info_layout(small_bag: Path) -> None:
    text = format_bag_info(read_info(small_bag))
    lines = text.splitlines()
    assert lines[0] == "" and lines[1] == "Files:             small.mcap"
    assert lines[3] == "Storage id:        mcap"
    assert lines[5] == "Duration:          1.900000000s"
    assert "Messages:          41" in lines
    topic_lines = [ln for ln in lines if "Topic: " in ln]
    assert topic_lines[0].startswith(
        "Topic information: Topic: /chatter | Type: std_msgs/msg/String | Count: 20"
    )
    assert topic_lines[1].startswith(" " * 19 + "Topic: /clock")
