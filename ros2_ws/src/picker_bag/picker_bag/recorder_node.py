"""recorder: record topics (raw CDR) into a rosbag2 bag (metadata.yaml v9 + zstd-chunked MCAP).

Usage (what `scripts/record.sh` runs; `ros2 run picker_bag recorder` takes the same options):
    recorder [-o bags/NAME] [--all | TOPIC ...] [--exclude REGEX] [--overwrite] [--ros-args ...]
or with ROS parameters only (what `scripts/start_node.sh recorder` passes):
    -p output:=bags/NAME -p topics:=/a,/b -p all_topics:=false -p use_sim_time:=true

With resume_split (what scripts/harvest.sh passes: its supervisor restarts a dead recorder), an existing
bag is continued in a new split (picker_bag.splits): earlier interrupted splits are repaired first, and the
closing recorder writes one metadata.yaml over all of them.
Topics that appear later are found by polling the graph; each is subscribed (raw bytes) once it has a
publisher, with a QoS that matches every publisher's offer (reliable / transient local only when all
publishers offer it; `/tf_static` therefore latched). SIGINT/SIGTERM drain the queue and close the bag;
after a SIGKILL run `scripts/bag_recover.sh BAG`. Log time = the DDS reception time (system clock), or
the node's clock (sim time) with use_sim_time.
"""

from __future__ import annotations

import datetime as dt
import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import rclpy
import rclpy.utilities
from picker_common.diagnostics import Diagnostics
from picker_common.node_main import run_node
from picker_common.params import declare_params
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.subscription import Subscription

from picker_bag.node_params import RecorderParams, recorder_overrides, split_list
from picker_bag.qos import QosSpec, recorder_min_depth, recorder_request
from picker_bag.rclpy_conv import message_class, qos_spec_from_rclpy, subscription_qos
from picker_bag.recorder import RecorderCore, TopicSelection, disk_use
from picker_bag.split_writer import SplitWriter
from picker_bag.splits import next_split, repair_all, split_files, write_metadata
from picker_bag.types import InvalidMessageTypeError, TypeRegistry, UnknownMessageTypeError
from picker_bag.writer import BagWriteError, TopicSpec, WriterOptions

# At most this many queued messages are taken per topic at shutdown (the deepest reader queue is 2000).
_DRAIN_CAP = 10_000


def default_output() -> Path:
    """bags/rosbag2_<date-time> under the working directory (the scripts run the recorder from the
    repository root), like the genuine `ros2 bag record`'s rosbag2_<date-time>."""
    return Path("bags") / dt.datetime.now().strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


