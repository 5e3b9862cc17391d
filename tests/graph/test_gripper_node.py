"""The gripper node as a real process: arm, beam debounce, grasp confirmation, release, bad input."""

from __future__ import annotations

import math

import pytest
from rosgraph import wait_for

TRAVEL = 0.045  # robot.yaml gripper.finger_travel


class FakeHand:
    """Publishes joint_states (fingers) and the photoelectric Range at 50 Hz from the test process."""

    def __init__(self, node) -> None:  # noqa: ANN001
        from picker_common import qos
        from picker_interfaces.msg import Event, GripperState
        from sensor_msgs.msg import JointState, Range
        from std_msgs.msg import Float64
        from std_srvs.srv import SetBool, Trigger

        self.node = node
        self.finger = 0.0  # m per finger
        self.range = math.inf
        self.range_fields = {"min_range": 0.01, "max_range": 0.01, "radiation_type": Range.INFRARED}
        self.states: list[GripperState] = []
        self.commands: list[float] = []
        self.events: list[str] = []
        self._js = node.create_publisher(JointState, "joint_states", qos.STATE)
        self._rng = node.create_publisher(Range, "gripper/photoelectric", qos.SENSOR)
        node.create_subscription(GripperState, "gripper/state", self.states.append, qos.STATE)
        node.create_subscription(Float64, "gripper/command", lambda m: self.commands.append(m.data),
                                 qos.COMMAND)
        node.create_subscription(Event, "gripper/events", lambda m: self.events.append(m.kind), qos.STATE)
        self.arm_client = node.create_client(SetBool, "gripper/arm")
        self.release_client = node.create_client(Trigger, "gripper/release")
        self._JointState, self._Range = JointState, Range
        node.create_timer(0.02, self._tick)

    def _tick(self) -> None:
        js = self._JointState(name=["lift_joint", "finger_left_joint", "finger_right_joint"],
                              position=[0.4, self.finger, self.finger])
        js.header.stamp = self.node.get_clock().now().to_msg()
        self._js.publish(js)
        r = self._Range(range=float(self.range), **self.range_fields)
        r.header.stamp = js.header.stamp
        self._rng.publish(r)

    def state(self) -> int | None:
        return self.states[-1].state if self.states else None

    def call(self, client, request):  # noqa: ANN001, ANN201
        wait_for(client.service_is_ready, 20.0, self.node, f"service {client.srv_name}")
        fut = client.call_async(request)
        wait_for(fut.done, 10.0, self.node, f"response of {client.srv_name}")
        return fut.result()


@pytest.mark.timeout(120)
def test_gripper_node_grasp_cycle_and_bad_input(node, launch) -> None:
    from picker_interfaces.msg import GripperState as GS
    from std_srvs.srv import SetBool, Trigger

    hand = FakeHand(node)
    proc = launch("picker_control", "gripper")
    wait_for(lambda: hand.state() == GS.OPEN and hand.states[-1].finger_closure == 0.0, 30.0, node,
             "gripper/state OPEN with a finger reading")
    wait_for(lambda: bool(hand.commands), 10.0, node, "periodic gripper/command")
    assert hand.commands[-1] == 0.0

    res = hand.call(hand.release_client, Trigger.Request())
    assert not res.success and "not holding" in res.message
    res = hand.call(hand.arm_client, SetBool.Request(data=True))
    assert res.success, res.message
    wait_for(lambda: hand.state() == GS.ARMED, 10.0, node, "ARMED")

    # Bad readings are dropped: NaN range, wrong radiation, non-REP-117 limits. The gripper stays ARMED.
    hand.range = math.nan
    n = len(hand.states)
    wait_for(lambda: len(hand.states) >= n + 2, 10.0, node, "periodic states while NaN ranges arrive")
    hand.range = -math.inf
    hand.range_fields["radiation_type"] = 0  # ULTRASOUND
    n = len(hand.states)
    wait_for(lambda: len(hand.states) >= n + 2, 10.0, node, "periodic states while bad radiation arrives")
    assert hand.state() == GS.ARMED and 1.0 not in hand.commands

    # A valid blocked beam closes the fingers; they stop on a 7 cm fruit (closure ~0.33).
    hand.range_fields["radiation_type"] = 1
    wait_for(lambda: hand.commands and hand.commands[-1] == 1.0, 10.0, node, "close command")
    hand.finger = 0.015
    wait_for(lambda: hand.state() == GS.HOLDING, 10.0, node, "HOLDING")
    assert hand.states[-1].finger_closure == pytest.approx(0.015 / TRAVEL, abs=1e-3)

    res = hand.call(hand.arm_client, SetBool.Request(data=True))
    assert not res.success and "release it first" in res.message and hand.state() == GS.HOLDING
    res = hand.call(hand.release_client, Trigger.Request())
    assert res.success, res.message
    wait_for(lambda: hand.commands[-1] == 0.0, 10.0, node, "open command")
    hand.finger = 0.0
    hand.range = math.inf
    wait_for(lambda: hand.state() == GS.OPEN, 10.0, node, "OPEN after release")
    wait_for(lambda: {"armed", "closing", "grasped", "releasing", "released"} <= set(hand.events), 10.0, node,
             "events")

    # Closing on nothing: the fingers run to the end -> FAULT and reopen.
    res = hand.call(hand.arm_client, SetBool.Request(data=True))
    assert res.success
    hand.range = -math.inf
    wait_for(lambda: hand.commands[-1] == 1.0, 10.0, node, "close command (nothing there)")
    hand.finger = TRAVEL
    wait_for(lambda: hand.state() == GS.FAULT, 10.0, node, "FAULT")
    assert hand.states[-1].detail.startswith("closed on nothing")
    wait_for(lambda: hand.commands[-1] == 0.0, 10.0, node, "reopen command")
    wait_for(lambda: "grasp_failed" in hand.events, 10.0, node, "grasp_failed event")
    assert proc.alive(), proc.output()
