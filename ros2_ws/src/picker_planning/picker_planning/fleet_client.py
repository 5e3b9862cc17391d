"""The chassis_planner's link to the fleet_coordinator (used when `fleet_ns` is set): ClaimAisle requests
when picker_core.planning.fleet_member.FleetMember says one is due, AisleProgress at the status rate, and
revoked leases from the latched lease list. The decisions are FleetMember's; this carries the messages."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from picker_common import qos
from picker_common.params import ParameterError, param
from picker_core.planning.fleet_member import FleetMember
from picker_core.planning.harvest import HarvestManager
from picker_interfaces.msg import AisleLeases, AisleProgress
from picker_interfaces.srv import ClaimAisle
from rclpy.node import Node


@dataclass(frozen=True)
class FleetParams:
    """The planner as one robot of a fleet (chassis_planner parameters)."""

    fleet_ns: str = field(default="", metadata=param(
        "namespace of the fleet_coordinator's service and topics, e.g. /fleet ('' = no fleet: the static "
        "aisle list of aisle_centres_y)"))
    robot_name: str = field(default="", metadata=param(
        "this robot's name in the fleet ('' = the node's namespace without its slash)"))
    fleet_retry_s: float = field(default=2.0, metadata=param(
        "ask again this long after WAIT or a lost answer (s)", range=(0.1, 600.0)))
    fleet_call_timeout_s: float = field(default=10.0, metadata=param(
        "a claim without an answer this long is given up and asked again (s)", range=(0.5, 600.0)))
    fleet_give_up_s: float = field(default=900.0, metadata=param(
        "waiting this long for work without any answer ends the harvest (s)", range=(1.0, 86400.0)))


class FleetClient:
    def __init__(self, node: Node, manager: HarvestManager, p: FleetParams) -> None:
        self.node = node
        self.robot = p.robot_name or node.get_namespace().strip("/").replace("/", "_")
        if not self.robot:
            raise ParameterError("robot_name: empty, and the node has no namespace to take the name from")
        self.member = FleetMember(manager, retry_s=p.fleet_retry_s, call_timeout_s=p.fleet_call_timeout_s,
                                  give_up_s=p.fleet_give_up_s)
        ns = p.fleet_ns.rstrip("/")
        self.client = node.create_client(ClaimAisle, f"{ns}/claim_aisle")
        self.pub = node.create_publisher(AisleProgress, f"{ns}/progress", qos.STATE)
        node.create_subscription(AisleLeases, f"{ns}/leases", self._on_leases, qos.LATCHED)
        self.legs_changed = False  # new or dropped legs since the node last looked (it republishes the path)

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def step(self, x: float | None, y: float | None) -> None:
        """Each control step: ask for work when due (and the robot knows where it is)."""
        t = self._now()
        if x is None or y is None or not self.member.due(t) or not self.client.service_is_ready():
            return
        req = ClaimAisle.Request(robot=self.robot, finished_lease=self.member.asked(t), x=float(x), y=float(y))
        req.stamp = self.node.get_clock().now().to_msg()
        self.client.call_async(req).add_done_callback(self._on_answer)

    def _on_answer(self, future) -> None:  # noqa: ANN001 - rclpy Future
        res = future.result()
        if res is None:
            return  # the call failed: the member asks again after its call timeout
        route = [(p.x, p.y) for p in res.route]
        try:
            self.member.on_answer(self._now(), res.status, res.lease, route, (res.start.x, res.start.y),
                                  (res.end.x, res.end.y), res.aisle, (res.lateral_min, res.lateral_max), res.message)
        except ValueError as exc:  # a malformed grant (PlanningError): ask again later
            self.node.get_logger().warn(f"fleet answer dropped: {exc}", throttle_duration_sec=5.0)
            return
        self.legs_changed = True
        self.node.get_logger().info(f"fleet: {res.message} (lease {res.lease or '-'}, status {res.status})")

    def _on_leases(self, msg: AisleLeases) -> None:
        for le in msg.leases:
            if le.state == "revoked" and self.member.on_revoked(self._now(), le.lease):
                self.legs_changed = True
                self.node.get_logger().warn(f"fleet: lease {le.lease} revoked, its legs dropped")

    def publish_progress(self, x: float | None, y: float | None) -> None:
        pr = self.member.progress()
        msg = AisleProgress(robot=self.robot, lease="", aisle=-1, phase=self.member.mgr.phase.value,
                            work_s=math.nan, x=math.nan if x is None else float(x),
                            y=math.nan if y is None else float(y))
        if pr is not None:
            leg = self.member.mgr.current_leg
            msg.lease, msg.work_s, msg.picked, msg.attempts = pr.lease, pr.work_s, pr.picked, pr.attempts
            msg.aisle = -1 if leg is None or leg.aisle is None else int(leg.aisle)
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)