class RecorderNode(Node):
    def __init__(self, overrides: Sequence[Parameter] = ()) -> None:
        super().__init__("recorder", parameter_overrides=list(overrides))
        self.cfg = declare_params(self, RecorderParams)
        topics = split_list(self.cfg.topics)
        self.selection = TopicSelection(
            all_topics=self.cfg.all_topics or not topics,
            topics=tuple(self._expand(t) for t in topics),
            exclude_regex=self.cfg.exclude or None,
        )
        self.output = Path(self.cfg.output) if self.cfg.output else default_output()
        self.registry = TypeRegistry()
        self.split = 0
        if self.cfg.resume_split and self.output.is_dir() and split_files(self.output):
            repaired = repair_all(self.output)  # before the new split exists: it is never "interrupted"
            self.split = next_split(self.output)
            self.get_logger().warn(
                f"{self.output} exists: recording split {self.split}"
                + (f" (repaired {', '.join(p.name for p in repaired)})" if repaired else ""))
        options = WriterOptions(
            split_index=self.split,
            overwrite=self.cfg.overwrite,
            chunk_max_age_s=self.cfg.chunk_max_age_s,
            zstd_level=self.cfg.zstd_level,
            max_bytes=int(self.cfg.max_bag_mb * 1024 * 1024) if self.cfg.max_bag_mb > 0 else None,
        )
        self.writer = SplitWriter(self.output, self.registry, options, max_bytes=self.cfg.split_max_bytes,
                                  max_duration_ns=int(self.cfg.split_max_duration_s * 1e9))
        self.writer.on_stop = self._on_writer_stop
        self.core = RecorderCore(self.writer, on_error=self._on_writer_error)
        self.core.start()  # raises BagExistsError before any subscription exists
        self._subs: dict[str, tuple[Subscription, QosSpec]] = {}
        self._skipped: set[str] = set()
        self._closed = False
        self._use_sim_time = bool(self.get_parameter("use_sim_time").value)
        self.create_timer(self.cfg.discovery_period_s, self._discover)
        Diagnostics(self).add("bag", lambda: disk_use(self.output, self.core))  # disk use, free space
        self.get_logger().info(
            f"recording to {self.output} ({'all topics' if self.selection.all_topics else ', '.join(topics)})"
        )
        self._discover()

    def _expand(self, topic: str) -> str:
        return topic if topic.startswith("/") else (self.get_namespace().rstrip("/") + "/" + topic)

    def _on_writer_stop(self, reason: str) -> None:
        self.get_logger().error(f"recording stopped: {reason}")

    def _on_writer_error(self, reason: str) -> None:
        self.get_logger().fatal(reason)

    def _discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher; re-match QoS when publishers change."""
        if self.core.stopped_reason is not None:
            return
        for name, types in self.get_topic_names_and_types():
            if not self.selection.wants(name) or name in self._skipped:
                continue
            pubs = [p for p in self.get_publishers_info_by_topic(name) if not self._is_self(p)]
            if not pubs:
                continue
            if len(types) != 1:
                self._skip(name, f"has {len(types)} types ({', '.join(types)})")
                continue
            offers = [qos_spec_from_rclpy(p.qos_profile) for p in pubs]
            request = recorder_request(offers, recorder_min_depth(types[0]))
            current = self._subs.get(name)
            if current is not None:
                if (current[1].reliability, current[1].durability) != (
                    request.reliability,
                    request.durability,
                ):
                    self.get_logger().warning(f"{name}: publishers changed QoS; re-subscribing ({request})")
                    self.destroy_subscription(current[0])
                    self._subscribe(name, types[0], request)
                continue
            try:
                spec = self._topic_spec(name, types[0], offers, pubs)
            except (UnknownMessageTypeError, InvalidMessageTypeError) as exc:
                self._skip(name, str(exc))
                continue
            try:
                message_class(types[0])
            except (ImportError, AttributeError) as exc:
                self._skip(name, f"type {types[0]} is not importable here ({exc})")
                continue
            self.core.add_topic(spec)
            self._subscribe(name, types[0], request)

    def _is_self(self, info: Any) -> bool:
        return info.node_name == self.get_name() and info.node_namespace == self.get_namespace()

    def _skip(self, name: str, why: str) -> None:
        self._skipped.add(name)
        self.get_logger().warning(f"not recording {name}: {why}")

    def _topic_spec(self, name: str, msgtype: str, offers: list[QosSpec], pubs: list[Any]) -> TopicSpec:
        computed = self.registry.rihs01(msgtype)
        offered = {str(p.topic_type_hash) for p in pubs} - {"INVALID", ""}
        if offered and computed not in offered:
            self.get_logger().warning(
                f"{name}: publishers offer type hash {sorted(offered)}, the definition found here hashes to "
                f"{computed}; recording the publishers' hash"
            )
        type_hash = sorted(offered)[0] if offered else computed
        return TopicSpec(
            name, msgtype, tuple(offers), type_hash=type_hash, msgdef=self.registry.msgdef(msgtype)
        )

    def _subscribe(self, name: str, msgtype: str, request: QosSpec) -> None:
        msg_class = message_class(msgtype)
        submit = self.core.submit
        clock = self.get_clock()
        use_sim = self._use_sim_time

        def on_message(data: bytes, info: Any) -> None:
            t_ns = (
                clock.now().nanoseconds
                if use_sim
                else int(info.get("received_timestamp", 0)) or time.time_ns()
            )
            submit(name, t_ns, data)

        # rclpy passes MessageInfo to two-argument callbacks (its type stub only knows one argument).
        sub = self.create_subscription(msg_class, name, on_message, subscription_qos(request), raw=True)  # type: ignore[arg-type]
        self._subs[name] = (sub, request)
        self.get_logger().info(
            f"recording {name} [{msgtype}] ({'reliable' if request.reliable else 'best effort'}, "
            f"{'transient local' if request.transient_local else 'volatile'})"
        )

    def _drain_dds_queues(self) -> int:
        """Take what DDS already received but the executor had not taken yet (a reader lagging behind
        under CPU contention): without this, SIGINT would drop it. Works after the context's shutdown."""
        total = 0
        clock, use_sim = self.get_clock(), self._use_sim_time
        for name, (sub, _req) in self._subs.items():
            for _ in range(_DRAIN_CAP):
                try:
                    with sub.handle:
                        taken = sub.handle.take_message(sub.msg_type, True)
                except Exception:  # noqa: BLE001 - a subscription that is already gone has nothing to give
                    break
                if taken is None:
                    break
                data, info = taken
                t_ns = (
                    clock.now().nanoseconds
                    if use_sim
                    else int(info.get("received_timestamp", 0)) or time.time_ns()
                )
                self.core.submit(name, t_ns, data)
                total += 1
        return total

    def close(self) -> None:
        """Stop subscribing, drain, close the bag; print one summary line."""
        if self._closed:
            return
        self._closed = True
        drained = self._drain_dds_queues()
        if drained:
            self.get_logger().info(f"took {drained} messages still queued in DDS at shutdown")
        for sub, _ in self._subs.values():
            self.destroy_subscription(sub)
        summary = self.core.stop()
        if self.split > 0:
            write_metadata(self.output)  # one metadata.yaml over every split
        stats = self.core.stats
        line = (
            f"recorder: {summary.path}: {summary.messages} messages on "
            f"{len(summary.messages_per_topic)} topics, "
            f"{summary.bytes_on_disk / 1048576:.1f} MiB"
            + (f" ({summary.stopped_reason})" if summary.stopped_reason else "")
        )
        print(line, flush=True)
        if self.cfg.stats_file:
            Path(self.cfg.stats_file).write_text(
                json.dumps(
                    {
                        "received": dict(stats.received),
                        "recorded": summary.messages_per_topic,
                        "max_backlog_bytes": stats.max_backlog_bytes,
                        "received_bytes": stats.received_bytes,
                        "stopped_reason": summary.stopped_reason,
                        "bytes_on_disk": summary.bytes_on_disk,
                    },
                    indent=1,
                )
            )

    def destroy_node(self) -> None:
        try:
            self.close()
        finally:
            super().destroy_node()


def main(args: list[str] | None = None) -> int:
    argv = list(sys.argv if args is None else args)
    non_ros = rclpy.utilities.remove_ros_args(argv)[1:]
    overrides = [Parameter(name, value=value) for name, value in recorder_overrides(non_ros)]

    def build() -> RecorderNode:
        try:
            return RecorderNode(overrides)
        except (BagWriteError, ValueError) as exc:
            print(f"recorder: {exc}", file=sys.stderr)
            raise SystemExit(2) from None

    return run_node(build, argv)


if __name__ == "__main__":
    sys.exit(main())
