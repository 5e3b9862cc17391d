"""sim_bridge: the PyBullet world (picker_world.World) as a ROS 2 node; a thin adapter.

Publishes /clock (it is the clock source: run it WITHOUT use_sim_time), joint_states, odom, /tf,
/tf_static, stereo/{left,right}/{image_raw,camera_info}, fixed_camera/..., hand_camera/... (images are
rendered only while a node other than a `passive_subscribers` one (the recorder) subscribes, at
per-camera sim-time rates; the hand camera also only while enabled through hand_camera/enable),
gripper/photoelectric (sensor_msgs/Range, REP 117 fixed-distance: range -inf = beam blocked, +inf =
clear), sim/fruits and sim/events (ground truth, for evaluation only) and diagnostics (achieved
real-time factor).
Subscribes cmd_vel (TwistStamped, watchdog cmd_vel_timeout_s), arm_controller/commands (5 joint velocities,
watchdog arm_command_timeout_s), arm_controller/joint_trajectory (an empty trajectory cancels),
gripper/command (0 open .. 1 closed). Services sim/reset (Trigger; sim time restarts at 0), sim/pause
(SetBool), hand_camera/enable (SetBool), stereo/capture and fixed_camera/capture (Trigger: one frame
now). Bad input (NaN/inf, wrong size, unknown joints, non-increasing times) is rejected with a throttled
warning and a `command_rejected` event; out-of-range values are clamped with a warning.
"""

from __future__ import annotations

import math
import statistics
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import yaml
from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped
from nav_msgs.msg import Odometry
from picker_common import qos
from picker_common.images import camera_info_from, numpy_to_image
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from picker_common.tf import TfPublisher, stamped
from picker_core.robot_config import FINGER_JOINT_NAMES, JOINT_NAMES, RobotConfigError
from picker_core.transforms import matrix_to_quaternion
from picker_interfaces.msg import Event, Fruit, FruitArray
from picker_world.bridge import (
    CommandRejected,
    Pacer,
    RateGate,
    Throttle,
    TrajectoryPlan,
    Watchdog,
    clamp_report,
    finite_vector,
)
from picker_world.bridge import plan_trajectory as make_plan
from picker_world.errors import WorldCommandError
from picker_world.world import OPTICAL_FRAMES, World
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image, JointState, Range
from std_msgs.msg import Float64, Float64MultiArray, Header
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory

# (camera key, topic namespace, world camera names) - the stereo pair is rendered together.
CAMERA_GROUPS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("stereo", (("stereo_left", "stereo/left"), ("stereo_right", "stereo/right"))),
    ("fixed_camera", (("fixed_camera", "fixed_camera"),)),
    ("hand_camera", (("hand_camera", "hand_camera"),)),
)
# Catch-up per timer callback, bounded to about one odom period (25 ms of sim: 6 steps at 240 Hz): after a
# slow tick (a render, a busy CPU) the debt is worked off over several ticks, with commands read and odom
# sent in between, instead of moving the robot for up to max_lag_s (0.25 s) on a stale cmd_vel in one go.
MAX_CATCH_UP_PER_TICK_S = 0.025


