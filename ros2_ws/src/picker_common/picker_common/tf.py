"""/tf and /tf_static over the genuine tf2_msgs/TFMessage type (official or the identical compat build).

`TfPublisher` sends moving links on /tf and accumulates static mounts in one latched /tf_static message
(as tf2_ros' static broadcaster does). `TfListener` fills a pure `picker_core.transforms.TransformBuffer`
(history per moving edge, lookups at a stamp, like tf2's buffer).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from geometry_msgs.msg import Transform, TransformStamped
from picker_core.transforms import (
    Matrix4,
    StampedTransform,
    TransformBuffer,
    TransformTree,
    matrix_to_quaternion,
    quaternion_to_matrix,
)
from rclpy.node import Node
from rclpy.time import Time
from tf2_msgs.msg import TFMessage

from picker_common import qos


def matrix_to_transform(t: Matrix4) -> Transform:
    out = Transform()
    out.translation.x, out.translation.y, out.translation.z = (float(v) for v in t[:3, 3])
    q = matrix_to_quaternion(t[:3, :3])
    out.rotation.x, out.rotation.y, out.rotation.z, out.rotation.w = (float(v) for v in q)
    return out


def transform_to_matrix(tr: Transform) -> Matrix4:
    t = np.eye(4)
    r = tr.rotation
    t[:3, :3] = quaternion_to_matrix((r.x, r.y, r.z, r.w))
    t[:3, 3] = (tr.translation.x, tr.translation.y, tr.translation.z)
    return t


def stamped(parent: str, child: str, parent_T_child: Matrix4, stamp) -> TransformStamped:  # noqa: ANN001
    msg = TransformStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = parent
    msg.child_frame_id = child
    msg.transform = matrix_to_transform(parent_T_child)
    return msg


class TfPublisher:
    def __init__(self, node: Node) -> None:
        self._pub = node.create_publisher(TFMessage, "/tf", qos.TF)
        self._static_pub = node.create_publisher(TFMessage, "/tf_static", qos.LATCHED)
        self._static: dict[str, TransformStamped] = {}

    def send(self, transforms: Iterable[TransformStamped]) -> None:
        self._pub.publish(TFMessage(transforms=list(transforms)))

    def send_static(self, transforms: Iterable[TransformStamped]) -> None:
        for t in transforms:
            self._static[t.child_frame_id] = t
        self._static_pub.publish(TFMessage(transforms=list(self._static.values())))


class TfListener:
    """Buffers every edge seen on /tf (with history) and /tf_static. /tf is taken with a deep queue
    (qos.TF_LISTENER), so a node busy for seconds loses no samples; lookups into a stretch whose samples
    were lost anyway raise HistoryGapError rather than interpolate across it."""

    def __init__(self, node: Node, buffer: TransformBuffer | None = None) -> None:
        self.buffer = buffer if buffer is not None else TransformBuffer()
        self._log = node.get_logger()
        node.create_subscription(TFMessage, "/tf", lambda m: self._on(m, False), qos.TF_LISTENER)
        node.create_subscription(TFMessage, "/tf_static", lambda m: self._on(m, True), qos.LATCHED)

    def _on(self, msg: TFMessage, static: bool) -> None:
        for t in msg.transforms:
            try:
                self.buffer.set(StampedTransform(t.header.frame_id, t.child_frame_id,
                                                 transform_to_matrix(t.transform),
                                                 Time.from_msg(t.header.stamp).nanoseconds * 1e-9, static))
            except (ValueError, LookupError) as exc:
                self._log.warning(f"dropping transform {t.header.frame_id}->{t.child_frame_id}: {exc}",
                                  throttle_duration_sec=5.0)

    @property
    def tree(self) -> TransformTree:
        """The latest transform of every edge."""
        return self.buffer.latest

    def lookup(self, target: str, source: str, stamp_s: float | None = None) -> Matrix4:
        """target_T_source at `stamp_s` (s, e.g. an image's header stamp); None = latest."""
        return self.buffer.lookup(target, source, stamp_s)
