"""Test process for the recorder: deterministic messages whose bytes the test can regenerate.

    bag_talker.py --count N [--rate HZ] [--late-topic]

Publishes /tf_static (latched) once at start-up, then waits until /chatter and /cam have a subscriber,
then N messages on each of /chatter (String "msg <k>", reliable) and /cam (160x120 rgb8 Image with
header.stamp.sec = k, best effort), interleaved, at HZ. With --late-topic, /late (String) is created only
after the first half. Prints "bag_talker: done" and stays 1 s so reliable readers get the last samples.
"""

import argparse
import time

import numpy as np
import rclpy
from geometry_msgs.msg import TransformStamped
from picker_common import qos
from sensor_msgs.msg import Image
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage


def image(k: int) -> Image:
    msg = Image(height=120, width=160, encoding="rgb8", step=480)
    msg.header.stamp.sec = k
    msg.header.frame_id = "cam"
    msg.data = np.random.default_rng(k).integers(0, 255, 120 * 160 * 3, dtype=np.uint8).tobytes()
    return msg


def static_tf() -> TFMessage:
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = "base_link", "cam"
    t.transform.translation.x = 0.25
    t.transform.rotation.w = 1.0
    return TFMessage(transforms=[t])


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--count", type=int, default=100)
    p.add_argument("--rate", type=float, default=100.0)
    p.add_argument("--late-topic", action="store_true")
    a = p.parse_args()
    rclpy.init()
    node = rclpy.create_node("bag_talker")
    tf_static = node.create_publisher(TFMessage, "/tf_static", qos.LATCHED)
    tf_static.publish(static_tf())
    chatter = node.create_publisher(String, "/chatter", qos.STATE)
    cam = node.create_publisher(Image, "/cam", qos.SENSOR)
    late = None
    deadline = time.monotonic() + 30.0
    while chatter.get_subscription_count() == 0 or cam.get_subscription_count() == 0:
        if time.monotonic() > deadline:
            raise SystemExit("bag_talker: no subscriber within 30 s")
        rclpy.spin_once(node, timeout_sec=0.05)
    period = 1.0 / a.rate
    for k in range(a.count):
        if a.late_topic and k == a.count // 2:
            late = node.create_publisher(String, "/late", qos.STATE)
            while late.get_subscription_count() == 0 and time.monotonic() < deadline + 30.0:
                rclpy.spin_once(node, timeout_sec=0.05)
        chatter.publish(String(data=f"msg {k}"))
        cam.publish(image(k))
        if late is not None:
            late.publish(String(data=f"late {k}"))
        time.sleep(period)
    print("bag_talker: done", flush=True)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.try_shutdown()


if __name__ == "__main__":
    main()