@dataclass(frozen=True)
class SimBridgeParams:
    scenario: str = field(
        default="greenhouse_tomato", metadata=param("scenario name (config/scenarios/NAME.yaml)")
    )
    seed: int = field(default=0, metadata=param("scenario seed", range=(0, 2**31 - 1)))
    scenario_overrides: str = field(
        default="",
        metadata=param(
            "YAML mapping (as a string) merged into the scenario file, e.g. "
            "-p scenario_overrides:=\"'{params: {aisles: 2}}'\""
        ),
    )
    config_dir: str = field(
        default="", metadata=param("directory with robot.yaml and scenarios/ ('' = default)")
    )
    renderer: str = field(default="auto", metadata=param("renderer", choices=("auto", "egl", "tiny")))
    physics_rate_hz: float = field(
        default=240.0, metadata=param("fixed physics rate (Hz)", range=(60.0, 2000.0))
    )
    rtf: float = field(
        default=1.0, metadata=param("real-time factor to pace to; 0 free-runs", range=(0.0, 20.0))
    )
    clock_rate_hz: float = field(
        default=100.0, metadata=param("/clock rate (Hz of sim time)", range=(100.0, 1000.0))
    )
    joint_state_rate_hz: float = field(
        default=100.0, metadata=param("joint_states rate (Hz)", range=(1.0, 500.0))
    )
    tf_rate_hz: float = field(default=50.0, metadata=param("/tf and odom rate (Hz)", range=(1.0, 500.0)))
    photoelectric_rate_hz: float = field(
        default=100.0, metadata=param("photoelectric rate (Hz)", range=(1.0, 500.0))
    )
    fruits_rate_hz: float = field(
        default=2.0, metadata=param("sim/fruits truth rate (Hz)", range=(0.0, 50.0))
    )
    diagnostics_rate_hz: float = field(
        default=1.0, metadata=param("diagnostics rate (Hz, wall)", range=(0.1, 10.0))
    )
    stereo_rate_hz: float = field(
        default=1.0, metadata=param("stereo pair rate (Hz, sim)", range=(0.0, 30.0))
    )
    fixed_camera_rate_hz: float = field(
        default=2.0, metadata=param("fixed camera rate (Hz, sim)", range=(0.0, 30.0))
    )
    hand_camera_rate_hz: float = field(
        default=10.0, metadata=param("hand camera rate (Hz, sim)", range=(0.0, 60.0))
    )
    cmd_vel_timeout_s: float = field(
        default=0.5, metadata=param("chassis watchdog (s, sim)", range=(0.05, 10.0))
    )
    arm_command_timeout_s: float = field(
        default=0.2, metadata=param("arm velocity watchdog (s, sim)", range=(0.02, 10.0))
    )
    global_cameras_on_demand: bool = field(
        default=False,
        metadata=param(
            "stereo and fixed camera render only on a capture request (stereo/capture, fixed_camera/capture: "
            "Trigger; one frame at the next tick), not at their periodic rates; false: periodic, and a request "
            "adds a frame at once"
        ),
    )
    hand_camera_on_demand: bool = field(
        default=True,
        metadata=param(
            "render the hand camera only while enabled through hand_camera/enable (SetBool; arm_servo "
            "enables it for a pick) and subscribed; false: whenever subscribed"
        ),
    )
    passive_subscribers: tuple[str, ...] = field(
        default=("recorder",),
        metadata=param(
            "node names whose image subscriptions alone do not make a camera render (a recording keeps "
            "the frames the graph asked for; empty = every subscriber counts)"
        ),
    )
    publish_map_odom: bool = field(default=True, metadata=param("publish map -> odom (identity) on /tf"))
    start_paused: bool = field(default=False, metadata=param("start with the physics paused"))


def _stamp(t_s: float) -> TimeMsg:
    sec = int(math.floor(t_s))
    return TimeMsg(sec=sec, nanosec=int(round((t_s - sec) * 1e9)) % 1_000_000_000)


