"""Synthetic graph load for the recorder benchmark and the sample bag: the robot's topics at its rates.

    python -m picker_eval.bench.load_publisher --duration 10 --counts counts.json [--seed 0] [--small]

Publishes (QoS as in picker_common.qos): stereo/left/image_raw 640x480 rgb8 at 30 Hz (SENSOR; --small:
320x240 at 10 Hz), /tf 100 Hz, /tf_static once (LATCHED), joint_states 100 Hz, /clock 100 Hz (CLOCK),
odom 50 Hz, arm/servo_state 30 Hz, sim/fruits 2 Hz, global/stereo/fruits 2 Hz, sim/events 1 Hz. Waits
until every topic has a matched subscriber (the recorder) before the first message, so the
published count is what a lossless recorder must have; writes those counts to --counts at the end.
Content is deterministic from --seed (numpy Generator), and the image changes every frame.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import rclpy
from geometry_msgs.msg import TransformStamped
from nav_msgs.msg import Odometry
from picker_common import qos
from picker_interfaces.msg import Event, Fruit, FruitArray, ServoState
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Image, JointState
from tf2_msgs.msg import TFMessage

JOINTS = ["lift_joint", "waist_joint", "shoulder_joint", "elbow_joint", "wrist_joint"]


class LoadPublisher(Node):
    def __init__(self, seed: int, small: bool) -> None:
        super().__init__("load_publisher")
        self.rng = np.random.default_rng(seed)
        self.w, self.h, self.image_hz = (320, 240, 10.0) if small else (640, 480, 30.0)
        y, x = np.mgrid[0 : self.h, 0 : self.w]
        base = np.stack([(x * 255 // self.w), (y * 255 // self.h), ((x + y) % 256)], axis=-1)
        # Full size: sensor-like noise (barely compressible, the recorder's worst case); small: smooth.
        noise = self.rng.integers(0, 2 if small else 16, size=base.shape)
        self.base = (base + noise).astype(np.uint8)
        self.counts: dict[str, int] = {}
        self.t0_ns = time.time_ns()
        self.streams: list[tuple[str, float, Any, Callable[[int], Any]]] = [
            ("/stereo/left/image_raw", self.image_hz, self._pub(Image, "/stereo/left/image_raw", qos.SENSOR),
             self._make_image),
            ("/tf", 100.0, self._pub(TFMessage, "/tf", qos.TF), self._make_tf),
            ("/joint_states", 100.0, self._pub(JointState, "/joint_states", qos.STATE), self._make_joints),
            ("/clock", 100.0, self._pub(Clock, "/clock", qos.CLOCK), self._make_clock),
            ("/odom", 50.0, self._pub(Odometry, "/odom", qos.STATE), self._make_odom),
            ("/arm/servo_state", 30.0, self._pub(ServoState, "/arm/servo_state", qos.STATE),
             self._make_servo),
            ("/sim/fruits", 2.0, self._pub(FruitArray, "/sim/fruits", qos.STATE), self._make_fruits),
            ("/global/stereo/fruits", 2.0, self._pub(FruitArray, "/global/stereo/fruits", qos.STATE),
             self._make_fruits),
            ("/sim/events", 1.0, self._pub(Event, "/sim/events", qos.STATE), self._make_event),
        ]  # fmt: skip
        self.static_pub = self._pub(TFMessage, "/tf_static", qos.LATCHED)

    def _pub(self, cls: Any, topic: str, profile: Any) -> Any:
        self.counts[topic] = 0
        return self.create_publisher(cls, topic, profile)

    def _stamp(self, msg: Any, k: int, hz: float) -> None:
        ns = int(k * 1e9 / hz)
        msg.header.stamp.sec, msg.header.stamp.nanosec = ns // 1_000_000_000, ns % 1_000_000_000

    def _make_image(self, k: int) -> Image:
        msg = Image()
        self._stamp(msg, k, self.image_hz)
        msg.header.frame_id = "stereo_left_optical_frame"
        msg.height, msg.width, msg.encoding, msg.step = self.h, self.w, "rgb8", self.w * 3
        msg.data = np.roll(self.base, k * 3, axis=1).tobytes()
        return msg

    def _make_tf(self, k: int) -> TFMessage:
        t = TransformStamped()
        self._stamp(t, k, 100.0)
        t.header.frame_id, t.child_frame_id = "odom", "base_link"
        t.transform.translation.x = 0.001 * k
        t.transform.rotation.w = 1.0
        return TFMessage(transforms=[t])

    def _make_joints(self, k: int) -> JointState:
        msg = JointState()
        self._stamp(msg, k, 100.0)
        msg.name = JOINTS
        msg.position = [float(v) for v in np.sin(0.01 * k + np.arange(5))]
        msg.velocity = [0.0] * 5
        return msg

    def _make_clock(self, k: int) -> Clock:
        msg = Clock()
        ns = int(k * 1e7)
        msg.clock.sec, msg.clock.nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        return msg

    def _make_odom(self, k: int) -> Odometry:
        msg = Odometry()
        self._stamp(msg, k, 50.0)
        msg.header.frame_id, msg.child_frame_id = "odom", "base_link"
        msg.pose.pose.position.x = 0.002 * k
        msg.pose.pose.orientation.w = 1.0
        return msg

    def _make_servo(self, k: int) -> ServoState:
        msg = ServoState()
        self._stamp(msg, k, 30.0)
        msg.controller, msg.phase, msg.fruit_id = "shi_p", "approach", "t0"
        msg.e_v = [float(40.0 * np.exp(-0.05 * k)), float(-20.0 * np.exp(-0.05 * k)), 0.1]
        msg.pixel_error = float(np.hypot(msg.e_v[0], msg.e_v[1]))
        msg.depth_estimate = float("nan")
        msg.time_bound = float("nan")
        msg.joint_velocity = [0.0] * 5
        return msg

    def _make_fruits(self, k: int) -> FruitArray:
        msg = FruitArray()
        self._stamp(msg, k, 2.0)
        msg.header.frame_id = "map"
        for i in range(12):
            f = Fruit(
                id=f"t{i}", diameter=0.07, ripeness=0.9, stage=Fruit.RIPE, confidence=1.0, source="truth"
            )
            f.position.x, f.position.y, f.position.z = 0.3 * i, 0.4, 0.8
            msg.fruits.append(f)
        return msg

    def _make_event(self, k: int) -> Event:
        msg = Event()
        self._stamp(msg, k, 1.0)
        msg.kind, msg.fruit_id, msg.detail = "heartbeat", f"t{k % 12}", f"event {k}"
        return msg

    def all_matched(self) -> bool:
        return all(pub.get_subscription_count() > 0 for _, _, pub, _ in self.streams) and (
            self.static_pub.get_subscription_count() > 0
        )

    def run(self, duration_s: float) -> None:
        t = TransformStamped()
        t.header.frame_id, t.child_frame_id = "base_link", "stereo_left_optical_frame"
        t.transform.rotation.w = 1.0
        self.static_pub.publish(TFMessage(transforms=[t]))
        self.counts["/tf_static"] += 1
        start = time.monotonic()
        ticks = [0] * len(self.streams)
        end = start + duration_s
        while rclpy.ok():
            now = time.monotonic()
            if now >= end:
                break
            due = []
            for i, (_topic, hz, _pub, _make) in enumerate(self.streams):
                due.append(start + ticks[i] / hz)
            i = int(np.argmin(due))
            wait = due[i] - now
            if wait > 0:
                time.sleep(wait)
            topic, _hz, pub, make = self.streams[i]
            pub.publish(make(ticks[i]))
            self.counts[topic] += 1
            ticks[i] += 1


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=10.0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--small", action="store_true", help="320x240 images at 10 Hz (sample bags)")
    p.add_argument("--counts", type=Path, required=True, help="write published counts here (JSON)")
    p.add_argument("--match-timeout", type=float, default=30.0)
    a = p.parse_args(argv)
    rclpy.init()
    node = LoadPublisher(a.seed, a.small)
    try:
        deadline = time.monotonic() + a.match_timeout
        while not node.all_matched():
            if time.monotonic() > deadline:
                missing = [t for t, _, pub, _ in node.streams if pub.get_subscription_count() == 0]
                print(
                    f"load_publisher: no subscriber on {missing} after {a.match_timeout} s", file=sys.stderr
                )
                return 1
            rclpy.spin_once(node, timeout_sec=0.05)
        print("load_publisher: all topics matched, publishing", flush=True)
        node.run(a.duration)
        a.counts.write_text(json.dumps(node.counts, indent=1) + "\n")
        print(f"load_publisher: published {sum(node.counts.values())} messages", flush=True)
        time.sleep(1.0)  # keep the writers alive while reliable readers fetch the last samples
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
