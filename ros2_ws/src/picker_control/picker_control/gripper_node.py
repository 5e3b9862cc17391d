"""Node `gripper`: photoelectric trigger and grasp confirmation (thin adapter over picker_core.gripper_fsm).

Subscribes: gripper/photoelectric (sensor_msgs/Range, REP 117 fixed distance: min_range == max_range ==
            the trigger distance, range -inf = detection, +inf = clear, radiation INFRARED; anything else
            is dropped with a throttled warning), joint_states (finger_left_joint, finger_right_joint:
            prismatic, 0 = open, robot.yaml gripper.finger_travel = fully closed).
Publishes:  gripper/command (std_msgs/Float64, 0 open .. 1 closed; on change and at `state_rate_hz`),
            gripper/state (picker_interfaces/GripperState; on every change and at `state_rate_hz`),
            gripper/events (picker_interfaces/Event: armed, closing, grasped, grasp_failed, released, ...).
Services:   gripper/arm (std_srvs/SetBool), gripper/release (std_srvs/Trigger).
Everything comes from the node's own sensors; no simulator truth is used.
Start-up: nothing is commanded before the first finger reading (at most `resume_wait_s`): a node started
again while the fingers hold a fruit resumes HOLDING (GripperFsm.resume) instead of opening them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from picker_common import qos
from picker_common.diagnostics import Diagnostics
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from picker_core.gripper_fsm import (
    BeamReadingError,
    ClockJumpError,
    GripperFsm,
    GripperFsmConfig,
    GripperFsmError,
    GripperGeometry,
    RequestResult,
    Transition,
    beam_from_range,
    finger_closure,
)
from picker_core.robot_config import RobotConfigError, load_robot_config
from picker_interfaces.msg import Event, GripperState
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState, Range
from std_msgs.msg import Float64
from std_srvs.srv import SetBool, Trigger

FINGER_JOINTS = ("finger_left_joint", "finger_right_joint")
# Photoelectric readings: best effort matches any publisher; a few readings of slack.
BEAM_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)


@dataclass(frozen=True)
class GripperParams:
    """The node's own parameters (the thresholds are GripperFsmConfig's, the geometry GripperGeometry's)."""

    robot_config_dir: str = field(default="", metadata=param(
        "directory of robot.yaml (empty: the installed config, picker_core.resources)"))
    state_rate_hz: float = field(default=2.0, metadata=param(
        "periodic gripper/state and gripper/command rate (Hz)", range=(0.1, 50.0)))
    tick_rate_hz: float = field(default=50.0, metadata=param(
        "timeout evaluation rate (Hz)", range=(1.0, 500.0)))
    warn_throttle_s: float = field(default=2.0, metadata=param(
        "minimum interval between repeated bad-input warnings (s)", range=(0.1, 60.0)))
    resume_wait_s: float = field(default=3.0, metadata=param(
        "at start-up, wait this long (s, wall) for the fingers' position before commanding them open",
        range=(0.0, 60.0)))


def _robot_gripper_geometry(config_dir: str) -> tuple[float, float]:
    """(finger_travel, beam_trigger_distance) from robot.yaml, through the one loader."""
    try:
        cfg = load_robot_config(config_dir or None)
    except RobotConfigError as exc:
        raise ParameterError(f"parameter 'robot_config_dir': cannot read robot.yaml: {exc}") from exc
    return cfg.gripper.finger_travel, cfg.gripper.beam_trigger_distance


