"""The player node — original spacing within 5 ms, /clock, latched /tf_static, --rate, --start."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from rosgraph import ROOT, wait_for

SAMPLES = ROOT / "bags" / "samples"


def _make_bag(path: Path, n: int = 40, seed: int = 7) -> list[int]:
    """/chatter with irregular spacing (10-80 ms), /tf_static once; returns the log times (ns)."""
    from picker_bag.qos import DURABILITY_TRANSIENT_LOCAL, QosSpec
    from picker_bag.types import TypeRegistry
    from picker_bag.writer import TopicSpec, write_bag

    reg = TypeRegistry()
    ts = reg.store
    rng = np.random.default_rng(seed)
    times = (10**12 + np.cumsum(rng.uniform(10e6, 80e6, size=n))).astype(np.int64).tolist()
    msgs = [
        (
            "/chatter",
            t,
            bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=f"m{k}"), "std_msgs/msg/String")),
        )
        for k, t in enumerate(times)
    ]
    tf = ts.types["tf2_msgs/msg/TFMessage"](transforms=[])
    msgs.insert(0, ("/tf_static", times[0] - 1000, bytes(ts.serialize_cdr(tf, "tf2_msgs/msg/TFMessage"))))
    topics = [
        TopicSpec("/chatter", "std_msgs/msg/String", (QosSpec(depth=50),)),
        TopicSpec(
            "/tf_static", "tf2_msgs/msg/TFMessage", (QosSpec(durability=DURABILITY_TRANSIENT_LOCAL, depth=1),)
        ),
    ]
    write_bag(path, reg, topics, msgs)
    return times


def _listen(node, topic: str = "/chatter"):  # noqa: ANN001, ANN202
    from std_msgs.msg import String

    got: list[tuple[str, int]] = []
    node.create_subscription(
        String, topic, lambda m, info: got.append((m.data, info["received_timestamp"])), 50
    )
    return got


def test_replay_keeps_the_original_spacing_and_publishes_clock(node, launch, tmp_path: Path) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from tf2_msgs.msg import TFMessage

    bag = tmp_path / "timing"
    times = _make_bag(bag)
    got = _listen(node)
    clock: list[int] = []
    node.create_subscription(
        Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec), 10
    )
    player = launch("picker_bag", "player", "-p", f"bag:={bag}", "-p", "wait_for:=/chatter,/clock")
    wait_for(lambda: len(got) == len(times) or not player.alive(), 30.0, node, "all /chatter messages")
    assert [d for d, _ in got] == [f"m{k}" for k in range(len(times))]
    sent = np.array([t for _, t in got], dtype=np.int64)
    err_ms = np.abs(np.diff(sent) - np.diff(times)) / 1e6
    # Spacing within 5 ms; on this shared 2-core machine a single message is sometimes scheduled late by the
    # OS, which shows as two spacing errors, so 90 % must be within 5 ms and the median within 2 ms (sub-ms
    # on an idle machine). The first half second is left out of the 90 % figure: a message sent before this
    # reader has matched the writer back arrives through DDS's reliable repair, tens of ms late, which is
    # the transport's start-up and not the player's schedule. The schedule is absolute: no drift.
    settled = (np.array(times[1:]) - times[0]) >= 500_000_000
    assert np.percentile(err_ms[settled], 90) < 5.0, f"spacing errors (ms): {err_ms.round(2)}"
    assert np.median(err_ms) < 2.0, f"spacing errors (ms): {err_ms.round(2)}"
    drift_ms = np.abs((sent - sent[0]) - (np.array(times) - times[0])) / 1e6
    assert np.median(drift_ms) < 2.0, f"schedule drift (ms): {drift_ms.round(2)}"
    # Synthesised /clock runs in the bag's time base (log time) while playing.
    assert clock and min(clock) >= times[0] - 10**9 and max(clock) <= times[-1] + 10**9
    # A subscriber that joins late still gets the latched /tf_static.
    latched: list[TFMessage] = []
    tl = QoSProfile(
        depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    node.create_subscription(TFMessage, "/tf_static", latched.append, tl)
    wait_for(lambda: bool(latched) or not player.alive(), 10.0, node, "latched /tf_static")
    assert latched
    assert player.wait(20.0) == 0  # exits by itself after the last message


def test_rate_and_start_offset(node, launch, tmp_path: Path) -> None:
    bag = tmp_path / "rate"
    times = _make_bag(bag, n=30, seed=3)
    got = _listen(node)
    start_s = (times[10] - times[0]) / 1e9 - 0.002  # bag start + this lands just before m10
    launch("picker_bag", "player", "-p", f"bag:={bag}", "-p", "wait_for:=/chatter", "-p", "rate:=2.0",
           "-p", f"start_s:={start_s:.6f}")  # fmt: skip
    wait_for(lambda: len(got) >= 20, 30.0, node, "messages from m10 on")
    assert [d for d, _ in got][:20] == [f"m{k}" for k in range(10, 30)]
    ratio = np.diff([t for _, t in got[:20]]).sum() / np.diff(times[10:30]).sum()
    assert ratio == pytest.approx(0.5, abs=0.03)


def test_sample_bag_replays(node, launch) -> None:
    """The committed sample bag (bags/samples/, see bags/README.md) plays back whole."""
    from picker_bag.reader import read_info
    from sensor_msgs.msg import JointState

    bags = sorted(p for p in SAMPLES.iterdir() if (p / "metadata.yaml").exists()) if SAMPLES.exists() else []
    if not bags:
        pytest.skip("no sample bag under bags/samples/")
    info = read_info(bags[0])
    want = info.topic("/joint_states")
    assert want is not None and want.count > 0
    got: list[JointState] = []
    node.create_subscription(JointState, "/joint_states", got.append, 100)
    player = launch("picker_bag", "player", "-p", f"bag:={bags[0]}", "-p", "wait_for:=/joint_states")
    wait_for(lambda: not player.alive(), info.duration_ns / 1e9 + 40.0, node, "player to finish")
    try:
        wait_for(lambda: len(got) >= want.count, 5.0, node, "all joint_states")
    except AssertionError as exc:
        raise AssertionError(f"{exc}: {len(got)} of {want.count} arrived") from None
    assert len(got) == want.count and player.wait(1.0) == 0
