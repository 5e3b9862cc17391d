"""Node `supervisor`: runs the graph's node processes of one run and keeps them alive (a thin adapter).

The decisions are picker_core.supervision.Policy's (respawn with back-off and a limit, heartbeat loss,
required children); the process handling is picker_supervisor.processes', the run directory's files
picker_supervisor.run_files'. The children to run are the spec files RUN_DIR/supervise/*.json
(scripts/start_node.sh writes them; a removed spec stops its child), polled every `spec_poll_s`.

Publishes supervisor/events (picker_interfaces/Event, detail "NODE: what happened"; kinds node_started,
node_respawned, node_died, node_failed, node_exited, heartbeat_lost, graph_stopping) and diagnostics
(diagnostic_msgs/DiagnosticArray, one status `supervisor: NODE` per child: OK running, WARN starting or
backing off, ERROR given up or ended, at `diagnostics_period_s` and on every change).
Subscribes /clock (event stamps; heartbeats count only while the simulation clock advances) and each
child's heartbeat topic (raw, any type). The supervisor's own clock is the wall clock: run it without
use_sim_time. On shutdown (SIGINT/SIGTERM) it stops every child (SIGINT, SIGTERM, SIGKILL); when a
required child ends (the simulator) it stops the whole graph and exits, its reason in supervisor.json.
"""

from __future__ import annotations

import importlib
import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import rclpy
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from picker_common import qos
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from picker_core.supervision import ENDED_STATES, LIVE_STATES, Child, ChildState, Policy, SupervisorParams
from picker_interfaces.msg import Event
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Header

from picker_supervisor.processes import ChildProcess, stop_all
from picker_supervisor.run_files import STATE_FILE, ChildSpec, read_specs, write_atomic

TICK_S = 0.1  # wall seconds between two checks of the children
WORLD_RUNNING_S = 1.0  # /clock advanced within this much wall time: the simulation runs
HEARTBEAT_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)  # matches any publisher
LEVELS = {ChildState.RUNNING: DiagnosticStatus.OK, ChildState.STARTING: DiagnosticStatus.WARN,
          ChildState.BACKOFF: DiagnosticStatus.WARN, ChildState.STOPPING: DiagnosticStatus.WARN}


@dataclass(frozen=True)
class NodeParams:
    run_dir: str = field(default="", metadata=param(
        "the run's log directory: child specs in supervise/, pids, logs and supervisor.json (required)"))
    spec_poll_s: float = field(default=0.3, metadata=param("child spec poll period (s, wall)", range=(0.05, 10.0)))
    diagnostics_period_s: float = field(default=1.0, metadata=param(
        "diagnostics period (s, wall)", range=(0.1, 60.0)))


def message_class(type_name: str) -> Any:
    """The Python class of 'pkg/msg/Type'."""
    pkg, kind, name = type_name.split("/")
    return getattr(importlib.import_module(f"{pkg}.{kind}"), name)


