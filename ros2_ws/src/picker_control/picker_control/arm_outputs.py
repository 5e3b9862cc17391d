"""arm_servo's outputs: command publishers, arm/servo_state, gripper and hand-camera service calls, in one place.

Joint trajectories (all five joints; one point, or a time-optimal profile) and joint velocities go to the
arm controller; an empty trajectory cancels a running one (on the same topic, so it cannot overtake it).
Gripper requests are sent only while the service is there (a restarting gripper node: a throttled warning,
the caller asks again).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration
from picker_common import qos
from picker_core.kinematics import JOINT_NAMES
from picker_core.servo.pick_fsm import JointPath, PickOutputs
from picker_core.servo.session import ServoReport
from picker_interfaces.msg import ServoState
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


class ArmOutputs:
    def __init__(self, node: Node, controller: str, callback_group: Any, camera_service: str = "") -> None:
        self._node = node
        self._camera_service = camera_service
        self.cli_camera = (node.create_client(SetBool, camera_service, callback_group=callback_group)
                           if camera_service else None)
        self._controller = controller
        self.pub_cmd = node.create_publisher(Float64MultiArray, "arm_controller/commands", qos.COMMAND)
        self.pub_traj = node.create_publisher(JointTrajectory, "arm_controller/joint_trajectory", qos.COMMAND)
        self.pub_state = node.create_publisher(ServoState, "arm/servo_state", qos.STATE)
        self.cli_arm = node.create_client(SetBool, "gripper/arm", callback_group=callback_group)
        self.cli_release = node.create_client(Trigger, "gripper/release", callback_group=callback_group)

    def step(self, out: PickOutputs, fruit_id: str, phase: str | None = None) -> None:
        """Publish a control step's commands; `phase` overrides the published servo_state's."""
        if out.stop_motion:
            self.stop_motion()
        if out.trajectory is not None:
            self.trajectory(out.trajectory)
        if out.joint_velocity is not None:
            self.velocity(out.joint_velocity)
        if out.arm_gripper is not None:
            self.arm_gripper(bool(out.arm_gripper))
        if out.release_gripper:
            self.release_gripper()
        self.state(ServoReport.of(out, phase, fruit_id))

    def stop_motion(self) -> None:
        self.pub_traj.publish(JointTrajectory(joint_names=list(JOINT_NAMES)))

    def trajectory(self, path: JointPath) -> None:
        """A multi-point trajectory (the time-optimal profile of a move), times from its start."""
        points = [JointTrajectoryPoint(positions=[float(v) for v in q], time_from_start=_duration(t))
                  for t, q in zip(path.times_s, path.points)]
        msg = JointTrajectory(joint_names=list(JOINT_NAMES), points=points)
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self.pub_traj.publish(msg)

    def velocity(self, qd: np.ndarray) -> None:
        self.pub_cmd.publish(Float64MultiArray(data=[float(v) for v in qd]))

    def arm_gripper(self, on: bool) -> None:
        self._call(self.cli_arm, SetBool.Request(data=bool(on)), "gripper/arm")

    def release_gripper(self) -> None:
        self._call(self.cli_release, Trigger.Request(), "gripper/release")

    def camera(self, on: bool) -> None:
        """Start/stop the hand camera (optional: a camera without the service streams all the time)."""
        if self.cli_camera is None:
            return
        if not self.cli_camera.service_is_ready():
            self._node.get_logger().info(f"{self._camera_service} not available: assuming the hand camera streams",
                                         once=True)
            return
        self.cli_camera.call_async(SetBool.Request(data=on))

    def state(self, r: ServoReport) -> None:
        msg = ServoState(controller=self._controller, **dataclasses.asdict(r))
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.header.frame_id = "hand_camera_optical_frame"
        self.pub_state.publish(msg)

    def _call(self, client: Any, request: Any, name: str) -> None:
        if not client.service_is_ready():
            self._node.get_logger().warn(f"{name} is not available", throttle_duration_sec=2.0)
            return
        client.call_async(request).add_done_callback(lambda f: self._on_service_done(f, name))

    def _on_service_done(self, future: Any, name: str) -> None:
        res = future.result()
        if res is not None and not res.success:
            self._node.get_logger().warn(f"{name} refused: {res.message}")


def _duration(t_s: float) -> Duration:
    sec = int(t_s)
    return Duration(sec=sec, nanosec=min(int((t_s - sec) * 1e9), 999_999_999))
