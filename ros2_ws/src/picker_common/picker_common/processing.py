"""Per-frame processing cost of a perception node, logged and published on /diagnostics.

The node calls `add(ms)` once per frame; `report()` (called from its callbacks) logs the median every
LOG_PERIOD_S and publishes a DiagnosticStatus `<node>: processing` with the run's frame count, median and
p90 (ms of wall time around the core call: on a loaded machine it includes waiting for a core) every
PUBLISH_PERIOD_S of wall time. Benchmarks and harvest_run read it from there.
"""

from __future__ import annotations

import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node
from std_msgs.msg import Header

from picker_common import qos
from picker_common.diagnostics import TOPIC

LOG_PERIOD_S = 10.0
PUBLISH_PERIOD_S = 2.0


class ProcessingReport:
    def __init__(self, node: Node, what: str) -> None:
        self._node = node
        self._what = what  # "pair" | "frame"
        self._ms: list[float] = []  # one float per frame: a long harvest has a few thousand
        self._last_log = self._last_pub = time.monotonic()
        self._pub = node.create_publisher(DiagnosticArray, TOPIC, qos.STATE)

    def add(self, ms: float) -> None:
        self._ms.append(float(ms))

    def stats(self) -> dict[str, float]:
        a = np.asarray(self._ms)
        if a.size == 0:
            return {"frames": 0.0}
        return {"frames": float(a.size), "median_ms": float(np.median(a)), "p90_ms": float(np.percentile(a, 90))}

    def report(self) -> None:
        now = time.monotonic()
        log_due, pub_due = now - self._last_log >= LOG_PERIOD_S, now - self._last_pub >= PUBLISH_PERIOD_S
        if not self._ms or not (log_due or pub_due):
            return  # called once per frame: the statistics only when due
        s = self.stats()
        if log_due:
            self._last_log = now
            recent = float(np.median(self._ms[-100:]))
            self._node.get_logger().info(
                f"{self._what} processing median {recent:.1f} ms (last {min(100, len(self._ms))}), "
                f"{s['median_ms']:.1f} ms over {len(self._ms)}"
            )
        if pub_due:
            self._last_pub = now
            status = DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name=f"{self._node.get_name()}: processing",
                message=f"{s['median_ms']:.1f} ms per {self._what} (median)",
                hardware_id=self._node.get_name(),
                values=[KeyValue(key=k, value=f"{v:.3f}") for k, v in s.items()],
            )
            stamp = self._node.get_clock().now().to_msg()
            self._pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=[status]))
