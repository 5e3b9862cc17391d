"""The sim_bridge node over DDS: streams, frames, cameras on demand, watchdogs, bad input"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from rosgraph import NodeProcess, wait_for

ARGS = ("-p", "scenario:=lab_box", "-p", "rtf:=1.0", "-p", "renderer:=tiny", "-p", "hand_camera_rate_hz:=5.0")


@pytest.fixture(scope="module")
def bridge(env, tmp_path_factory):
    proc = NodeProcess.node(
        "picker_sim", "sim_bridge", *ARGS, env=env, log_dir=tmp_path_factory.mktemp("bridge")
    )
    yield proc
    proc.stop()
    assert proc.proc.returncode in (0, -2), proc.output()[-2000:]


class Inbox:
    def __init__(self, node, msg_type, topic: str, qos) -> None:  # noqa: ANN001
        self.msgs: list = []
        node.create_subscription(msg_type, topic, self.msgs.append, qos)

    @property
    def last(self):  # noqa: ANN201
        return self.msgs[-1]


def stamp_s(msg) -> float:  # noqa: ANN001
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def test_streams_frames_and_sensor_conventions(bridge, node) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from picker_common import qos
    from picker_common.tf import TfListener
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState, Range

    deep = QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT)  # no subscriber-side drops
    clock = Inbox(node, Clock, "/clock", deep)
    joints = Inbox(node, JointState, "joint_states", qos.STATE)
    beam = Inbox(node, Range, "gripper/photoelectric", qos.STATE)
    diag = Inbox(node, DiagnosticArray, "diagnostics", qos.STATE)
    tf = TfListener(node)
    wait_for(
        lambda: len(clock.msgs) > 50 and joints.msgs and beam.msgs and len(diag.msgs) >= 2,
        30.0,
        node,
        "clock, joint_states, photoelectric, diagnostics",
    )
    t = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clock.msgs[-40:]]
    dt = np.diff(t)
    assert np.all(dt > 0) and dt.mean() <= 0.0102 and dt.max() <= 0.0126, f"/clock below 100 Hz: {dt}"
    js = joints.last
    assert list(js.name) == [
        "lift_joint",
        "waist_joint",
        "shoulder_joint",
        "elbow_joint",
        "wrist_joint",
        "finger_left_joint",
        "finger_right_joint",
    ]
    r = beam.last
    assert r.min_range == pytest.approx(0.01) and r.max_range == pytest.approx(0.01)
    assert r.radiation_type == Range.INFRARED and math.isinf(r.range) and r.range > 0, "clear beam: +inf"
    frames = {
        "map",
        "odom",
        "base_link",
        "lift_link",
        "arm_base_link",
        "waist_link",
        "shoulder_link",
        "elbow_link",
        "wrist_link",
        "tool_link",
        "finger_left_link",
        "finger_right_link",
        "stereo_left_optical_frame",
        "stereo_right_optical_frame",
        "fixed_camera_optical_frame",
        "hand_camera_optical_frame",
    }
    wait_for(lambda: frames <= tf.tree.frames(), 15.0, node, "the robot's frames on /tf and /tf_static")
    lr = tf.lookup("stereo_left_optical_frame", "stereo_right_optical_frame")
    assert lr[:3, 3] == pytest.approx([0.0624, 0.0, 0.0], abs=1e-6)
    ab = tf.lookup("arm_base_link", "stereo_left_optical_frame")
    assert ab[0, 3] == pytest.approx(0.20, abs=1e-6)
    status = diag.last.status[0]
    vals = {kv.key: kv.value for kv in status.values}
    assert float(vals["rtf_achieved"]) == pytest.approx(1.0, abs=0.25)


def test_cameras_render_on_demand_with_matching_camera_info(bridge, node) -> None:
    from picker_common import qos
    from picker_common.images import camera_from_info, image_to_rgb
    from sensor_msgs.msg import CameraInfo, Image
    from std_srvs.srv import SetBool

    hand = Inbox(node, Image, "hand_camera/image_raw", qos.SENSOR)
    hand_info = Inbox(node, CameraInfo, "hand_camera/camera_info", qos.CAMERA_INFO)
    right_info = Inbox(node, CameraInfo, "stereo/right/camera_info", qos.CAMERA_INFO)
    # The hand camera is on demand: camera_info flows, images only once enabled.
    wait_for(lambda: len(hand_info.msgs) >= 3 and right_info.msgs, 30.0, node, "hand + right camera_info")
    assert hand.msgs == []
    enable = node.create_client(SetBool, "hand_camera/enable")
    assert enable.wait_for_service(timeout_sec=10.0)
    fut = enable.call_async(SetBool.Request(data=True))
    wait_for(lambda: fut.done(), 10.0, node, "hand_camera/enable response")
    assert fut.result().success
    wait_for(lambda: hand.msgs, 30.0, node, "hand image after enabling")
    img = hand.last
    assert (img.width, img.height, img.encoding) == (320, 240, "rgb8")
    assert img.header.frame_id == "hand_camera_optical_frame"
    assert image_to_rgb(img).shape == (240, 320, 3)
    cam = camera_from_info(hand_info.last)
    assert math.degrees(cam.hfov_rad) == pytest.approx(70.0, abs=1e-6)
    p = np.asarray(right_info.last.p).reshape(3, 4)
    assert p[0, 3] == pytest.approx(-1199.0 * 0.0624)
    assert right_info.last.header.frame_id == "stereo_right_optical_frame"


def test_watchdogs_stop_the_chassis_and_the_arm(bridge, node) -> None:
    from geometry_msgs.msg import TwistStamped
    from nav_msgs.msg import Odometry
    from picker_common import qos
    from picker_interfaces.msg import Event
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    odom = Inbox(node, Odometry, "odom", qos.STATE)
    joints = Inbox(node, JointState, "joint_states", qos.STATE)
    events = Inbox(node, Event, "sim/events", qos.STATE)
    cmd = node.create_publisher(TwistStamped, "cmd_vel", qos.COMMAND)
    arm = node.create_publisher(Float64MultiArray, "arm_controller/commands", qos.COMMAND)
    wait_for(
        lambda: odom.msgs and joints.msgs and cmd.get_subscription_count() and arm.get_subscription_count(),
        30.0,
        node,
        "odom, joint_states and the command subscriptions",
    )
    x0 = odom.last.pose.pose.position.x
    msg = TwistStamped()
    msg.twist.linear.x = 0.3
    cmd.publish(msg)  # once: the watchdog must stop the chassis 0.5 s (sim) later
    arm.publish(Float64MultiArray(data=[0.0, 0.4, 0.0, 0.0, 0.0]))
    wait_for(lambda: sum(e.kind == "watchdog" for e in events.msgs) >= 2, 10.0, node, "both watchdog events")
    kinds = [e.detail for e in events.msgs if e.kind == "watchdog"]
    assert any("cmd_vel" in d for d in kinds) and any("arm_controller/commands" in d for d in kinds)
    t_stop = time.monotonic()
    wait_for(
        lambda: abs(odom.last.twist.twist.linear.x) < 1e-9 and time.monotonic() - t_stop > 1.0,
        10.0,
        node,
        "chassis at rest",
    )
    x1 = odom.last.pose.pose.position.x
    assert x1 - x0 > 0.05, "the single command moved the chassis"
    assert x1 - x0 < 0.3 * 0.5 + 0.1, "and it stopped after about 0.5 s"
    w1 = joints.last.position[1]
    n = len(joints.msgs)
    wait_for(lambda: len(joints.msgs) > n + 50, 10.0, node, "more joint states")
    assert abs(joints.last.position[1] - w1) < 1e-3, "the arm is held after its watchdog"
    assert max(abs(j.velocity[1]) for j in joints.msgs[-20:]) < 0.01


def test_bad_input_is_rejected_and_actuators_hold(bridge, node) -> None:
    from builtin_interfaces.msg import Duration
    from geometry_msgs.msg import TwistStamped
    from picker_common import qos
    from picker_interfaces.msg import Event
    from std_msgs.msg import Float64, Float64MultiArray
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    events = Inbox(node, Event, "sim/events", qos.STATE)
    cmd = node.create_publisher(TwistStamped, "cmd_vel", qos.COMMAND)
    arm = node.create_publisher(Float64MultiArray, "arm_controller/commands", qos.COMMAND)
    traj = node.create_publisher(JointTrajectory, "arm_controller/joint_trajectory", qos.COMMAND)
    grip = node.create_publisher(Float64, "gripper/command", qos.COMMAND)
    wait_for(
        lambda: all(p.get_subscription_count() for p in (cmd, arm, traj, grip)), 30.0, node, "subscriptions"
    )
    bad = TwistStamped()
    bad.twist.linear.x = math.nan
    cmd.publish(bad)
    arm.publish(Float64MultiArray(data=[0.0, 0.1]))
    grip.publish(Float64(data=math.inf))
    unknown = JointTrajectory(
        joint_names=["waist_joint", "tail_joint"],
        points=[JointTrajectoryPoint(positions=[0.1, 0.0], time_from_start=Duration(sec=1))],
    )
    traj.publish(unknown)
    backwards = JointTrajectory(
        joint_names=["waist_joint"],
        points=[
            JointTrajectoryPoint(positions=[0.1], time_from_start=Duration(sec=2)),
            JointTrajectoryPoint(positions=[0.2], time_from_start=Duration(sec=1)),
        ],
    )
    traj.publish(backwards)

    def rejected() -> list[str]:
        return [e.detail for e in events.msgs if e.kind == "command_rejected"]

    wait_for(lambda: len(rejected()) >= 5, 10.0, node, "five command_rejected events")
    text = " | ".join(rejected())
    for needle in ("cmd_vel", "arm_controller/commands", "gripper/command", "tail_joint", "increasing"):
        assert needle in text


def test_trajectory_pause_and_reset(bridge, node) -> None:
    from builtin_interfaces.msg import Duration
    from picker_common import qos
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import SetBool, Trigger
    from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

    joints = Inbox(node, JointState, "joint_states", qos.STATE)
    clock = Inbox(node, Clock, "/clock", qos.CLOCK)
    traj = node.create_publisher(JointTrajectory, "arm_controller/joint_trajectory", qos.COMMAND)
    wait_for(
        lambda: joints.msgs and traj.get_subscription_count(), 30.0, node, "joint_states + trajectory sub"
    )
    goal = -0.6
    traj.publish(
        JointTrajectory(
            joint_names=["waist_joint"],
            points=[JointTrajectoryPoint(positions=[goal], time_from_start=Duration(sec=1))],
        )
    )
    wait_for(lambda: abs(joints.last.position[1] - goal) < 2e-3, 15.0, node, "waist at the trajectory's end")

    pause = node.create_client(SetBool, "sim/pause")
    reset = node.create_client(Trigger, "sim/reset")
    wait_for(lambda: pause.service_is_ready() and reset.service_is_ready(), 15.0, node, "services")
    fut = pause.call_async(SetBool.Request(data=True))
    wait_for(fut.done, 10.0, node, "pause")
    n = len(clock.msgs)
    wait_for(lambda: len(clock.msgs) > n + 20, 10.0, node, "clock while paused")
    held = [c.clock.sec + c.clock.nanosec * 1e-9 for c in clock.msgs[-10:]]
    assert max(held) == min(held), "sim time stands still while paused"
    fut = pause.call_async(SetBool.Request(data=False))
    wait_for(fut.done, 10.0, node, "resume")
    before = clock.last.clock.sec
    fut = reset.call_async(Trigger.Request())
    wait_for(fut.done, 10.0, node, "reset")
    assert fut.result().success
    n = len(joints.msgs)
    wait_for(lambda: len(joints.msgs) > n + 5, 10.0, node, "joint states after reset")
    assert stamp_s(joints.last) < max(before, 1.0), "sim time restarted"
    assert abs(joints.last.position[1] - goal) > 0.3, "the arm is back at the scenario's start"


@pytest.mark.parametrize(
    "args,needle",
    [
        (("-p", "scenario:=no_such_scenario"), "no_such_scenario"),
        (
            ("-p", "scenario:=lab_box", "-p", "scenario_overrides:='{params: {vertx: 1}}'"),
            "lab_box.params.vertx",
        ),
    ],
)
def test_bad_scenario_exits_non_zero_naming_the_key(launch, args, needle: str) -> None:
    proc = launch("picker_sim", "sim_bridge", *args)
    code = proc.wait(timeout=60)
    assert code != 0
    assert needle in proc.output()
