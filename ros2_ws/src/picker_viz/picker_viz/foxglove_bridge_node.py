"""Node `foxglove_bridge`: the running graph served to Foxglove over its WebSocket protocol (foxglove-sdk),
on localhost by default (`host`, `port`).

Every topic with a publisher (one type, a definition found by picker_bag.types; hidden ones only with
`include_hidden`, none matching `exclude`) is advertised as a channel with its ros2msg schema and cdr
encoding, the same schemas the bag writer stores, so Foxglove decodes live data and bags alike. A topic is
subscribed in ROS (raw CDR, QoS matched to its publishers like the recorder) only while a Foxglove client
subscribes to its channel: an idle viewer costs nothing, and an image panel makes the simulator render
that camera as any subscriber would. Log time: the node's clock (sim time with use_sim_time).
"""

from __future__ import annotations

import re
import threading
from dataclasses import dataclass, field
from typing import Any

import foxglove
from picker_bag.qos import recorder_min_depth, recorder_request
from picker_bag.rclpy_conv import message_class, qos_spec_from_rclpy, subscription_qos
from picker_bag.types import InvalidMessageTypeError, TypeRegistry, UnknownMessageTypeError
from picker_common.diagnostics import Diagnostics
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from rclpy.node import Node
from rclpy.subscription import Subscription

HIDDEN = re.compile(r"(^|/)_")


@dataclass(frozen=True)
class FoxgloveBridgeParams:
    host: str = field(default="127.0.0.1", metadata=param("address to listen on (127.0.0.1: this machine only)"))
    port: int = field(default=8765, metadata=param("WebSocket port (0: any free port, logged)", range=(0, 65535)))
    exclude: str = field(default="", metadata=param("regex of topics not to serve (empty: none)"))
    include_hidden: bool = field(default=False, metadata=param("serve hidden topics (e.g. action feedback)"))
    discovery_period_s: float = field(default=0.5, metadata=param("graph polling period (s)", range=(0.05, 10.0)))


class _Listener(foxglove.ServerListener):
    """Client subscriptions per topic (called from the server's threads)."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.clients: dict[str, set[int]] = {}

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self.lock:
            self.clients.setdefault(channel.topic, set()).add(client.id)

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self.lock:
            self.clients.get(channel.topic, set()).discard(client.id)

    def wanted(self) -> set[str]:
        with self.lock:
            return {t for t, ids in self.clients.items() if ids}


class FoxgloveBridgeNode(Node):
    def __init__(self) -> None:
        super().__init__("foxglove_bridge")
        self.p = declare_params(self, FoxgloveBridgeParams)
        try:
            self._exclude = re.compile(self.p.exclude) if self.p.exclude else None
        except re.error as exc:
            raise ParameterError(f"parameter 'exclude': {exc}") from exc
        self.registry = TypeRegistry()
        self.listener = _Listener()
        self.channels: dict[str, tuple[foxglove.Channel, str]] = {}
        self._subs: dict[str, Subscription] = {}
        self._skipped: set[str] = set()
        self._forwarded = 0
        try:
            self.server = foxglove.start_server(name="picker", host=self.p.host, port=self.p.port,
                                                server_listener=self.listener)
        except Exception as exc:  # noqa: BLE001 - e.g. the port is taken: name it
            raise ParameterError(f"parameters 'host'/'port': cannot serve on {self.p.host}:{self.p.port}: "
                                 f"{exc}") from exc
        self.create_timer(self.p.discovery_period_s, self._discover)
        Diagnostics(self).add("live view", lambda: (0, f"ws://{self.p.host}:{self.server.port}", {
            "channels": len(self.channels), "subscribed": len(self._subs), "forwarded": self._forwarded}))
        self.get_logger().info(f"foxglove_bridge: serving ws://{self.p.host}:{self.server.port}")

    def _serves(self, topic: str) -> bool:
        if HIDDEN.search(topic) and not self.p.include_hidden:
            return False
        return not (self._exclude is not None and self._exclude.search(topic)) and topic not in self._skipped

    def _discover(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or not self._serves(topic):
                continue
            if len(types) != 1 or not self.count_publishers(topic):
                continue
            try:
                schema = foxglove.Schema(name=types[0], encoding="ros2msg",
                                         data=self.registry.msgdef(types[0]).encode())
                message_class(types[0])
            except (UnknownMessageTypeError, InvalidMessageTypeError, ImportError, AttributeError) as exc:
                self._skipped.add(topic)
                self.get_logger().warning(f"not serving {topic}: {exc}")
                continue
            self.channels[topic] = (foxglove.Channel(topic, schema=schema, message_encoding="cdr"), types[0])
        wanted = self.listener.wanted()
        for topic in wanted - set(self._subs):
            if topic in self.channels:
                self._subscribe(topic)
        for topic in set(self._subs) - wanted:
            self.destroy_subscription(self._subs.pop(topic))

    def _subscribe(self, topic: str) -> None:
        channel, msgtype = self.channels[topic]
        offers = [qos_spec_from_rclpy(i.qos_profile) for i in self.get_publishers_info_by_topic(topic)]
        qos = subscription_qos(recorder_request(offers, recorder_min_depth(msgtype)))
        clock = self.get_clock()

        def forward(data: bytes) -> None:
            channel.log(data, log_time=clock.now().nanoseconds)
            self._forwarded += 1

        self._subs[topic] = self.create_subscription(message_class(msgtype), topic, forward, qos, raw=True)

    def destroy_node(self) -> None:
        self.server.stop()
        super().destroy_node()


def main(args: list[str] | None = None) -> None:
    raise SystemExit(run_node(FoxgloveBridgeNode, args))


if __name__ == "__main__":
    main()
