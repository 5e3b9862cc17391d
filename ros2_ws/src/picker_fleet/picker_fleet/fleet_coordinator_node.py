"""Node `fleet_coordinator`: hands out aisles to the fleet's robots and watches them (thin adapter).

All decisions live in picker_core.planning.fleet.FleetCoordinator over the greenhouse layout
(picker_core.planning.fleet_layout); this node declares their parameters, converts messages and publishes.
Service:    FLEET/claim_aisle (picker_interfaces/ClaimAisle), one request per hand-out.
Subscribes: FLEET/progress (AisleProgress, every robot's planner at its status rate: the sign of life).
Publishes:  FLEET/leases (AisleLeases, latched, on every change: a robot whose lease shows `revoked`
            drops it), FLEET/events (FleetEvent: hand-outs, completions, deaths, hand-overs; transient local, so
            a late recorder gets the whole log).
FLEET is `fleet_ns` (/fleet). Clock: its own (liveness in its seconds; each robot's simulator keeps its own
clock, docs/FLEET.md); robot times pass through to the stuck check and the events.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field

from geometry_msgs.msg import Point
from picker_common import qos
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from picker_core.planning.errors import PlanningError
from picker_core.planning.fleet import CoordinatorConfig, FleetCoordinator, Grant, GrantStatus
from picker_core.planning.fleet_layout import FleetLayout, FleetLayoutParams
from picker_interfaces.msg import AisleLease, AisleLeases, AisleProgress, FleetEvent
from picker_interfaces.srv import ClaimAisle
from rclpy.node import Node
from rclpy.time import Time


@dataclass(frozen=True)
class NodeParams:
    fleet_ns: str = field(default="/fleet", metadata=param("namespace of the fleet's service and topics"))
    check_rate_hz: float = field(default=2.0, metadata=param("liveness and progress checks (Hz)",
                                                             range=(0.1, 50.0)))


class FleetCoordinatorNode(Node):
    def __init__(self) -> None:
        super().__init__("fleet_coordinator")
        try:
            lay = declare_params(self, FleetLayoutParams)
            cfg = declare_params(self, CoordinatorConfig)
            self.p = p = declare_params(self, NodeParams)
            self.core = FleetCoordinator(FleetLayout(lay), cfg)
        except PlanningError as exc:
            raise ParameterError(f"fleet configuration: {exc}") from exc
        ns = p.fleet_ns.rstrip("/")
        self.pub_leases = self.create_publisher(AisleLeases, f"{ns}/leases", qos.LATCHED)
        self.pub_events = self.create_publisher(FleetEvent, f"{ns}/events", qos.EVENT_LOG)
        self.create_subscription(AisleProgress, f"{ns}/progress", self._on_progress, qos.STATE)
        self.create_service(ClaimAisle, f"{ns}/claim_aisle", self._on_claim)
        self.create_timer(1.0 / p.check_rate_hz, self._on_check)
        self._leases_sent = False
        self._publish()
        self.get_logger().info(f"fleet_coordinator ready: {len(lay.aisle_centres_y)} aisle(s) between x "
                               f"{list(lay.aisle_x_range)}, {ns}/claim_aisle, liveness {cfg.liveness_timeout_s} s")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_claim(self, req: ClaimAisle.Request, res: ClaimAisle.Response) -> ClaimAisle.Response:
        robot_t = Time.from_msg(req.stamp).nanoseconds * 1e-9
        try:
            g = self.core.claim(self._now(), req.robot, req.x, req.y, req.finished_lease, robot_t or math.nan)
        except PlanningError as exc:
            self.get_logger().warn(f"claim dropped: {exc}", throttle_duration_sec=2.0)
            g = Grant(GrantStatus.WAIT, message=f"bad request: {exc}")
        _fill(res, g)
        self._publish()
        return res

    def _on_progress(self, msg: AisleProgress) -> None:
        robot_t = Time.from_msg(msg.header.stamp).nanoseconds * 1e-9
        if not msg.robot:
            self.get_logger().warn("progress without a robot name dropped", throttle_duration_sec=5.0)
            return
        self.core.progress(self._now(), msg.robot, msg.lease, msg.work_s, msg.picked, msg.attempts, msg.phase,
                           robot_t or math.nan)

    def _on_check(self) -> None:
        self.core.check(self._now())
        self._publish()

    def _publish(self) -> None:
        events = self.core.drain_events()
        for e in events:
            msg = FleetEvent(kind=e.kind, robot=e.robot, lease=e.lease, aisle=e.aisle,
                             detail=json.dumps(e.detail, sort_keys=True))
            msg.header.stamp = Time(nanoseconds=int(e.t * 1e9)).to_msg()
            self.pub_events.publish(msg)
            self.get_logger().info(f"{e.kind} {e.robot} {e.lease} aisle {e.aisle} {msg.detail}")
        if events or not self._leases_sent:  # every lease change comes with an event
            self._leases_sent = True
            out = AisleLeases(leases=[AisleLease(
                lease=le.id, robot=le.robot, aisle=le.aisle, x_from=le.work.segment.x_from,
                x_to=le.work.segment.x_to, direction=le.work.direction, handover=le.handover, state=le.state)
                for le in self.core.leases.values()])
            out.header.stamp = self.get_clock().now().to_msg()
            self.pub_leases.publish(out)


def _fill(res: ClaimAisle.Response, g: Grant) -> None:
    res.status, res.message = int(g.status), g.message
    res.aisle = -1
    if g.lease is None:
        return
    w = g.lease.work
    res.lease, res.aisle = g.lease.id, g.lease.aisle
    res.route = [Point(x=float(x), y=float(y)) for x, y in w.route]
    res.start = Point(x=float(w.start[0]), y=float(w.start[1]))
    res.end = Point(x=float(w.end[0]), y=float(w.end[1]))
    res.lateral_min, res.lateral_max = float(w.band[0]), float(w.band[1])


def main(args: list[str] | None = None) -> int:
    return run_node(FleetCoordinatorNode, args)


if __name__ == "__main__":
    raise SystemExit(main())
