"""A node's /diagnostics: named status tasks published together, about once a second of wall time.

The topic is absolute (`/diagnostics`): a robot pushed into a namespace (`-r __ns:=/robot1`) still reaches
the one aggregator, as diagnostic_updater does. Each task returns (level, message, values) and becomes one
DiagnosticStatus named `<node>: <task>` with the node's name as hardware_id; a task that raises is
reported as ERROR with the exception (the node keeps running).

    diag = Diagnostics(node)
    diag.add("bag", lambda: (OK, "recording", {"bytes": n}))
    node.create_timer(period, diag.loop("control", self._on_timer, rate_hz, state=lambda: {...}))

`loop` wraps a periodic callback: its task reports the achieved rate (node clock: sim time under a
simulator) against the target, WARN below half of it, with the node's own state values. `RateMeter`
counts events (control steps, messages) and gives their rate over the last window.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from std_msgs.msg import Header

from picker_common import qos

TOPIC = "/diagnostics"
OK, WARN, ERROR, STALE = (DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR,
                          DiagnosticStatus.STALE)
Report = tuple[bytes | int, str, Mapping[str, object]]  # level: a DiagnosticStatus constant or 0..3
Task = Callable[[], Report]


def status(node_name: str, task: str, level: bytes | int, message: str,
           values: Mapping[str, object]) -> DiagnosticStatus:
    """One DiagnosticStatus; floats with 4 significant decimals, everything else as str()."""
    return DiagnosticStatus(level=bytes([level]) if isinstance(level, int) else level, name=f"{node_name}: {task}",
                            message=message, hardware_id=node_name,
                            values=[KeyValue(key=str(k), value=_text(v)) for k, v in values.items()])


def _text(v: object) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


class Diagnostics:
    def __init__(self, node: Node, period_s: float = 1.0) -> None:
        self._node = node
        self._tasks: dict[str, Task] = {}
        self._pub = node.create_publisher(DiagnosticArray, TOPIC, qos.STATE)
        # Wall time: diagnostics also tell when sim time stalls.
        node.create_timer(period_s, self.publish, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, task: str, fn: Task) -> None:
        self._tasks[task] = fn

    def loop(self, task: str, fn: Callable[[], None], target: float | Callable[[], float],
             state: Callable[[], Mapping[str, object]] | None = None) -> Callable[[], None]:
        """`fn`, counted: the task `task` reports its rate against `target` Hz (a callable: a rate that
        changes at run time) and `state()`'s values."""
        clock = self._node.get_clock()
        meter = RateMeter(now=lambda: clock.now().nanoseconds * 1e-9)

        def report() -> Report:
            hz = meter.hz()
            target_hz = target() if callable(target) else target
            level = WARN if meter.count > 1 and hz < 0.5 * target_hz else OK
            values: dict[str, object] = {"rate_hz": hz, "target_hz": float(target_hz), "steps": meter.count}
            values.update(state() if state is not None else {})
            return level, f"{hz:.1f} Hz (target {target_hz:g})", values

        def counted() -> None:
            meter.tick()
            fn()

        self.add(task, report)
        return counted

    def publish(self) -> None:
        name = self._node.get_name()
        out = []
        for task, fn in self._tasks.items():
            try:
                level, message, values = fn()
            except Exception as exc:  # noqa: BLE001 - a broken report must not stop the node
                level, message, values = ERROR, f"diagnostics task failed: {exc!r}", {}
            out.append(status(name, task, level, message, values))
        if out:
            stamp = self._node.get_clock().now().to_msg()
            self._pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=out))


class RateMeter:
    """Events per second over the last `window_s` seconds of `now()` (default: wall time, monotonic)."""

    def __init__(self, window_s: float = 5.0, now: Callable[[], float] = time.monotonic) -> None:
        self._window = window_s
        self._now = now
        self._times: deque[float] = deque()
        self.count = 0

    def tick(self) -> None:
        now = self._now()
        if self._times and now < self._times[-1]:  # the clock went back (a replayed or reset sim time)
            self._times.clear()
        self._times.append(now)
        self.count += 1
        self._trim(now)

    def _trim(self, now: float) -> None:
        while self._times and now - self._times[0] > self._window:
            self._times.popleft()

    def hz(self) -> float:
        self._trim(self._now())
        if len(self._times) < 2:
            return 0.0
        span = self._times[-1] - self._times[0]
        return (len(self._times) - 1) / span if span > 0 else 0.0
