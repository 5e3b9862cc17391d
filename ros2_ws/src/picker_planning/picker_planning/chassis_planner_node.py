"""Node `chassis_planner`: cruise, survey, plan stops (Shi's rule), drive, send Pick goals (thin adapter).

All decisions live in picker_core.planning.harvest.HarvestManager; this node declares the planner's
parameters (defined once, on the core dataclasses), loads the robot once (robot_model.PlannerRobot),
converts messages (picker_planning.messages) and publishes what the manager commands.

Subscribes: odom (nav_msgs/Odometry; the odom frame is taken as the map frame), joint_states (lift_joint),
            arm/servo_state (its phase: the arm at rest or stowing, see wait_for_arm_idle),
            global/stereo/fruits and/or global/fixed/fruits (FruitArray in base_link, or in map/odom),
            chosen by `global_source` (stereo | fixed | both).
Publishes:  cmd_vel (geometry_msgs/TwistStamped, only while running), arm_controller/joint_trajectory (lift
            during surveys; lift and waist of the folded arm at rest while driving to planned picks), planner/path
            (nav_msgs/Path, latched), planner/stop_point (PoseStamped, latched), planner/status
            (std_msgs/String with one JSON object, see HarvestManager.status()),
            planner/tracks (std_msgs/String, latched: a JSON object {stamp, revision, tracks: [...]} with
            every fruit track and why it is not sent, see FruitMap.snapshot(); published when it changes,
            at most at status_rate_hz).
Services:   planner/start, planner/stop (std_srvs/Trigger). Action client: arm/pick (picker_interfaces/Pick).
Optional clients: stereo/capture, fixed_camera/capture (Trigger; called per survey view when available).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from picker_common import qos
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from picker_core.planning.chassis import DriveLimits
from picker_core.planning.cruise import CruiseParams, Pose2D
from picker_core.planning.errors import PlanningError
from picker_core.planning.fruit_map import FusionConfig
from picker_core.planning.harvest import Command, HarvestManager, HarvestParams, Phase, PickRequest
from picker_core.planning.robot_model import ArmModel, PlannerRobot, drive_config, harvest_config
from picker_interfaces.msg import FruitArray, ServoState
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from std_srvs.srv import Trigger
from trajectory_msgs.msg import JointTrajectory

from picker_planning import messages as m
from picker_planning.pick_client import PickClient

ACTIVE = (Phase.DRIVE, Phase.SURVEY, Phase.PICK)
SOURCE_TOPICS = {"stereo": "global/stereo/fruits", "fixed": "global/fixed/fruits"}
CAPTURE_SERVICES = {"stereo": "stereo/capture", "fixed": "fixed_camera/capture"}


@dataclass(frozen=True)
class NodeParams:
    """The node's own parameters; the planner's are HarvestParams, FusionConfig, DriveLimits, CruiseParams."""

    control_rate_hz: float = field(default=20.0, metadata=param("control step rate (Hz)", range=(1.0, 200.0)))
    status_rate_hz: float = field(default=2.0, metadata=param("planner/status rate (Hz)", range=(0.1, 50.0)))
    map_frame: str = field(default="map", metadata=param("frame of the path and stop point"))
    base_frame: str = field(default="base_link", metadata=param("robot frame of fruit arrays and goals"))
    autostart: bool = field(default=False, metadata=param("start harvesting without planner/start"))
    robot_config_dir: str = field(default="", metadata=param(
        "directory of robot.yaml (empty: the installed config, picker_core.resources)"))


class ChassisPlannerNode(Node):
    def __init__(self) -> None:
        super().__init__("chassis_planner")
        try:
            cruise = declare_params(self, CruiseParams)
            harvest = declare_params(self, HarvestParams)
            fusion = declare_params(self, FusionConfig)
            limits = declare_params(self, DriveLimits)
            self.p = p = declare_params(self, NodeParams)
            robot = PlannerRobot.load(p.robot_config_dir)
            cfg = harvest_config(harvest, robot)
            self.manager = HarvestManager(cruise.legs(), cfg, fusion,
                                          drive_config(limits, cfg.stop_tolerance_m, robot.chassis),
                                          **ArmModel(robot.arm).hooks())
        except PlanningError as exc:
            raise ParameterError(f"planner configuration: {exc}") from exc
        self.joint_speeds = robot.arm.max_speed
        self._last_phase = self.manager.phase
        self._repositions_logged = 0
        self._last_stop: Pose2D | None = None
        self._last_lift_sent: tuple[float, float | None] | None = None
        self._lift_now: float | None = None
        self._waist_now: float | None = None
        self._tracks_revision = -1

        self.pub_cmd = self.create_publisher(TwistStamped, "cmd_vel", qos.COMMAND)
        self.pub_traj = self.create_publisher(JointTrajectory, "arm_controller/joint_trajectory", qos.COMMAND)
        self.pub_path = self.create_publisher(PathMsg, "planner/path", qos.LATCHED)
        self.pub_stop = self.create_publisher(PoseStamped, "planner/stop_point", qos.LATCHED)
        self.pub_status = self.create_publisher(String, "planner/status", qos.STATE)
        self.pub_tracks = self.create_publisher(String, "planner/tracks", qos.LATCHED)
        self.create_subscription(Odometry, "odom", self._on_odom, qos.STATE)
        self.create_subscription(JointState, "joint_states", self._on_joints, qos.STATE)
        self.create_subscription(ServoState, "arm/servo_state", self._on_servo_state, qos.STATE)
        for src in cfg.sources:
            self.create_subscription(FruitArray, SOURCE_TOPICS[src], self._fruit_callback(src), qos.STATE)
        self.picks = PickClient(self, self._deliver)
        # Optional: a camera that renders on request (the simulator) gets a capture call per survey view; a
        # streaming camera has no such service and the survey simply waits for its next frame.
        self.capture_clients = {src: self.create_client(Trigger, CAPTURE_SERVICES[src]) for src in cfg.sources}
        self.create_service(Trigger, "planner/start", self._on_start)
        self.create_service(Trigger, "planner/stop", self._on_stop)
        self.create_timer(1.0 / p.control_rate_hz, self._on_control)
        self.create_timer(1.0 / p.status_rate_hz, self._publish_status)
        self._publish_path()
        if p.autostart:
            self.manager.start(self._now())
        self.get_logger().info(
            f"chassis_planner ready: {len(cruise.aisle_centres_y)} aisle(s), source {harvest.global_source}, "
            f"order {harvest.pick_order}, surveys at lift {list(harvest.survey_lifts)}"
        )

    # ------------------------------------------------------------------ inputs
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _stamp(self):  # noqa: ANN202 - builtin_interfaces/Time
        return self.get_clock().now().to_msg()

    def _on_odom(self, msg: Odometry) -> None:
        pp = msg.pose.pose
        try:
            self.manager.on_odom(self._now(), Pose2D(pp.position.x, pp.position.y, m.yaw_of(pp.orientation)),
                                 stamp_s=m.stamp_s(msg.header.stamp))
        except PlanningError as exc:
            self.get_logger().warn(f"odom dropped: {exc}", throttle_duration_sec=2.0)

    def _on_joints(self, msg: JointState) -> None:
        if len(msg.position) != len(msg.name):
            return
        if "waist_joint" in msg.name:
            self._waist_now = float(msg.position[msg.name.index("waist_joint")])
        if "lift_joint" in msg.name:
            self._lift_now = float(msg.position[msg.name.index("lift_joint")])
            self.manager.on_lift(self._now(), self._lift_now, self._waist_now)

    def _on_servo_state(self, msg: ServoState) -> None:
        self.manager.on_arm_phase(self._now(), str(msg.phase))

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

    def _deliver(self, fruit_id: str, code: str, message: str) -> None:
        try:
            self.manager.on_pick_result(self._now(), fruit_id, code, message)
        except PlanningError as exc:  # e.g. a late result of a goal the planner no longer waits for
            self.get_logger().warn(f"Pick result ignored: {exc}")

    # ------------------------------------------------------------------ control step
    def _on_control(self) -> None:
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
        if not self.picks.send(req.fruit_id, m.pick_goal(req, self.p.base_frame, self._stamp())):
            self.get_logger().warn("arm/pick not available: retrying", throttle_duration_sec=5.0)
            return
        lift = "?" if req.lift_hint is None else f"{req.lift_hint:.2f}"
        self.get_logger().info(f"Pick {req.fruit_id} (attempt {req.attempt}) at base "
                               f"{np.round(req.position_base, 3).tolist()}, lift hint {lift} m")

    # ------------------------------------------------------------------ outputs
    def _publish_path(self) -> None:
        self.pub_path.publish(m.path_msg(self.manager.legs, self.p.map_frame, self._stamp()))

    def _publish_status(self) -> None:
        st = self.manager.status()
        st["stamp"] = self._now()
        self.pub_status.publish(String(data=json.dumps(st, sort_keys=True)))
        fmap = self.manager.fruit_map
        if fmap.revision != self._tracks_revision:
            self._tracks_revision = fmap.revision
            doc = {"stamp": st["stamp"], "revision": fmap.revision, "frame": self.p.map_frame,
                   "tracks": fmap.snapshot()}
            self.pub_tracks.publish(String(data=json.dumps(doc, sort_keys=True)))


def main(args: list[str] | None = None) -> None:
    raise SystemExit(run_node(ChassisPlannerNode, args))


if __name__ == "__main__":
    main()