class SupervisorNode(Node):
    def __init__(self) -> None:
        super().__init__("supervisor")
        self.p = declare_params(self, SupervisorParams)
        self.n = declare_params(self, NodeParams)
        if not self.n.run_dir:
            raise ParameterError("parameter 'run_dir': the run's log directory is required")
        self.run_dir = Path(self.n.run_dir).resolve()
        self.run_dir.mkdir(parents=True, exist_ok=True)
        self.policy = Policy(self.p)
        self.children: dict[str, Child] = {}
        self.specs: dict[str, ChildSpec] = {}
        self.procs: dict[str, ChildProcess] = {}
        self._heartbeat_subs: dict[str, Any] = {}  # topic -> subscription
        self._shutdown: str | None = None
        self._clock: TimeMsg | None = None
        self._clock_ns = -1
        self._t_clock_advanced = -1e9
        self._t_last = time.monotonic()
        self._t_specs = self._t_diag = -1e9
        self._dirty = True
        self.pub_events = self.create_publisher(Event, "supervisor/events", qos.STATE)
        self.pub_diag = self.create_publisher(DiagnosticArray, "diagnostics", qos.STATE)
        self.create_subscription(Clock, "/clock", self._on_clock, qos.CLOCK)
        self.create_timer(TICK_S, self._tick, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(f"supervising run directory {self.run_dir}")

    # ------------------------------------------------------------------ inputs
    def _on_clock(self, msg: Clock) -> None:
        ns = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        if ns > self._clock_ns:
            self._t_clock_advanced = time.monotonic()
        self._clock_ns, self._clock = ns, msg.clock

    def _on_heartbeat(self, topic: str) -> None:
        for c in self.children.values():
            if c.heartbeat == topic and c.state in (ChildState.STARTING, ChildState.RUNNING):
                if self.policy.heartbeat(c):
                    self._event("node_ready", c.name, f"first message on {topic}")

    # ------------------------------------------------------------------ the loop
    def _tick(self) -> None:
        if self._shutdown is not None:
            return
        now = time.monotonic()
        dt, self._t_last = now - self._t_last, now
        if now - self._t_specs >= self.n.spec_poll_s:
            self._t_specs = now
            self._sync_specs(now)
            self._subscribe_heartbeats()
        for name, proc in list(self.procs.items()):
            rc = proc.poll()
            if rc is not None:
                del self.procs[name]
                self._on_death(self.children[name], now, rc)
                if self._shutdown is not None:
                    return
        world = self._clock is None or now - self._t_clock_advanced <= WORLD_RUNNING_S
        for c in self.children.values():
            if self.policy.due(c, now):
                self._start(c, now)
            lost = self.policy.elapse(c, dt if world else 0.0)
            if lost is not None and c.name in self.procs:
                self._event("heartbeat_lost", c.name, f"{lost}: killing pid {c.pid} (SIGKILL)", warn=True)
                self.procs[c.name].signal(9)
        if self._dirty or now - self._t_diag >= self.n.diagnostics_period_s:
            self._t_diag = now
            self._publish_diagnostics()
            self._write_state()
            self._dirty = False

    def _sync_specs(self, now: float) -> None:
        specs, problems = read_specs(self.run_dir)
        for text in problems:
            self.get_logger().error(text, throttle_duration_sec=30.0)
        for name, spec in specs.items():
            if name not in self.specs or spec != self.specs[name]:
                if name in self.procs:  # a changed spec: restart the child with it
                    self._stop_child(name)
                self.specs[name] = spec
                self.children[name] = Child(name, spec.respawn, spec.required, spec.heartbeat)
                self._start(self.children[name], now)
        for name in [n for n in self.specs if n not in specs]:
            self._stop_child(name)
            del self.specs[name]

    def _subscribe_heartbeats(self) -> None:
        wanted = {c.heartbeat for c in self.children.values() if c.heartbeat} - set(self._heartbeat_subs)
        if not wanted:
            return
        for topic, types in self.get_topic_names_and_types():
            name = topic.lstrip("/")
            if name in wanted and len(types) == 1:
                try:
                    cls = message_class(types[0])
                except (ImportError, AttributeError, ValueError) as exc:
                    self.get_logger().warn(f"heartbeat {topic}: type {types[0]} not importable ({exc})", once=True)
                    continue
                self._heartbeat_subs[name] = self.create_subscription(
                    cls, topic, lambda _m, t=name: self._on_heartbeat(t), HEARTBEAT_QOS, raw=True)

    def _start(self, c: Child, now: float) -> None:
        spec = self.specs[c.name]
        again = c.starts > 0
        note = f"respawn {c.starts} after {c.last_exit}" if again else "first start"
        try:
            proc = ChildProcess(c.name, spec.cmd, self.run_dir / f"{c.name}.log", Path.cwd(), note)
        except OSError as exc:
            self._on_death(c, now, 127, f"cannot start {spec.cmd[0]}: {exc}")
            return
        self.procs[c.name] = proc
        self.policy.started(c, now, proc.pid)
        write_atomic(self.run_dir / f"{c.name}.pid", f"{proc.pid}\n")
        self._event("node_respawned" if again else "node_started", c.name, f"pid {proc.pid} ({note})")

    def _on_death(self, c: Child, now: float, rc: int, why: str = "") -> None:
        pid = c.pid
        death = self.policy.died(c, now, rc)
        (self.run_dir / f"{c.name}.pid").unlink(missing_ok=True)
        kind = {ChildState.BACKOFF: "node_died", ChildState.FAILED: "node_failed",
                ChildState.EXITED: "node_exited"}.get(death.state, "node_stopped")
        self._event(kind, c.name, f"pid {pid} {why + '; ' if why else ''}{death.text}", warn=True)
        if death.shutdown:
            self._stop_graph(f"{c.name} ended ({c.last_exit}), it is required: the graph is stopped")

    def _stop_child(self, name: str) -> None:
        c, proc = self.children.get(name), self.procs.pop(name, None)
        if c is None or proc is None:
            return
        c.state = ChildState.STOPPING
        codes = stop_all([proc], self.p.stop_timeout_s)
        self.policy.died(c, time.monotonic(), codes.get(name, -9), shutting_down=True)
        (self.run_dir / f"{name}.pid").unlink(missing_ok=True)
        self._event("node_stopped", name, f"stopped ({c.last_exit})")

    def _stop_graph(self, reason: str) -> None:
        self._shutdown = reason
        self._event("graph_stopping", "", reason, warn=True)
        self.stop_children()
        rclpy.try_shutdown()

    def stop_children(self) -> None:
        for name in self.procs:
            self.children[name].state = ChildState.STOPPING
        codes = stop_all(self.procs.values(), self.p.stop_timeout_s)
        for name in list(self.procs):
            c = self.children[name]
            self.policy.died(c, time.monotonic(), codes.get(name, -9), shutting_down=True)
            (self.run_dir / f"{name}.pid").unlink(missing_ok=True)
        self.procs.clear()
        self._write_state()

    # ------------------------------------------------------------------ outputs
    def _stamp(self) -> TimeMsg:
        if self._clock is not None:
            return self._clock
        ns = time.time_ns()
        return TimeMsg(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def _event(self, kind: str, name: str, text: str, warn: bool = False) -> None:
        line = f"{name}: {text}" if name else text
        # One call site per severity: rclpy refuses a second severity at the same call site (ValueError).
        if warn:
            self.get_logger().warning(f"{kind}: {line}")
        else:
            self.get_logger().info(f"{kind}: {line}")
        ev = Event(kind=kind, fruit_id="", detail=line)
        ev.header.stamp = self._stamp()
        self.pub_events.publish(ev)
        self._dirty = True

    def _publish_diagnostics(self) -> None:
        statuses = []
        for c in self.children.values():
            level = LEVELS.get(c.state, DiagnosticStatus.ERROR)
            values = {"state": c.state.value, "pid": c.pid or "", "starts": c.starts, "respawns": c.respawns,
                      "last_exit": c.last_exit, "respawn": c.respawn, "required": c.required,
                      "heartbeat": c.heartbeat}
            statuses.append(DiagnosticStatus(
                level=level, name=f"supervisor: {c.name}", hardware_id=c.name,
                message=f"{c.state.value}" + (f" (last: {c.last_exit})" if c.last_exit else ""),
                values=[KeyValue(key=k, value=str(v)) for k, v in values.items()]))
        if statuses:
            self.pub_diag.publish(DiagnosticArray(header=Header(stamp=self._stamp()), status=statuses))

    def _write_state(self) -> None:
        doc = {"pid": os.getpid(), "updated": time.time(), "shutdown": self._shutdown,
               "children": {c.name: {"state": c.state.value, "pid": c.pid, "starts": c.starts,
                                     "respawns": c.respawns, "last_exit": c.last_exit, "respawn": c.respawn,
                                     "required": c.required, "live": c.state in LIVE_STATES,
                                     "ended": c.state in ENDED_STATES}
                            for c in self.children.values()}}
        write_atomic(self.run_dir / STATE_FILE, json.dumps(doc, sort_keys=True) + "\n")

    def destroy_node(self) -> None:
        if self.procs:
            self.get_logger().info(f"stopping {len(self.procs)} child(ren): {', '.join(self.procs)}")
            self.stop_children()
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(SupervisorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