class SimBridge(Node):
    def __init__(self) -> None:
        super().__init__("sim_bridge")
        self.cfg = declare_params(self, SimBridgeParams)
        c = self.cfg
        try:
            overrides = yaml.safe_load(c.scenario_overrides) if c.scenario_overrides.strip() else None
        except yaml.YAMLError as exc:
            raise ParameterError(f"parameter 'scenario_overrides': invalid YAML: {exc}") from exc
        if overrides is not None and not isinstance(overrides, dict):
            raise ParameterError("parameter 'scenario_overrides': must be a YAML mapping")
        try:
            self.world = World(
                c.scenario,
                c.seed,
                config_dir=c.config_dir or None,
                renderer=c.renderer,
                time_step=1.0 / c.physics_rate_hz,
                overrides=overrides,
            )
        except RobotConfigError as exc:  # WorldConfigError (scenario) derives from it
            raise ParameterError(f"parameter 'scenario' ({c.scenario}): {exc}") from exc
        w = self.world
        self.get_logger().info(
            f"scenario {c.scenario!r} seed {c.seed}: {len(w.fruits())} fruit, renderer {w.renderer_name}, "
            f"{c.physics_rate_hz:.0f} Hz physics, rtf {c.rtf}"
        )
        self.paused = c.start_paused
        self.pacer = Pacer(
            c.rtf, w.time_step, free_run_chunk=max(1, int(math.ceil(c.physics_rate_hz / c.clock_rate_hz)))
        )
        self.max_steps_per_tick = max(1, round(MAX_CATCH_UP_PER_TICK_S / w.time_step))
        self.cmd_vel_dog = Watchdog(c.cmd_vel_timeout_s)
        self.arm_dog = Watchdog(c.arm_command_timeout_s)
        self.throttle = Throttle(2.0)
        self.plan: TrajectoryPlan | None = None
        self.gates = {
            "joint_states": RateGate(c.joint_state_rate_hz),
            "tf": RateGate(c.tf_rate_hz),
            "photoelectric": RateGate(c.photoelectric_rate_hz),
            "fruits": RateGate(c.fruits_rate_hz),
            "stereo": RateGate(c.stereo_rate_hz),
            "fixed_camera": RateGate(c.fixed_camera_rate_hz),
            "hand_camera": RateGate(c.hand_camera_rate_hz),
        }
        self.diag_gate = RateGate(c.diagnostics_rate_hz)
        self.clock_gate = RateGate(c.clock_rate_hz)
        self.render_ms: dict[str, deque[float]] = {cam: deque(maxlen=30) for cam, _ in CAMERA_GROUPS}
        self._active_cache: dict[str, tuple[float, int]] = {}
        self.hand_camera_enabled = False
        self.steps_window: deque[tuple[float, int]] = deque(maxlen=400)

        self.clock_pub = self.create_publisher(Clock, "/clock", qos.CLOCK)
        self.joint_pub = self.create_publisher(JointState, "joint_states", qos.STATE)
        self.odom_pub = self.create_publisher(Odometry, "odom", qos.STATE)
        self.beam_pub = self.create_publisher(Range, "gripper/photoelectric", qos.STATE)
        self.fruits_pub = self.create_publisher(FruitArray, "sim/fruits", qos.STATE)
        self.events_pub = self.create_publisher(Event, "sim/events", qos.STATE)
        self.diag_pub = self.create_publisher(DiagnosticArray, "diagnostics", qos.STATE)
        self.tf = TfPublisher(self)
        self.cam_pubs: dict[str, list[tuple[str, Any, Any]]] = {}
        for key, members in CAMERA_GROUPS:
            self.cam_pubs[key] = [
                (
                    name,
                    self.create_publisher(Image, f"{ns}/image_raw", qos.SENSOR),
                    self.create_publisher(CameraInfo, f"{ns}/camera_info", qos.CAMERA_INFO),
                )
                for name, ns in members
            ]

        self.create_subscription(TwistStamped, "cmd_vel", self.on_cmd_vel, qos.COMMAND)
        self.create_subscription(
            Float64MultiArray, "arm_controller/commands", self.on_arm_velocity, qos.COMMAND
        )
        self.create_subscription(
            JointTrajectory, "arm_controller/joint_trajectory", self.on_trajectory, qos.COMMAND
        )
        self.create_subscription(Float64, "gripper/command", self.on_gripper, qos.COMMAND)
        self.create_service(Trigger, "sim/reset", self.on_reset)
        self.create_service(SetBool, "sim/pause", self.on_pause)
        self.create_service(SetBool, "hand_camera/enable", self.on_hand_camera_enable)
        self.capture_requested: dict[str, bool] = {"stereo": False, "fixed_camera": False}
        for key in self.capture_requested:
            self.create_service(Trigger, f"{key}/capture", lambda req, res, k=key: self.on_capture(k, req, res))

        self.publish_static_tf()
        period = 0.001 if c.rtf == 0.0 else 1.0 / c.clock_rate_hz
        self.timer = self.create_timer(period, self.tick)

    # ---- commands ----------------------------------------------------------------------------------

    def reject(self, what: str, exc: Exception) -> None:
        reason = exc.reason if isinstance(exc, CommandRejected) else "invalid"
        key = f"{what}:{reason}"
        if self.throttle.allow(key, time.monotonic()):
            n = self.throttle.suppressed.pop(key, 0)
            more = f" ({n} more since the last warning)" if n else ""
            self.get_logger().warning(f"rejected {what}: {exc}; actuators hold{more}")
            self.publish_event("command_rejected", "", f"{what}: {exc}")

    def warn_clamped(self, what: str, names: list[str]) -> None:
        if names and self.throttle.allow(f"{what}:clamped", time.monotonic()):
            self.get_logger().warning(f"{what}: clamped to the limits: {', '.join(names)}")

    def on_cmd_vel(self, msg: TwistStamped) -> None:
        t = msg.twist
        try:
            v = finite_vector(
                [t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z], 6, "cmd_vel"
            )
        except CommandRejected as exc:
            self.reject("cmd_vel", exc)
            return
        if np.any(v[[1, 2, 3, 4]] != 0.0) and self.throttle.allow("cmd_vel:holonomic", time.monotonic()):
            self.get_logger().warning(
                "cmd_vel: the chassis is differential; only linear.x and angular.z are used"
            )
        vx, wz = self.world.set_base_twist(float(v[0]), float(v[5]))
        self.warn_clamped(
            "cmd_vel", [n for n, a, b in (("linear.x", v[0], vx), ("angular.z", v[5], wz)) if a != b]
        )
        self.cmd_vel_dog.feed(self.world.time_s)

    def on_arm_velocity(self, msg: Float64MultiArray) -> None:
        w = self.world
        try:
            qd = finite_vector(msg.data, len(JOINT_NAMES), "arm_controller/commands")
        except CommandRejected as exc:
            self.reject("arm_controller/commands", exc)
            return
        lim = w.joint_speed_limits
        qd, clamped = clamp_report(qd, -lim, lim, JOINT_NAMES)
        self.warn_clamped("arm_controller/commands", clamped)
        self.plan = None
        w.command_joint_velocities(qd)
        self.arm_dog.feed(w.time_s)

    def on_trajectory(self, msg: JointTrajectory) -> None:
        w = self.world
        if not msg.points:
            self.plan = None
            w.hold_arm()
            return
        times = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in msg.points]
        try:
            plan, clamped = make_plan(
                list(msg.joint_names),
                times,
                [list(p.positions) for p in msg.points],
                w.joint_positions(),
                w.time_s,
                w.joint_lower,
                w.joint_upper,
            )
        except CommandRejected as exc:
            self.reject("arm_controller/joint_trajectory", exc)
            return
        self.warn_clamped("arm_controller/joint_trajectory", clamped)
        self.plan = plan
        self.arm_dog.reset()  # trajectories are not watched: they end by themselves
        w.command_joint_positions(plan.sample(w.time_s))

    def on_gripper(self, msg: Float64) -> None:
        try:
            v = finite_vector([msg.data], 1, "gripper/command")
        except CommandRejected as exc:
            self.reject("gripper/command", exc)
            return
        applied = self.world.command_gripper(float(v[0]))
        self.warn_clamped("gripper/command", ["closure"] if applied != float(v[0]) else [])

    def on_reset(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.world.reset()
        self.plan = None
        self.cmd_vel_dog.reset()
        self.arm_dog.reset()
        for g in [*self.gates.values(), self.clock_gate]:
            g.reset()
        self.pacer.anchor(time.monotonic(), self.world.time_s)
        self.world.events()
        response.success, response.message = True, f"scenario {self.cfg.scenario!r} reset, sim time 0"
        self.publish_event("reset", "", response.message)
        return response

    def on_pause(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        was = self.paused
        self.paused = bool(request.data)
        if was and not self.paused:
            self.pacer.anchor(time.monotonic(), self.world.time_s)
        response.success, response.message = True, "paused" if self.paused else "running"
        return response

    def on_capture(self, key: str, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        self.capture_requested[key] = True
        response.success, response.message = True, f"{key}: a frame at the next tick"
        return response

    def on_hand_camera_enable(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        self.hand_camera_enabled = bool(request.data)
        state = "enabled" if self.hand_camera_enabled else "disabled"
        if not self.cfg.hand_camera_on_demand:
            state += " (hand_camera_on_demand is false: it renders whenever subscribed)"
        response.success, response.message = True, f"hand camera {state}"
        return response

    # ---- the loop ----------------------------------------------------------------------------------

    def tick(self) -> None:
        w = self.world
        wall = time.monotonic()
        if not self.paused:
            n = min(self.pacer.steps_due(wall, w.time_s), self.max_steps_per_tick)
            for _ in range(n):
                if self.plan is not None:
                    w.command_joint_positions(self.plan.sample(w.time_s))
                w.step()
                if self.clock_gate.due(w.time_s):  # >= clock_rate_hz of sim time, even in catch-up ticks
                    self.clock_pub.publish(Clock(clock=_stamp(w.time_s)))
            self.steps_window.append((wall, n))
            self.pacer.record(wall, w.time_s)
            self.check_watchdogs()
        now = w.time_s
        stamp = _stamp(now)
        if self.paused:
            self.clock_pub.publish(Clock(clock=stamp))  # time stands still, but late joiners get it
        if self.gates["joint_states"].due(now):
            self.publish_joint_states(stamp)
        cam_due = {key: self.gates[key].due(now) for key in self.cam_pubs}
        idle = {"hand_camera"} if self.cfg.hand_camera_on_demand and not self.hand_camera_enabled else set()
        if self.cfg.global_cameras_on_demand:
            idle |= set(self.capture_requested)  # these render on requests only
        rendering = any(d for k, d in cam_due.items() if k not in idle) or any(self.capture_requested.values())
        if self.gates["tf"].due(now) or rendering:
            self.publish_tf_and_odom(stamp)  # also at every image tick: lookups at image stamps are exact
        if self.gates["photoelectric"].due(now):
            self.publish_beam(stamp)
        if self.gates["fruits"].due(now):
            self.publish_fruits(stamp)
        for ev in w.events():
            self.publish_event(ev.kind, ev.fruit_id, ev.detail, ev.time_s)
        for key, members in self.cam_pubs.items():
            due = cam_due[key]
            on_demand = self.cfg.global_cameras_on_demand and key in self.capture_requested
            if self.capture_requested.get(key, False):
                self.capture_requested[key] = False
                self.publish_cameras(key, members, stamp)
            elif due and on_demand:
                self.publish_camera_infos(members, stamp)  # models keep flowing between captures
            elif due:
                self.publish_cameras(key, members, stamp)
        if self.diag_gate.due(wall):
            self.publish_diagnostics(stamp)

    def check_watchdogs(self) -> None:
        w = self.world
        if self.cmd_vel_dog.check(w.time_s):
            w.set_base_twist(0.0, 0.0)
            self.watchdog_event(f"cmd_vel older than {self.cmd_vel_dog.timeout_s} s: chassis stopped")
        if self.arm_dog.check(w.time_s):
            w.hold_arm()
            self.watchdog_event(f"arm_controller/commands older than {self.arm_dog.timeout_s} s: arm held")

    def watchdog_event(self, text: str) -> None:
        if self.throttle.allow(f"watchdog:{text}", time.monotonic()):
            self.get_logger().warning(f"watchdog: {text}")
        self.publish_event("watchdog", "", text)

    # ---- publishing --------------------------------------------------------------------------------

    def publish_event(self, kind: str, fruit_id: str, detail: str, t_s: float | None = None) -> None:
        msg = Event(kind=kind, fruit_id=fruit_id, detail=detail)
        msg.header.stamp = _stamp(self.world.time_s if t_s is None else t_s)
        msg.header.frame_id = "map"
        self.events_pub.publish(msg)

    def publish_joint_states(self, stamp: TimeMsg) -> None:
        w = self.world
        msg = JointState()
        msg.header.stamp = stamp
        msg.name = [*JOINT_NAMES, *FINGER_JOINT_NAMES]
        msg.position = [*(float(v) for v in w.joint_positions()), *w.finger_positions()]
        msg.velocity = [*(float(v) for v in w.joint_velocities()), *w.finger_velocities()]
        self.joint_pub.publish(msg)

    def publish_tf_and_odom(self, stamp: TimeMsg) -> None:
        w = self.world
        edges = [stamped(p, c, t, stamp) for p, c, t in w.frame_tree_transforms(static=False)]
        if self.cfg.publish_map_odom:
            edges.append(stamped("map", "odom", np.eye(4), stamp))
        self.tf.send(edges)
        x, y, yaw = w.base_pose()
        v, wz = w.base_twist()
        odom = Odometry()
        odom.header.stamp = stamp
        odom.header.frame_id = "odom"
        odom.child_frame_id = "base_link"
        odom.pose.pose.position.x, odom.pose.pose.position.y = x, y
        q = matrix_to_quaternion(
            np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1.0]])
        )
        o = odom.pose.pose.orientation
        o.x, o.y, o.z, o.w = (float(a) for a in q)
        odom.twist.twist.linear.x, odom.twist.twist.angular.z = v, wz
        # Exact kinematic odometry; small nominal covariances (x, y, yaw and vx, wz).
        odom.pose.covariance[0] = odom.pose.covariance[7] = odom.pose.covariance[35] = 1e-6
        odom.twist.covariance[0] = odom.twist.covariance[35] = 1e-6
        self.odom_pub.publish(odom)

    def publish_static_tf(self) -> None:
        now = _stamp(self.world.time_s)
        self.tf.send_static(
            [stamped(p, c, t, now) for p, c, t in self.world.frame_tree_transforms(static=True)]
        )

    def publish_beam(self, stamp: TimeMsg) -> None:
        d = self.world.robot_config.gripper.beam_trigger_distance
        msg = Range(radiation_type=Range.INFRARED, field_of_view=0.05, min_range=d, max_range=d)
        msg.header.stamp = stamp
        msg.header.frame_id = "tool_link"  # the beam runs along tool_link +x (the approach axis)
        msg.range = -math.inf if self.world.photoelectric_blocked() else math.inf
        self.beam_pub.publish(msg)

    def publish_fruits(self, stamp: TimeMsg) -> None:
        msg = FruitArray()
        msg.header.stamp = stamp
        msg.header.frame_id = "map"
        for f in self.world.fruits():
            fr = Fruit(
                id=f.id,
                diameter=float(f.diameter_m),
                ripeness=float(f.ripeness),
                stage=int(f.stage),
                confidence=1.0,
                source="truth",
                state=int(f.state),
            )
            fr.position.x, fr.position.y, fr.position.z = f.position
            msg.fruits.append(fr)
        self.fruits_pub.publish(msg)

    def _active_subscribers(self, pub: Any) -> int:
        """Subscribers of an image topic that make it render (cached 0.5 s wall: a graph query)."""
        now = time.monotonic()
        hit = self._active_cache.get(pub.topic_name)
        if hit is not None and now - hit[0] < 0.5:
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
        if key == "hand_camera" and self.cfg.hand_camera_on_demand and not self.hand_camera_enabled:
            wanted = False  # camera_info keeps flowing
        for name, img_pub, info_pub in members:
            if not wanted and info_pub.get_subscription_count() == 0:
                continue
            frame = OPTICAL_FRAMES[name]
            if wanted:
                t0 = time.perf_counter()
                rgb = self.world.render(name).rgb
                self.render_ms[key].append((time.perf_counter() - t0) * 1e3)
                img_pub.publish(numpy_to_image(rgb, "rgb8", stamp, frame))
            info_pub.publish(camera_info_from(self.world.camera(name), frame, stamp))

    def publish_camera_infos(self, members: list[tuple[str, Any, Any]], stamp: TimeMsg) -> None:
        for name, _img_pub, info_pub in members:
            if info_pub.get_subscription_count() > 0:
                info_pub.publish(camera_info_from(self.world.camera(name), OPTICAL_FRAMES[name], stamp))

    def publish_diagnostics(self, stamp: TimeMsg) -> None:
        rtf = self.pacer.achieved_rtf()
        window = [s for s in self.steps_window if self.steps_window[-1][0] - s[0] <= 3.0]
        span = window[-1][0] - window[0][0] if len(window) > 1 else 0.0
        physics_hz = sum(n for _, n in window[1:]) / span if span > 0 else math.nan
        target = self.cfg.rtf
        level = DiagnosticStatus.OK
        if not self.paused and target > 0 and (not math.isfinite(rtf) or rtf < 0.9 * target):
            level = DiagnosticStatus.WARN
        vals = {
            "rtf_target": target,
            "rtf_achieved": rtf,
            "physics_hz_achieved": physics_hz,
            "sim_time_s": self.world.time_s,
            "paused": self.paused,
            "renderer": self.world.renderer_name,
        }
        for cam, ms in self.render_ms.items():
            vals[f"render_ms_median.{cam}"] = statistics.median(ms) if ms else math.nan
        status = DiagnosticStatus(
            level=level,
            name="sim_bridge: simulation",
            hardware_id="pybullet",
            message=f"rtf {rtf:.2f} (target {target})",
            values=[KeyValue(key=k, value=str(v)) for k, v in vals.items()],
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
