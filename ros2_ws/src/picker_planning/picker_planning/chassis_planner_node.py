"""Node `chassis_planner`: cruise, survey, plan stops (Shi's rule), drive, send Pick goals (thin adapter).

All decisions live in picker_core.planning.harvest.HarvestManager; this node declares the planner's
parameters (defined once, on the core dataclasses), loads the robot once (robot_model.PlannerRobot),
converts messages (picker_planning.messages) and publishes what the manager commands.

Subscribes: odom (the odom frame taken as the map frame), joint_states (lift_joint), arm/servo_state (arm at
            rest or stowing), global/stereo/fruits and/or global/fixed/fruits (FruitArray), per `global_source`.
Publishes:  cmd_vel (TwistStamped, only while running), arm_controller/joint_trajectory (lift and waist
            between picks), planner/path (Path, latched), planner/stop_point (PoseStamped, latched),
            planner/status (PlannerStatus), planner/tracks (FruitTrackArray, latched, on change).
Services:   planner/start, planner/stop (Trigger). Action client: arm/pick. Optional: stereo/capture,
            fixed_camera/capture (Trigger, per survey view). `state_file`: the harvest is saved there and a
            restarted planner resumes it (picker_planning.state_file). `fleet_ns`: aisles come from the
            fleet_coordinator (picker_planning.fleet_client), AisleProgress on FLEET/progress.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from picker_common import qos
from picker_common.diagnostics import Diagnostics
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params
from picker_core.planning.chassis import DriveLimits
from picker_core.planning.cruise import CruiseParams, Pose2D
from picker_core.planning.errors import PlanningError
from picker_core.planning.fruit_map import FusionConfig
from picker_core.planning.harvest import Command, HarvestManager, HarvestParams, Phase, PickRequest
from picker_core.planning.robot_model import ArmModel, PlannerRobot, drive_config, harvest_config
from picker_core.stamp_order import StampOrder
from picker_interfaces.msg import FruitArray, FruitTrackArray, PlannerStatus, ServoState
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from picker_planning import messages as m
from picker_planning.fleet_client import FleetClient, FleetParams
from picker_planning.node_params import NodeParams
from picker_planning.pick_client import PickClient, new_goal_id
from picker_planning.state_file import StateFile

ACTIVE = (Phase.DRIVE, Phase.SURVEY, Phase.PICK)
SOURCE_TOPICS = {"stereo": "global/stereo/fruits", "fixed": "global/fixed/fruits"}
CAPTURE_SERVICES = {"stereo": "stereo/capture", "fixed": "fixed_camera/capture"}


class ChassisPlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("chassis_planner")
        try:
            cruise = declare_params(self, CruiseParams)
            harvest = declare_params(self, HarvestParams, on_change=self._on_harvest_params)
            fusion = declare_params(self, FusionConfig, on_change=lambda f: self.manager.retune(fusion=f))
            limits = declare_params(self, DriveLimits)
            self.p = p = declare_params(self, NodeParams, on_change=self._on_params)
            fleet = declare_params(self, FleetParams)
            self.robot = robot = PlannerRobot.load(p.robot_config_dir)
            cfg = harvest_config(harvest, robot)
            self.manager = HarvestManager([] if fleet.fleet_ns else cruise.legs(), cfg, fusion,
                                          drive_config(limits, cfg.stop_tolerance_m, robot.chassis),
                                          **ArmModel(robot.arm).hooks(), open_ended=bool(fleet.fleet_ns))
            self.fleet = FleetClient(self, self.manager, fleet) if fleet.fleet_ns else None
        except PlanningError as exc:
            raise ParameterError(f"planner configuration: {exc}") from exc
        self.joint_speeds = robot.arm.max_speed
        self._last_phase = self.manager.phase
        self._repositions_logged = 0
        self._last_stop: Pose2D | None = None
        self._last_lift_sent: tuple[float, float | None] | None = None
        self._lift_now: float | None = None
        self._waist_now: float | None = None
        self._xy: tuple[float, float] | None = None
        self._tracks_revision = -1
        self._order = StampOrder()  # odom, joint_states and servo_state out of order are dropped

        self.pub_cmd = self.create_publisher(TwistStamped, "cmd_vel", qos.COMMAND)
        self.pub_traj = self.create_publisher(JointTrajectory, "arm_controller/joint_trajectory", qos.COMMAND)
        self.pub_path = self.create_publisher(PathMsg, "planner/path", qos.LATCHED)
        self.pub_stop = self.create_publisher(PoseStamped, "planner/stop_point", qos.LATCHED)
        self.pub_status = self.create_publisher(PlannerStatus, "planner/status", qos.STATE)
        self.pub_tracks = self.create_publisher(FruitTrackArray, "planner/tracks", qos.LATCHED)
        self.create_subscription(Odometry, "odom", self._on_odom, qos.STATE)
        self.create_subscription(JointState, "joint_states", self._on_joints, qos.STATE)
        self.create_subscription(ServoState, "arm/servo_state", self._on_servo_state, qos.STATE)
        for src in cfg.sources:
            self.create_subscription(FruitArray, SOURCE_TOPICS[src], self._fruit_callback(src), qos.STATE)
        self.picks = PickClient(self, self._deliver, lambda fid: self.manager.goal_accepted(self._now(), fid))
        self.state = StateFile(p.state_file)  # read once the clock runs (ROS time is 0 before /clock)
        # Optional: a camera that renders on request (the simulator) gets a capture call per survey view; a
        # streaming camera has no such service and the survey simply waits for its next frame.
        self.capture_clients = {src: self.create_client(Trigger, CAPTURE_SERVICES[src]) for src in cfg.sources}
        self.create_service(Trigger, "planner/start", self._on_start)
        self.create_service(Trigger, "planner/stop", self._on_stop)
        step = Diagnostics(self).loop("control", self._on_control, p.control_rate_hz, state=self._diag_state)
        self.create_timer(1.0 / p.control_rate_hz, step)
        self._status_timer = self.create_timer(1.0 / p.status_rate_hz, self._publish_status)
        self._publish_path()
        if p.autostart:
            self.manager.start(self._now())
        work = f"fleet robot {self.fleet.robot} of {fleet.fleet_ns}" if self.fleet else \
            f"{len(cruise.aisle_centres_y)} aisle(s)"
        self.get_logger().info(
            f"chassis_planner ready: {work}, source {harvest.global_source}, "
            f"order {harvest.pick_order}, surveys at lift {list(harvest.survey_lifts)}"
        )

    def _on_params(self, p: NodeParams) -> None:
        """A run-time parameter change (status_rate_hz is the dynamic one): the status timer follows it."""
        self.p = p
        self._status_timer.timer_period_ns = int(1e9 / p.status_rate_hz)

    def _on_harvest_params(self, harvest: HarvestParams) -> None:
        """Time limits and ranges changed at run time (validated by picker_common.params): swapped in."""
        self.manager.retune(config=harvest_config(harvest, self.robot))

    def _diag_state(self) -> dict[str, object]:
        st = self.manager.status()
        return {k: st[k] for k in ("phase", "picked", "failed", "attempts", "pending_ripe", "arm_wait_timeouts")}

    # ------------------------------------------------------------------ inputs
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self):  # noqa: ANN202 - builtin_interfaces/Time
        return self.get_clock().now().to_msg()

    def _in_order(self, stream: str, msg) -> bool:  # noqa: ANN001 - any stamped message
        if self._order.accept(stream, m.stamp_s(msg.header.stamp), self._now()):
            return True
        self.get_logger().warn(f"{stream} stamped before the previous one dropped", throttle_duration_sec=5.0)
        return False

    def _on_odom(self, msg: Odometry) -> None:
        if msg.header.frame_id not in ("odom", self.p.map_frame) or msg.child_frame_id not in ("", self.p.base_frame):
            self.get_logger().warn(f"odom {msg.header.frame_id!r} -> {msg.child_frame_id!r} dropped (expected odom "
                                   f"-> {self.p.base_frame})", throttle_duration_sec=5.0)
            return
        if not self._in_order("odom", msg):
            return
        pp = msg.pose.pose
        self._xy = (pp.position.x, pp.position.y)
        try:
            self.manager.on_odom(self._now(), Pose2D(pp.position.x, pp.position.y, m.yaw_of(pp.orientation)),
                                 stamp_s=m.stamp_s(msg.header.stamp))
        except PlanningError as exc:
            self.get_logger().warn(f"odom dropped: {exc}", throttle_duration_sec=2.0)

    def _on_joints(self, msg: JointState) -> None:
        if len(msg.position) != len(msg.name) or not self._in_order("joint_states", msg):
            return
        if "waist_joint" in msg.name:
            self._waist_now = float(msg.position[msg.name.index("waist_joint")])
        if "lift_joint" in msg.name:
            self._lift_now = float(msg.position[msg.name.index("lift_joint")])
            self.manager.on_lift(self._now(), self._lift_now, self._waist_now)

    def _on_servo_state(self, msg: ServoState) -> None:
        if not self._in_order("arm/servo_state", msg):
            return
        try:
            self.manager.on_arm_phase(self._now(), str(msg.phase), str(msg.fruit_id))
        except PlanningError as exc:
            self.get_logger().warn(f"arm/servo_state dropped: {exc}", throttle_duration_sec=5.0)

    def _fruit_callback(self, source: str) -> Callable[[FruitArray], None]:
        return lambda msg: self._on_fruits(source, msg)

    def _on_fruits(self, source: str, msg: FruitArray) -> None:
        frame = msg.header.frame_id
        if frame == self.p.base_frame:
            in_map = False
        elif frame in (self.p.map_frame, "odom"):
            in_map = True
        else:
            self.get_logger().warn(f"{SOURCE_TOPICS[source]} in frame {frame!r} dropped "
                                   f"(expected {self.p.base_frame} or {self.p.map_frame})",
                                   throttle_duration_sec=5.0)
            return
        try:
            self.manager.on_fruits(self._now(), source, m.stamp_s(msg.header.stamp), in_map, *m.fruit_fields(msg))
        except PlanningError as exc:
            self.get_logger().warn(f"{SOURCE_TOPICS[source]} dropped: {exc}", throttle_duration_sec=5.0)

    def _on_start(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        if not self.picks.server_is_ready():
            response.success, response.message = False, "arm/pick action server not available"
            return response
        response.success, response.message = self.manager.start(self._now())
        self._publish_path()
        return response

    def _on_stop(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = self.manager.stop(self._now())
        return response

    def _deliver(self, fruit_id: str, code: str, message: str, goal_id: str) -> None:
        try:
            self.manager.on_pick_result(self._now(), fruit_id, code, message, goal_id)
        except PlanningError as exc:  # e.g. a late result of a goal the planner no longer waits for
            self.get_logger().warn(f"Pick result ignored: {exc}")
        self.state.save(self.manager, force=True)

    # ------------------------------------------------------------------ control step
    def _on_control(self) -> None:
        if not self.state.read and self._now() > 0.0:
            goal = self.state.resume(self.manager, self._now(), self.get_logger())
            if goal is not None:
                self.picks.resume(*goal)
            self._publish_path()
        self.picks.poll()
        if self.fleet is not None:
            self.fleet.step(*(self._xy or (None, None)))
            if self.fleet.legs_changed:
                self.fleet.legs_changed = False
                self._publish_path()
        cmd = self.manager.step(self._now())
        if cmd.phase in ACTIVE or self._last_phase in ACTIVE:
            self.pub_cmd.publish(m.twist(cmd.v, cmd.w, self.p.base_frame, self._stamp()))  # and one zero at the end
        if cmd.lift_target is not None:
            self._send_lift(cmd.lift_target, cmd.waist_target)
        else:
            self._last_lift_sent = None
        if cmd.cancel_pick:
            self.picks.cancel()
        if cmd.pick is not None:
            self._send_goal(cmd.pick)
        self._capture(cmd)
        if cmd.stop_point != self._last_stop and cmd.stop_point is not None:
            self.pub_stop.publish(m.pose_stamped(cmd.stop_point, self.p.map_frame, self._stamp()))
        self._last_stop = cmd.stop_point
        if self.manager.repositions != self._repositions_logged:  # a drive -> drive decision: log it too
            self._repositions_logged = self.manager.repositions
            self.get_logger().info(self.manager.message)
        if cmd.phase != self._last_phase:
            self.get_logger().info(f"{self._last_phase.value} -> {cmd.phase.value}: {self.manager.message}")
            self._last_phase = cmd.phase
            self._publish_status()
            self.state.save(self.manager, force=True)

    def _capture(self, cmd: Command) -> None:
        for src in cmd.capture:
            client = self.capture_clients.get(src)
            if client is not None and client.service_is_ready():
                client.call_async(Trigger.Request())
            elif self.manager.captures_on_demand:
                # A streaming camera: its frame of a view may come after the lift moved on, so every survey
                # waits for its arrays.
                self.manager.captures_on_demand = False
                self.get_logger().info(f"no {CAPTURE_SERVICES[src]} service: surveys wait for their arrays")

    def _send_lift(self, target: float, waist: float | None = None) -> None:
        """Lift (m) alone, or lift and waist (rad) of the folded arm (a pre-move); the other joints hold."""
        sent = (round(target, 4), None if waist is None else round(waist, 4))  # 0.1 mm / 0.1 mrad
        if sent == self._last_lift_sent:
            return
        self._last_lift_sent = sent
        self.pub_traj.publish(m.lift_trajectory(target, waist, self._lift_now, self._waist_now, self.joint_speeds,
                                                self._stamp()))

    def _send_goal(self, req: PickRequest) -> None:
        goal_id = new_goal_id()
        self.manager.goal_sent(req.fruit_id, goal_id)
        self.state.save(self.manager, force=True)  # before it is out: a restart asks the arm about this goal
        if not self.picks.send(req.fruit_id, m.pick_goal(req, self.p.base_frame, self._stamp()), goal_id):
            self.get_logger().warn("arm/pick not available: retrying", throttle_duration_sec=5.0)
            return
        lift = "?" if req.lift_hint is None else f"{req.lift_hint:.2f}"
        self.get_logger().info(f"Pick {req.fruit_id} (attempt {req.attempt}) at base "
                               f"{np.round(req.position_base, 3).tolist()}, lift hint {lift} m")

    # ------------------------------------------------------------------ outputs
    def _publish_path(self) -> None:
        self.pub_path.publish(m.path_msg(self.manager.legs, self.p.map_frame, self._stamp()))

    def _publish_status(self) -> None:
        self.state.save(self.manager)
        stamp = self._stamp()
        self.pub_status.publish(m.status_msg(self.manager.status(), self.p.map_frame, stamp))
        if self.fleet is not None:
            self.fleet.publish_progress(*(self._xy or (None, None)))
        fmap = self.manager.fruit_map
        if fmap.revision != self._tracks_revision:
            self._tracks_revision = fmap.revision
            self.pub_tracks.publish(m.tracks_msg(fmap.snapshot(), fmap.revision, self.p.map_frame, stamp))


def main(args: list[str] | None = None) -> None:
    raise SystemExit(run_node(ChassisPlannerNode, args))


if __name__ == "__main__":
    main()