class GripperNode(Node):
    def __init__(self) -> None:
        super().__init__("gripper")
        try:
            fsm_cfg = declare_params(self, GripperFsmConfig, on_change=self._on_thresholds)
        except GripperFsmError as exc:
            raise ParameterError(f"gripper thresholds: {exc}") from exc
        geometry = declare_params(self, GripperGeometry)
        self.p = declare_params(self, GripperParams)
        self.geometry = geometry.resolved(lambda: _robot_gripper_geometry(self.p.robot_config_dir))
        self.finger_travel_m = self.geometry.finger_travel_m
        self.trigger_distance_m = self.geometry.beam_trigger_distance_m
        self.fsm = GripperFsm(fsm_cfg, self._now())
        self._last_command: float | None = None
        self._last_beam: bool | None = None
        self._resumed = False  # the fingers' state is known (or the wait is over): commands may go out
        self._t_started = time.monotonic()

        self.pub_command = self.create_publisher(Float64, "gripper/command", qos.COMMAND)
        self.pub_state = self.create_publisher(GripperState, "gripper/state", qos.STATE)
        self.pub_events = self.create_publisher(Event, "gripper/events", qos.STATE)
        self.create_subscription(Range, "gripper/photoelectric", self._on_range, BEAM_QOS)
        self.create_subscription(JointState, "joint_states", self._on_joints, qos.STATE)
        self.create_service(SetBool, "gripper/arm", self._on_arm)
        self.create_service(Trigger, "gripper/release", self._on_release)
        self.create_timer(1.0 / self.p.tick_rate_hz, Diagnostics(self).loop(
            "fsm", self._on_tick, self.p.tick_rate_hz, state=lambda: {"state": self.fsm.state.name}))
        self.create_timer(1.0 / self.p.state_rate_hz, self._on_periodic)
        self.get_logger().info(
            f"gripper ready: finger travel {self.finger_travel_m:.3f} m, "
            f"trigger {self.trigger_distance_m:.3f} m, debounce {fsm_cfg.debounce_count}"
        )

    # ------------------------------------------------------------------ helpers
    def _on_thresholds(self, cfg: GripperFsmConfig) -> None:
        """A run-time threshold change (validated by picker_common.params): the FSM's next step uses it."""
        self.fsm.config = cfg

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _guarded(self, call, *args):  # noqa: ANN001, ANN202 - (fsm method, args) -> its result
        """Run an FSM call; a clock jump backwards (sim reset) resets the FSM instead of crashing."""
        try:
            return call(self._now(), *args)
        except ClockJumpError as exc:
            self.get_logger().warn(f"clock jumped back ({exc}): gripper reset to OPEN")
            self._handle(self.fsm.reset(self._now(), "clock jumped backwards"))
            return call(self._now(), *args)

    def _handle(self, transitions: tuple[Transition, ...]) -> None:
        for tr in transitions:
            text = f"{tr.source.name} -> {tr.target.name} ({tr.kind}): {tr.reason}"
            # rclpy ties one severity to one call site: two separate calls.
            if tr.target.name == "FAULT":
                self.get_logger().warn(text)
            else:
                self.get_logger().info(text)
            ev = Event(kind=tr.kind, fruit_id="", detail=f"{tr.source.name}->{tr.target.name}: {tr.reason}")
            ev.header.stamp = self.get_clock().now().to_msg()
            self.pub_events.publish(ev)
        if transitions:
            self._publish_command()
            self._publish_state()

    def _publish_command(self, force: bool = False) -> None:
        if not self._resumed:
            return
        cmd = self.fsm.command_closure
        if force or cmd != self._last_command:
            self.pub_command.publish(Float64(data=cmd))
            self._last_command = cmd

    def _publish_state(self) -> None:
        if not self._resumed:
            return  # a state before the fingers are known could tell arm_servo the gripper is empty
        msg = GripperState()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.state = int(self.fsm.state)
        msg.beam_blocked = bool(self.fsm.beam_blocked)
        msg.fruit_id = ""
        msg.detail = self.fsm.detail
        closure = self.fsm.closure
        msg.finger_closure = math.nan if closure is None else float(closure)
        self.pub_state.publish(msg)

    # ------------------------------------------------------------------ callbacks
    def _on_range(self, msg: Range) -> None:
        try:
            blocked = beam_from_range(msg.range, msg.min_range, msg.max_range, msg.radiation_type,
                                      expected_distance_m=self.trigger_distance_m, infrared=Range.INFRARED)
        except BeamReadingError as exc:
            self.get_logger().warn(f"gripper/photoelectric reading dropped: {exc}",
                                   throttle_duration_sec=self.p.warn_throttle_s)
            return
        self._handle(self._guarded(self.fsm.on_beam, blocked))
        if blocked != self._last_beam:
            self._last_beam = blocked
            self._publish_state()

    def _on_joints(self, msg: JointState) -> None:
        idx = {n: i for i, n in enumerate(msg.name)}
        if not all(j in idx for j in FINGER_JOINTS):
            return  # a joint_states message of other joints only
        if len(msg.position) < len(msg.name):
            self.get_logger().warn("joint_states without positions dropped",
                                   throttle_duration_sec=self.p.warn_throttle_s)
            return
        left, right = (float(msg.position[idx[j]]) for j in FINGER_JOINTS)
        try:
            closure = finger_closure(left, right, self.finger_travel_m)
        except GripperFsmError as exc:
            self.get_logger().warn(f"joint_states fingers dropped: {exc}",
                                   throttle_duration_sec=self.p.warn_throttle_s)
            return
        if not self._resumed:
            self._resumed = True
            self._handle(self._guarded(self.fsm.resume, closure))
            self.get_logger().info(f"start-up: fingers at closure {closure:.2f}: {self.fsm.state.name}")
            self._publish_command(force=True)
            self._publish_state()
            return
        self._handle(self._guarded(self.fsm.on_fingers, closure))

    def _on_tick(self) -> None:
        self._handle(self._guarded(self.fsm.tick))

    def _on_periodic(self) -> None:
        if not self._resumed and time.monotonic() - self._t_started >= self.p.resume_wait_s:
            self._resumed = True
            self.get_logger().warn(f"start-up: no finger position within {self.p.resume_wait_s:.1f} s: OPEN")
        if not self._resumed:
            return
        self._publish_command(force=True)
        self._publish_state()

    def _respond(self, res: RequestResult, response):  # noqa: ANN001, ANN202
        response.success = res.accepted
        response.message = res.message
        if not res.accepted:
            self.get_logger().info(f"request refused: {res.message}")
        self._handle(res.transitions)
        return response

    def _on_arm(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        if not self._resumed:
            return self._respond(RequestResult(False, "starting up: finger position not known yet"), response)
        return self._respond(self._guarded(self.fsm.request_arm, bool(request.data)), response)

    def _on_release(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self._resumed:
            return self._respond(RequestResult(False, "starting up: finger position not known yet"), response)
        return self._respond(self._guarded(self.fsm.request_release), response)


def main(args: list[str] | None = None) -> None:
    raise SystemExit(run_node(GripperNode, args))


if __name__ == "__main__":
    main()
