"""Replaying the recorded stereo images into a fresh stereo_ripeness node reproduces the detections
it published live, exactly (same stamps in, same fruit out). Bag: bags/samples/stereo_small, made by
scripts/make_stereo_sample_bag.sh (sim_bridge + stereo_ripeness + recorder).

"Exactly": the same stamps, the same fruit (ids, stages, sources) and the same numbers to 1 nm / 1 ppm. On the
machine that recorded the bag the numbers are bit-identical; on another CPU numpy and OpenCV dispatch other
SIMD kernels (AVX-512 vs AVX2 transcendental functions), which differ in the last bit (seen: 5e-17 m)."""

from __future__ import annotations

import pytest
from rosgraph import ROOT, wait_for

BAG = ROOT / "bags" / "samples" / "stereo_small"
INPUTS = [
    "/stereo/left/image_raw",
    "/stereo/right/image_raw",
    "/stereo/left/camera_info",
    "/stereo/right/camera_info",
    "/tf",
    "/tf_static",
    "/clock",
]


def _stamp(msg) -> int:  # noqa: ANN001
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


@pytest.mark.slow
def test_replayed_stereo_reproduces_recorded_detections(node, launch) -> None:
    from picker_bag.reader import iter_messages, read_info
    from picker_common import qos
    from picker_interfaces.msg import FruitArray
    from rclpy.serialization import deserialize_message

    if not (BAG / "metadata.yaml").exists():
        pytest.skip(f"no {BAG} (scripts/make_stereo_sample_bag.sh makes it)")
    info = read_info(BAG)
    recorded = {
        _stamp(m): m
        for m in (
            deserialize_message(d, FruitArray)
            for _t, _ty, _n, d in iter_messages(BAG, ["/global/stereo/fruits"])
        )
    }
    # The replayed node looks /tf up at each image's stamp: pairs older than the first recorded lift transform
    # (the recorder discovered /tf a moment after the images) cannot be re-ranged and are left out.
    from tf2_msgs.msg import TFMessage

    lift_stamps = [
        _stamp(t)
        for _t, _ty, _n, d in iter_messages(BAG, ["/tf"])
        for t in deserialize_message(d, TFMessage).transforms
        if t.child_frame_id == "lift_link"
    ]
    assert lift_stamps, "the sample bag holds no lift transform"
    recorded = {s: m for s, m in recorded.items() if s >= min(lift_stamps)}
    assert len(recorded) >= 3, "fewer than 3 recorded pairs with /tf at their stamp"
    assert any(m.fruits for m in recorded.values()), "the sample bag's detections are all empty"

    got: dict[int, FruitArray] = {}
    node.create_subscription(
        FruitArray, "global/stereo/fruits", lambda m: got.setdefault(_stamp(m), m), qos.STATE
    )
    params = str(ROOT / "config" / "stereo_ripeness.yaml")
    stereo = launch("picker_perception", "stereo_ripeness", "--params-file", params, "-p", "use_sim_time:=true")
    # The node's arrays are volatile: start the replay only once this test's subscription sees the publisher,
    # else the first pairs' arrays can go out before discovery matched them (1 run in ~4 lost one that way).
    wait_for(lambda: node.count_publishers("/global/stereo/fruits") > 0, 60.0, node, "stereo_ripeness publisher")
    player = launch("picker_bag", "player", "-p", f"bag:={BAG}", "-p", f"wait_for:={','.join(INPUTS)}",
                    "-p", f"topics:={','.join(INPUTS)}")  # fmt: skip
    wait_for(lambda: set(recorded) <= set(got) or not player.alive(), info.duration_ns / 1e9 + 90.0, node,
             "re-detections of every recorded stereo pair")  # fmt: skip
    try:
        wait_for(lambda: set(recorded) <= set(got), 10.0, node, "the last re-detection")
    except AssertionError as exc:
        raise AssertionError(f"{exc}: missing stamps {sorted(set(recorded) - set(got))}, got {sorted(got)}; "
                             f"stereo_ripeness said:\n{stereo.output()[-3000:]}") from None
    for stamp, live in recorded.items():
        again = got[stamp]
        assert again.header.frame_id == live.header.frame_id
        n_again, n_live = len(again.fruits), len(live.fruits)
        assert n_again == n_live, f"pair at {stamp} ns: {n_again} vs {n_live} fruit"
        for a, b in zip(again.fruits, live.fruits):
            where = f"pair at {stamp} ns, fruit {b.id}"
            assert (a.id, a.stage, a.source, a.state) == (b.id, b.stage, b.source, b.state), where
            assert [a.position.x, a.position.y, a.position.z] == pytest.approx(
                [b.position.x, b.position.y, b.position.z], rel=0.0, abs=1e-9
            ), where
            assert [a.diameter, a.ripeness, a.confidence] == pytest.approx(
                [b.diameter, b.ripeness, b.confidence], rel=1e-6, abs=1e-9
            ), where
