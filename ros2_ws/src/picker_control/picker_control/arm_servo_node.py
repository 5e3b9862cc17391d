"""arm_servo: server of the `arm/pick` action (picker_interfaces/action/Pick), a thin adapter.

The pick is picker_core.servo.pick_fsm.PickSequencer (pre-position, rotation stage, visual servo, contact,
grasp, detach, store, release, retreat), run per goal with the stow after it by picker_core.servo.session;
the hand-camera target is tracked by picker_core.servo.tracking. This node converts messages once, calls the
core at `control_rate_hz` and publishes what it returns. Parameters: picker_core.servo.arm_config.ArmConfig,
declared from the core dataclasses.

Topics (relative names): subscribes joint_states, hand_camera/image_raw, hand_camera/camera_info,
gripper/photoelectric (sensor_msgs/Range, REP 117: -inf = blocked), gripper/state; publishes
arm_controller/commands (Float64MultiArray, 5 joint velocities: lift, waist, shoulder, elbow, wrist),
arm_controller/joint_trajectory (JointTrajectory), arm/servo_state (ServoState, every control step).
Clients of gripper/arm (SetBool), gripper/release (Trigger) and, when available, hand_camera/enable
(SetBool: the camera runs during picks only).
With `stow_after_pick` (default) a pick ends once the fruit is released over the bin and the node stows the
arm itself (also after a failed pick): servo_state "retreat" (fruit_id empty), then at 5 Hz "idle" (home)
or "done" (at rest elsewhere, e.g. held by a cancel). A client may drive off during the stow but must wait
for "idle" before moving the lift; a goal during the stow starts from where the arm is.
Goals: position in header.frame_id, which must be base_link (or empty). A target the IK cannot reach is
accepted and finished at once with UNREACHABLE before anything moves (so the client gets the code); a goal
while another pick runs is rejected. Cancel works in every phase.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration
from picker_common import qos
from picker_common.images import camera_from_info, image_to_rgb
from picker_common.node_main import run_node
from picker_common.params import declare_params
from picker_core.kinematics import JOINT_NAMES, UnreachableError, joint_vector
from picker_core.servo.arm_config import ArmConfig, load_arm_robot
from picker_core.servo.features import hand_features
from picker_core.servo.pick_fsm import ARM_STOWING, CANCELED, OK, UNREACHABLE, PickOutputs
from picker_core.servo.session import ArmRest, FeedbackThrottle, IdleStep, PickRun, ServoReport, goal_problem
from picker_interfaces.action import Pick
from picker_interfaces.msg import GripperState, ServoState
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState, Range
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import SetBool, Trigger
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint


class ArmServoNode(Node):
    def __init__(self) -> None:
        super().__init__("arm_servo")
        self.arm = ArmConfig.declared(lambda group: declare_params(self, group))
        self.robot = load_arm_robot(self.arm.node.robot_config)
        self.period = self.arm.sequencer.control_period_s
        self._lock = threading.Lock()  # guards the latest inputs, the run and the rest state
        self._step_lock = threading.Lock()  # one control step (tick + publish) or a cancel at a time
        self._q: np.ndarray | None = None
        # Hand camera model: robot.yaml's until camera_info arrives (the laws take the model at goal time).
        self._camera = self.robot.hand_camera
        self._beam_blocked = False
        self._gripper_state: int | None = None
        self._run: PickRun | None = None
        self._rest = ArmRest(self.robot.geom, self.arm.sequencer.stow_after_pick)
        sensors, control = ReentrantCallbackGroup(), MutuallyExclusiveCallbackGroup()
        self.create_subscription(JointState, "joint_states", self._on_joints, qos.STATE, callback_group=sensors)
        # Subscribed for the node's lifetime (creating/destroying it per goal while the multi-threaded
        # executor waits raises InvalidHandle in Jazzy's rclpy); images are segmented only during a pick.
        self.create_subscription(Image, "hand_camera/image_raw", self._on_image, qos.SENSOR,
                                 callback_group=MutuallyExclusiveCallbackGroup())
        self.create_subscription(CameraInfo, "hand_camera/camera_info", self._on_info, qos.CAMERA_INFO,
                                 callback_group=sensors)
        self.create_subscription(Range, "gripper/photoelectric", self._on_beam, qos.SENSOR, callback_group=control)
        self.create_subscription(GripperState, "gripper/state", self._on_gripper, qos.STATE, callback_group=sensors)
        self.pub_cmd = self.create_publisher(Float64MultiArray, "arm_controller/commands", qos.COMMAND)
        self.pub_traj = self.create_publisher(JointTrajectory, "arm_controller/joint_trajectory", qos.COMMAND)
        self.pub_state = self.create_publisher(ServoState, "arm/servo_state", qos.STATE)
        self.cli_arm = self.create_client(SetBool, "gripper/arm", callback_group=sensors)
        self.cli_release = self.create_client(Trigger, "gripper/release", callback_group=sensors)
        service = self.arm.node.hand_camera_enable_service
        self.cli_camera = self.create_client(SetBool, service, callback_group=sensors) if service else None
        self.create_timer(self.period, self._on_timer, callback_group=control)
        self.action = ActionServer(self, Pick, "arm/pick", execute_callback=self._execute,
                                   goal_callback=self._on_goal, cancel_callback=lambda _g: CancelResponse.ACCEPT,
                                   callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"arm_servo ready: controller {self.arm.law.controller} at "
                               f"{self.arm.sequencer.control_rate_hz} Hz, gains {self.arm.law.gain_set()}")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_joints(self, msg: JointState) -> None:
        q = joint_vector(msg.name, msg.position)
        if q is not None:
            with self._lock:
                self._q = q

    def _on_info(self, msg: CameraInfo) -> None:
        try:
            cam = camera_from_info(msg)
        except ValueError as exc:
            self.get_logger().warn(f"hand camera_info ignored: {exc}", throttle_duration_sec=5.0)
            return
        with self._lock:
            self._camera = cam

    def _on_image(self, msg: Image) -> None:
        t = self._now()
        with self._lock:
            run, cam = self._run, self._camera
            req = run.image_request(t, self._q, cam) if run is not None else None
        if run is None or req is None:
            return  # segment only while the servo runs
        try:
            rgb = image_to_rgb(msg)
            if cam is not None and rgb.shape[:2] == (cam.height, cam.width):
                rgb = cam.rectify(rgb)  # camera_info's lens distortion D undone (the image itself when D = 0)
        except ValueError as exc:
            self.get_logger().warn(f"hand image ignored: {exc}", throttle_duration_sec=5.0)
            return
        w0 = time.perf_counter()
        obs = hand_features(rgb, cam, req.params, req.anchor, run.tracker.diameter_m, t, req.radius_px)
        self.get_logger().debug(
            f"hand image t={t:.3f}: {obs.n_blobs} blob(s) in {1e3 * (time.perf_counter() - w0):.1f} ms wall, "
            f"anchor {req.anchor}, features {obs.features}", throttle_duration_sec=0.5)
        with self._lock:
            run.tracker.update(obs)

    def _on_beam(self, msg: Range) -> None:
        # REP 117 fixed-distance sensor: -inf = something within range (blocked), +inf = clear.
        blocked = math.isinf(msg.range) and msg.range < 0
        with self._lock:
            self._beam_blocked = blocked
            servoing = self._run is not None and self._run.servoing
        if blocked and servoing:
            self._publish_velocity(np.zeros(5))  # stop at once; the control step confirms the contact

    def _on_gripper(self, msg: GripperState) -> None:
        with self._lock:
            self._gripper_state = int(msg.state)

    def _on_goal(self, goal: Pick.Goal) -> GoalResponse:
        p = goal.target.position
        with self._lock:
            busy = self._run is not None
        # No TF listener (its /tf traffic costs this node more CPU than the servo): targets come in base_link.
        problem = goal_problem((p.x, p.y, p.z), goal.header.frame_id, self.arm.node.base_frame, busy)
        if problem is not None:
            self.get_logger().warn(f"pick goal rejected: {problem}")
            return GoalResponse.REJECT
        return GoalResponse.ACCEPT

    def _execute(self, goal_handle: Any) -> Pick.Result:
        t0 = self._now()
        fruit = goal_handle.request.target
        target = np.array([fruit.position.x, fruit.position.y, fruit.position.z], dtype=float)
        with self._lock:
            camera, slot = self._camera, self._rest.store_slot(target)
        try:
            run = PickRun.start(self.robot.geom, self.arm, camera, target, fruit.diameter, fruit.source, fruit.id, slot)
        except UnreachableError as exc:
            goal_handle.abort()
            self.get_logger().warn(f"pick {fruit.id!r}: {exc}")
            return Pick.Result(success=False, code=UNREACHABLE, message=str(exc), duration=self._now() - t0)
        self._camera_enable(True)
        with self._lock:
            self._rest.pick_started()
            self._run = run
        try:
            code, message = self._wait_result(run, goal_handle)
        finally:
            with self._lock:
                self._run = None
            self._camera_enable(False)
        self.get_logger().info(f"pick {fruit.id!r}: code {code} ({message})")
        return Pick.Result(success=code == OK, code=code, message=message, duration=self._now() - t0)

    def _wait_result(self, run: PickRun, goal_handle: Any) -> tuple[int, str]:
        """Relay the control steps' feedback until the pick's result, or cancel it on request."""
        feedback = FeedbackThrottle()
        while True:
            with self._lock:
                out = run.out
            if goal_handle.is_cancel_requested:
                self._cancel(run)
                goal_handle.canceled()
                return CANCELED, "canceled"
            fb = feedback.update(out, time.monotonic())
            if fb is not None:
                goal_handle.publish_feedback(Pick.Feedback(**dataclasses.asdict(fb)))
            if out is not None and out.result is not None:
                with self._lock:
                    self._rest.pick_finished(run, out.result[0])
                (goal_handle.succeed if out.result[0] == OK else goal_handle.abort)()
                return out.result
            time.sleep(min(0.02, self.period))

    def _camera_enable(self, on: bool) -> None:
        if self.cli_camera is None:
            return
        if not self.cli_camera.service_is_ready():
            self.get_logger().info(f"{self.arm.node.hand_camera_enable_service} not available: assuming the hand "
                                   "camera streams", once=True)
            return
        self.cli_camera.call_async(SetBool.Request(data=on))

    def _cancel(self, run: PickRun) -> None:
        with self._step_lock:  # never between a control step's tick and its publication
            with self._lock:
                out = run.out = run.seq.cancel()
                self._rest.held()
            self._apply(out, run.fruit_id)

    def _on_timer(self) -> None:
        with self._lock:
            run = self._run
            if run is None:
                idle = self._rest.step(self._now(), self._q)
            elif run.seq.result is not None:
                return
            else:
                inp = run.inputs(self._q, self._beam_blocked, self._gripper_state)
        if run is None:
            self._apply_idle(idle)
            return
        with self._step_lock:
            w0 = time.perf_counter()
            out, error = run.step(self._now(), inp)
            if error is not None:
                self.get_logger().error(f"servo step failed: {error}")
            with self._lock:
                run.out = out
                stowing = out.result is not None and self._rest.after_result(run, error is not None, inp.q)
            # The pick's own timeline ends with its last phase: the stow reports without a fruit id.
            self._apply(out, "" if stowing else run.fruit_id, ARM_STOWING if stowing else None)
            wall_ms = 1e3 * (time.perf_counter() - w0)
            self.get_logger().debug(f"control step {out.phase.value}: {wall_ms:.1f} ms wall", throttle_duration_sec=0.5)

    def _apply_idle(self, idle: IdleStep) -> None:
        if idle.trajectory is not None:
            self._send_trajectory(*idle.trajectory)
        if idle.stow_timed_out:
            self.get_logger().warn("stow: the arm did not reach the home pose in time")
        if idle.phase is not None:
            self._publish_state(ServoReport.of(None, idle.phase, ""))

    def _apply(self, out: PickOutputs, fruit_id: str, phase: str | None = None) -> None:
        """Publish a control step's commands; `phase` overrides the published servo_state's."""
        if out.stop_motion:
            # An empty trajectory cancels a running one; on the same topic, so it cannot overtake it.
            self.pub_traj.publish(JointTrajectory(joint_names=list(JOINT_NAMES)))
        if out.trajectory is not None:
            self._send_trajectory(*out.trajectory)
        if out.joint_velocity is not None:
            self._publish_velocity(out.joint_velocity)
        if out.arm_gripper is not None:
            self._call(self.cli_arm, SetBool.Request(data=bool(out.arm_gripper)), "gripper/arm")
        if out.release_gripper:
            self._call(self.cli_release, Trigger.Request(), "gripper/release")
        self._publish_state(ServoReport.of(out, phase, fruit_id))

    def _send_trajectory(self, target: np.ndarray, duration: float) -> None:
        sec = int(duration)
        point = JointTrajectoryPoint(positions=[float(v) for v in target],
                                     time_from_start=Duration(sec=sec, nanosec=int((duration - sec) * 1e9)))
        msg = JointTrajectory(joint_names=list(JOINT_NAMES), points=[point])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_traj.publish(msg)

    def _publish_velocity(self, qd: np.ndarray) -> None:
        self.pub_cmd.publish(Float64MultiArray(data=[float(v) for v in qd]))

    def _call(self, client: Any, request: Any, name: str) -> None:
        if not client.service_is_ready():
            self.get_logger().warn(f"{name} is not available", throttle_duration_sec=2.0)
            return
        client.call_async(request).add_done_callback(lambda f: self._on_service_done(f, name))

    def _on_service_done(self, future: Any, name: str) -> None:
        res = future.result()
        if res is not None and not res.success:
            self.get_logger().warn(f"{name} refused: {res.message}")

    def _publish_state(self, r: ServoReport) -> None:
        msg = ServoState(controller=self.arm.law.controller, **dataclasses.asdict(r))
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "hand_camera_optical_frame"
        self.pub_state.publish(msg)


def main(args: list[str] | None = None) -> int:
    return run_node(ArmServoNode, args, threads=4)


if __name__ == "__main__":
    raise SystemExit(main())
