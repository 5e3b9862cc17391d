"""sim_bridge: the PyBullet world (picker_world.World) as a ROS 2 node; a thin adapter over SimBridgeCore.

Publishes /clock (it is the clock source: run it WITHOUT use_sim_time), joint_states, odom, /tf,
/tf_static, stereo/{left,right}/{image_raw,camera_info}, fixed_camera/..., hand_camera/... (images are
rendered only while a node other than a `passive_subscribers` one (the recorder) subscribes, at
per-camera sim-time rates; the hand camera also only while enabled through hand_camera/enable),
gripper/photoelectric (sensor_msgs/Range, REP 117 fixed-distance: range -inf = beam blocked, +inf =
clear), sim/fruits and sim/events (ground truth, for evaluation only) and /diagnostics (achieved
real-time factor).
Subscribes cmd_vel (TwistStamped in base_link, watchdog cmd_vel_timeout_s), arm_controller/commands (5 joint
velocities, watchdog arm_command_timeout_s), arm_controller/joint_trajectory (an empty trajectory cancels;
stamped commands more than command_max_age_s from now are refused), gripper/command (0 open .. 1 closed).
Services sim/reset (Trigger; sim time restarts at 0), sim/pause (SetBool), hand_camera/enable (SetBool),
stereo/capture and fixed_camera/capture (Trigger: one frame now). Bad input (NaN/inf, wrong size, unknown
joints, non-increasing times) is rejected with a throttled warning and a `command_rejected` event;
out-of-range values are clamped with a warning. What the actuators execute is audited every physics step
(picker_world.safety_audit): an `unsafe_command` event, counted in the diagnostics.
Parameters: picker_world.bridge_params.SimBridgeParams (config/sim_bridge.yaml). A fleet robot's simulator
prefixes its frames (`frame_prefix`, all but map) and shares taken fruit with the others (`world_sync_topic`,
picker_sim.world_sync).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from picker_common import qos
from picker_common.images import camera_info_from, numpy_to_image
from picker_common.node_main import run_node
from picker_common.params import declare_params
from picker_common.tf import TfPublisher, stamped
from picker_interfaces.msg import Event, Fruit, FruitArray
from picker_world.bridge_core import CAMERA_GROUPS, CAPTURE_KEYS, Notice, SimBridgeCore, stamp_parts, yaw_quaternion
from picker_world.bridge_params import SimBridgeParams
from picker_world.errors import WorldCommandError
from picker_world.world import OPTICAL_FRAMES
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState, Range
from std_msgs.msg import Float64, Float64MultiArray, Header
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

from picker_sim.world_sync import WorldSync

SUBSCRIBER_CACHE_S = 0.5  # wall seconds an image topic's count of rendering subscribers is reused


def _stamp(t_s: float) -> TimeMsg:
    sec, nanosec = stamp_parts(t_s)
    return TimeMsg(sec=sec, nanosec=nanosec)


class SimBridge(Node):
    def __init__(self) -> None:
        super().__init__("sim_bridge")
        self.cfg = c = declare_params(self, SimBridgeParams)
        self.core = SimBridgeCore(c)  # ParameterError names a bad scenario or override
        self.world = w = self.core.world
        self.get_logger().info(
            f"scenario {c.scenario!r} seed {c.seed}: {len(w.fruits())} fruit, renderer {w.renderer_name}, "
            f"{c.physics_rate_hz:.0f} Hz physics, rtf {c.rtf}"
        )
        self._active_cache: dict[str, tuple[float, int]] = {}
        self.clock_pub = self.create_publisher(Clock, "/clock", qos.CLOCK)
        self.joint_pub = self.create_publisher(JointState, "joint_states", qos.STATE)
        self.odom_pub = self.create_publisher(Odometry, "odom", qos.STATE)
        self.beam_pub = self.create_publisher(Range, "gripper/photoelectric", qos.STATE)
        self.fruits_pub = self.create_publisher(FruitArray, "sim/fruits", qos.STATE)
        self.events_pub = self.create_publisher(Event, "sim/events", qos.STATE)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", qos.STATE)
        self.tf = TfPublisher(self)
        self.cam_pubs: dict[str, list[tuple[str, Any, Any]]] = {
            key: [
                (
                    name,
                    self.create_publisher(Image, f"{ns}/image_raw", qos.SENSOR),
                    self.create_publisher(CameraInfo, f"{ns}/camera_info", qos.CAMERA_INFO),
                )
                for name, ns in members
            ]
            for key, members in CAMERA_GROUPS
        }
        self.create_subscription(TwistStamped, "cmd_vel", self.on_cmd_vel, qos.COMMAND)
        self.create_subscription(Float64MultiArray, "arm_controller/commands", self.on_arm_velocity, qos.COMMAND)
        self.create_subscription(JointTrajectory, "arm_controller/joint_trajectory", self.on_trajectory, qos.COMMAND)
        self.create_subscription(Float64, "gripper/command", self.on_gripper, qos.COMMAND)
        self.sync = None if not c.world_sync_topic else WorldSync(
            self, w, c.world_sync_topic, c.world_sync_name or self.get_namespace().strip("/") or "sim_bridge",
            self.publish_event)
        self.create_service(Trigger, "sim/reset", self.on_reset)
        self.create_service(SetBool, "sim/pause", self.on_pause)
        self.create_service(SetBool, "hand_camera/enable", self.on_hand_camera_enable)
        for key in CAPTURE_KEYS:
            self.create_service(Trigger, f"{key}/capture", lambda req, res, k=key: self.on_capture(k, req, res))
        self.publish_static_tf()
        self.timer = self.create_timer(0.001 if c.rtf == 0.0 else 1.0 / c.clock_rate_hz, self.tick)

    def frame(self, name: str) -> str:
        """A frame's name as this simulator publishes it (frame_prefix on all but map)."""
        return name if name == "map" or not self.cfg.frame_prefix else self.cfg.frame_prefix + name

    # ---- commands and services ---------------------------------------------------------------------

    def report(self, notices: list[Notice]) -> None:
        for n in notices:
            if n.warning is not None:
                self.get_logger().warning(n.warning)
            if n.event is not None:
                self.publish_event(*n.event)

    def on_cmd_vel(self, msg: TwistStamped) -> None:
        t = msg.twist
        twist = [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z]
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.report(self.core.cmd_vel(twist, time.monotonic(), msg.header.frame_id, stamp))

    def on_arm_velocity(self, msg: Float64MultiArray) -> None:
        self.report(self.core.arm_velocity(msg.data, time.monotonic()))

    def on_trajectory(self, msg: JointTrajectory) -> None:
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
        positions = [list(p.positions) for p in msg.points]
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        self.report(self.core.trajectory(list(msg.joint_names), times, positions, time.monotonic(), stamp))

    def on_gripper(self, msg: Float64) -> None:
        self.report(self.core.gripper(msg.data, time.monotonic()))

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = True, self.core.reset(time.monotonic())
        self.publish_event("reset", "", response.message)
        return response

    def on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = True, self.core.pause(bool(request.data), time.monotonic())
        return response

    def on_capture(self, key: str, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = True, self.core.capture(key)
        return response

    def on_hand_camera_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success, response.message = True, self.core.enable_hand_camera(bool(request.data))
        return response

    # ---- the loop ----------------------------------------------------------------------------------

    def tick(self) -> None:
        core, w = self.core, self.world
        wall = time.monotonic()
        self.report(core.advance(wall, lambda t_s: self.clock_pub.publish(Clock(clock=_stamp(t_s)))))
        stamp = _stamp(w.time_s)
        if core.paused:
            self.clock_pub.publish(Clock(clock=stamp))  # time stands still, but late joiners get it
        plan = core.tick_plan(w.time_s, wall)
        if plan.joint_states:
            self.publish_joint_states(stamp)
        if plan.tf:
            self.publish_tf_and_odom(stamp)
        if plan.beam:
            self.publish_beam(stamp)
        if plan.fruits:
            self.publish_fruits(stamp)
        for ev in w.events():
            self.publish_event(ev.kind, ev.fruit_id, ev.detail, ev.time_s)
            if self.sync is not None:
                self.sync.announce(ev.kind, ev.fruit_id, _stamp(ev.time_s))
        for key, action in plan.cameras.items():
            if action == "frame":
                self.publish_cameras(key, self.cam_pubs[key], stamp)
            else:
                self.publish_camera_infos(self.cam_pubs[key], stamp)
        if plan.diagnostics:
            self.publish_diagnostics(stamp)

    # ---- publishing --------------------------------------------------------------------------------

    def publish_event(self, kind: str, fruit_id: str, detail: str, t_s: float | None = None) -> None:
        msg = Event(kind=kind, fruit_id=fruit_id, detail=detail)
        msg.header.stamp = _stamp(self.world.time_s if t_s is None else t_s)
        msg.header.frame_id = "map"
        self.events_pub.publish(msg)

    def publish_joint_states(self, stamp: TimeMsg) -> None:
        msg = JointState()
        msg.header.stamp = stamp
        msg.name, msg.position, msg.velocity = self.core.joint_state()
        self.joint_pub.publish(msg)

    def publish_tf_and_odom(self, stamp: TimeMsg) -> None:
        w = self.world
        f = self.frame
        edges = [stamped(f(p), f(c), t, stamp) for p, c, t in w.frame_tree_transforms(static=False)]
        if self.cfg.publish_map_odom:
            edges.append(stamped("map", f("odom"), np.eye(4), stamp))
        self.tf.send(edges)
        x, y, yaw = w.odometry()  # the wheel odometry (the true pose unless the wheels slip)
        v, wz = w.odometry_twist()
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = f("odom")
        odom.child_frame_id = f("base_link")
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        o = odom.pose.pose.orientation
        o.x, o.y, o.z, o.w = yaw_quaternion(yaw)
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = v, wz
        # Small nominal covariances (x, y, yaw and vx, wz).
        odom.pose.covariance[0] = odom.pose.covariance[7] = odom.pose.covariance[35] = 1e-6
        odom.twist.covariance[0] = odom.twist.covariance[35] = 1e-6
        self.odom_pub.publish(odom)

    def publish_static_tf(self) -> None:
        now = _stamp(self.world.time_s)
        f = self.frame
        self.tf.send_static([stamped(f(p), f(c), t, now) for p, c, t in self.world.frame_tree_transforms(static=True)])

    def publish_beam(self, stamp: TimeMsg) -> None:
        d, rng = self.core.beam_range()
        msg = Range(radiation_type=Range.INFRARED, field_of_view=0.05, min_range=d, max_range=d)
        msg.header.stamp = stamp
        msg.header.frame_id = self.frame("tool_link")  # the beam runs along tool_link +x (the approach axis)
        msg.range = rng
        self.beam_pub.publish(msg)

    def publish_fruits(self, stamp: TimeMsg) -> None:
        msg = FruitArray()
        msg.header.stamp = stamp
        msg.header.frame_id = "map"
        for f in self.world.fruits():
            fr = Fruit(id=f.id, diameter=float(f.diameter_m), ripeness=float(f.ripeness), stage=int(f.stage),
                       confidence=1.0, source="truth", state=int(f.state))
            fr.position.x, fr.position.y, fr.position.z = f.position
            msg.fruits.append(fr)
        self.fruits_pub.publish(msg)

    def _active_subscribers(self, pub: Any) -> int:
        """Subscribers of an image topic that make it render (cached SUBSCRIBER_CACHE_S: a graph query)."""
        now = time.monotonic()
        hit = self._active_cache.get(pub.topic_name)
        if hit is not None and now - hit[0] < SUBSCRIBER_CACHE_S:
            return hit[1]
        if pub.get_subscription_count() == 0:
            n = 0
        elif not self.cfg.passive_subscribers:
            n = pub.get_subscription_count()
        else:
            passive = set(self.cfg.passive_subscribers)
            n = sum(1 for e in self.get_subscriptions_info_by_topic(pub.topic_name) if e.node_name not in passive)
        self._active_cache[pub.topic_name] = (now, n)
        return n

    def publish_cameras(self, key: str, members: list[tuple[str, Any, Any]], stamp: TimeMsg) -> None:
        wanted = any(self._active_subscribers(img) > 0 for _, img, _ in members)
        if key == "hand_camera" and self.core.hand_camera_idle():
            wanted = False  # camera_info keeps flowing
        for name, img_pub, info_pub in members:
            if not wanted and info_pub.get_subscription_count() == 0:
                continue
            frame = self.frame(OPTICAL_FRAMES[name])
            if wanted:
                img_pub.publish(numpy_to_image(self.core.render(key, name), "rgb8", stamp, frame))
            info_pub.publish(camera_info_from(self.world.camera(name), frame, stamp))

    def publish_camera_infos(self, members: list[tuple[str, Any, Any]], stamp: TimeMsg) -> None:
        for name, _img_pub, info_pub in members:
            if info_pub.get_subscription_count() > 0:
                info_pub.publish(camera_info_from(self.world.camera(name), self.frame(OPTICAL_FRAMES[name]), stamp))

    def publish_diagnostics(self, stamp: TimeMsg) -> None:
        d = self.core.diagnostics()
        status = DiagnosticStatus(
            level=DiagnosticStatus.WARN if d.warn else DiagnosticStatus.OK,
            name=f"{self.get_name()}: simulation",
            hardware_id=self.get_name(),  # as every node's (picker_common.diagnostics)
            message=d.message,
            values=[KeyValue(key=k, value=str(v)) for k, v in d.values.items()],
        )
        self.diag_pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=[status]))

    def destroy_node(self) -> None:
        try:
            self.world.close()
        except (AttributeError, WorldCommandError):
            pass
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    return run_node(SimBridge, args)


if __name__ == "__main__":
    raise SystemExit(main())
