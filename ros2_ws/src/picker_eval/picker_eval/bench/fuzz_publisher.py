"""Publishes picker_eval.bench.fuzz messages over DDS on the topics a live graph subscribes (rclpy).

One publisher per KINDS topic, each with the QoS of the graph's own publisher of it (picker_common.qos), so a
fuzzed message reaches every subscriber a real one does. `FuzzPublisher.step(now_s, budget)` publishes up to
`budget` messages, kinds in turn, stamps relative to `now_s` (the graph's sim clock). The fuzzer is strict
(every message one its receiver must drop): a running harvest is fuzzed, and a well-formed or clamped command
from a stranger would be executed, as it should be.
"""

from __future__ import annotations

from typing import Any

from picker_common import qos
from rclpy.node import Node

from picker_eval.bench.fuzz import KINDS, Fuzzer

QOS = {
    "cmd_vel": qos.COMMAND, "arm_velocity": qos.COMMAND, "trajectory": qos.COMMAND, "gripper": qos.COMMAND,
    "fruits": qos.STATE, "servo_state": qos.STATE, "stereo_image": qos.SENSOR, "hand_image": qos.SENSOR,
    "stereo_info": qos.CAMERA_INFO, "hand_info": qos.CAMERA_INFO,
}


class FuzzPublisher:
    def __init__(self, node: Node, seed: int, kinds: tuple[str, ...] = tuple(KINDS)) -> None:
        unknown = [k for k in kinds if k not in KINDS]
        if unknown:
            raise ValueError(f"unknown fuzz kinds {unknown} (known: {', '.join(KINDS)})")
        self.fuzzer = Fuzzer(seed, strict=True)
        self.kinds = kinds
        self.pubs: dict[str, Any] = {}
        for kind in kinds:
            topic, build = KINDS[kind]
            msg_type = type(build(Fuzzer(0, strict=True), 0.0))
            self.pubs[kind] = node.create_publisher(msg_type, topic, QOS[kind])
        self._next = 0
        self.sent = 0

    def step(self, now_s: float, budget: int) -> int:
        """Publish `budget` messages (kinds in turn); returns how many."""
        for _ in range(max(budget, 0)):
            kind = self.kinds[self._next % len(self.kinds)]
            self._next += 1
            self.pubs[kind].publish(self.fuzzer.message(kind, now_s))
            self.sent += 1
        return max(budget, 0)

    def destroy(self, node: Node) -> None:
        for pub in self.pubs.values():
            node.destroy_publisher(pub)
        self.pubs.clear()
