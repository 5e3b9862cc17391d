"""One world across a fleet's simulators (sim_bridge `world_sync_topic`): each robot has a simulator of its
own, all built from the same seeded scenario; a fruit that leaves a plant in one (`fruit_detached`) is
announced on the shared topic and taken out of the others, as it is gone from the real greenhouse.

Simulation only, and ground truth: nothing of the robot's software reads it (a real fleet shares the world
itself). A message names its simulator in `detail`; a simulator ignores its own. A fruit another simulator
took while this one holds it in the gripper or has taken it too (two robots on one fruit) is left alone and
reported as `fruit_conflict` (the fleet report counts it); otherwise it is removed and reported as
`fruit_taken_elsewhere` on sim/events, so this robot's bag says where its copy went
(picker_world.world_sync.take_elsewhere decides).
"""

from __future__ import annotations

from collections.abc import Callable

from picker_common import qos
from picker_interfaces.msg import Event
from picker_world.world import World
from picker_world.world_sync import CONFLICT, REMOVED, take_elsewhere
from rclpy.node import Node

TAKEN = "fruit_detached"  # the world event that makes a fruit leave its plant


class WorldSync:
    def __init__(self, node: Node, world: World, topic: str, name: str,
                 report: Callable[[str, str, str], None]) -> None:
        self.node = node
        self.world = world
        self.name = name
        self.report = report  # (kind, fruit_id, detail) onto sim/events
        self.pub = node.create_publisher(Event, topic, qos.STATE)
        node.create_subscription(Event, topic, self._on_taken, qos.STATE)

    def announce(self, kind: str, fruit_id: str, stamp) -> None:  # noqa: ANN001 - builtin_interfaces/Time
        """A world event of this simulator: announce the fruit that left its plant."""
        if kind != TAKEN or not fruit_id:
            return
        msg = Event(kind=TAKEN, fruit_id=fruit_id, detail=self.name)
        msg.header.stamp = stamp
        msg.header.frame_id = "map"
        self.pub.publish(msg)

    def _on_taken(self, msg: Event) -> None:
        if msg.detail == self.name or msg.kind != TAKEN:
            return
        outcome = take_elsewhere(self.world, msg.fruit_id)
        if outcome == REMOVED:
            self.report("fruit_taken_elsewhere", msg.fruit_id, msg.detail)
        elif outcome == CONFLICT:
            self.node.get_logger().warning(f"{msg.fruit_id} taken by {msg.detail} while this robot has it")
            self.report("fruit_conflict", msg.fruit_id, msg.detail)
