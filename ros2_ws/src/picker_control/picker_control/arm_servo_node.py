"""arm_servo: server of the `arm/pick` action (picker_interfaces/action/Pick), a thin adapter.

The pick is picker_core.servo.pick_fsm.PickSequencer (pre-position, rotation stage, visual servo, contact,
grasp, detach, store, release, retreat), run per goal with the stow after it by picker_core.servo.session;
the hand-camera target is tracked by picker_core.servo.tracking. This node converts messages once, calls the
core at `control_rate_hz` and publishes what it returns. Parameters: picker_core.servo.arm_config.ArmConfig,
declared from the core dataclasses; the dynamic ones (gains, control rate, time limits) are swapped in by
`ros2 param set` for the next pick (the control timer follows a new rate between picks), /diagnostics shows
the gains in use.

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
while another pick runs, or during the start-up recovery, is rejected. Cancel works in every phase.
At start-up the node finds the arm and the gripper as they are (picker_core.servo.recovery): a fruit held is
carried to the bin and released, an arm in the canopy backs out, then it stows; servo_state says
recover_retreat / recover_store / recover_release meanwhile. A gripper/state older than GRIPPER_STALE_S
counts as unknown (its node restarting): the pick waits for it (picker_core.servo.pick_fsm).
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from typing import Any

import numpy as np
from picker_common import qos
from picker_common.diagnostics import Diagnostics
from picker_common.images import camera_from_info, image_to_rgb
from picker_common.node_main import run_node
from picker_common.params import declare_params
from picker_core.kinematics import UnreachableError, joint_vector
from picker_core.servo.arm_config import ArmConfig, load_arm_robot
from picker_core.servo.features import hand_features
from picker_core.servo.pick_fsm import ARM_STOWING, CANCELED, OK, UNREACHABLE
from picker_core.servo.recovery import StartupRecovery
from picker_core.servo.session import ArmRest, FeedbackThrottle, IdleStep, PickRun, ServoReport, goal_problem
from picker_interfaces.action import Pick
from picker_interfaces.msg import GripperState
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup, ReentrantCallbackGroup
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState, Range

from picker_control.arm_outputs import ArmOutputs

GRIPPER_STALE_S = 1.5  # gripper/state comes on change and at 2 Hz: older than this, its node is down


class ArmServoNode(Node):
    def __init__(self) -> None:
        super().__init__("arm_servo")
        self.arm = ArmConfig.declared(lambda group: declare_params(self, group, on_change=self._on_params))
        self.robot = load_arm_robot(self.arm.node.robot_config)
        self.period = self.arm.sequencer.control_period_s
        self._lock = threading.Lock()  # guards the latest inputs, the run and the rest state
        self._step_lock = threading.Lock()  # one control step (tick + publish) or a cancel at a time
        self._q: np.ndarray | None = None
        # Hand camera model: robot.yaml's until camera_info arrives (the laws take the model at goal time).
        self._camera = self.robot.hand_camera
        self._beam_blocked: bool | None = None
        self._gripper_state: int | None = None
        self._t_gripper = -math.inf
        self._run: PickRun | None = None
        self._recovery: StartupRecovery | None = None  # created at the first control step with a clock
        self._recovering = True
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
        self.out = ArmOutputs(self, self.arm.law.controller, sensors, self.arm.node.hand_camera_enable_service)
        step = Diagnostics(self).loop("control", self._on_timer, lambda: 1 / self.period, lambda: {
            "picking": bool(self._run), "gains": self.arm.law.gain_set()})
        self._timer = self.create_timer(self.period, step, callback_group=control)
        self.action = ActionServer(self, Pick, "arm/pick", execute_callback=self._execute,
                                   goal_callback=self._on_goal, cancel_callback=lambda _g: CancelResponse.ACCEPT,
                                   callback_group=ReentrantCallbackGroup())
        self.get_logger().info(f"arm_servo ready: controller {self.arm.law.controller} at "
                               f"{self.arm.sequencer.control_rate_hz} Hz, gains {self.arm.law.gain_set()}")

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_params(self, group: object) -> None:
        """A dynamic parameter changed (validated by picker_common.params): the next pick takes its group."""
        with self._lock:
            self.arm = self.arm.with_group(group)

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
            self.out.velocity(np.zeros(5))  # stop at once; the control step confirms the contact

    def _on_gripper(self, msg: GripperState) -> None:
        with self._lock:
            self._gripper_state = int(msg.state)
            self._t_gripper = self._now()

    def _gripper(self) -> int | None:
        """The gripper's latest state, None when unknown (never heard, or its node silent: restarting)."""
        return self._gripper_state if self._now() - self._t_gripper <= GRIPPER_STALE_S else None

    def _on_goal(self, goal: Pick.Goal) -> GoalResponse:
        p = goal.target.position
        with self._lock:
            busy = self._run is not None or self._recovering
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
        self.out.camera(True)
        with self._lock:
            self._rest.pick_started()
            self._run = run
        try:
            code, message = self._wait_result(run, goal_handle)
        finally:
            with self._lock:
                self._run = None
            self.out.camera(False)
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

    def _cancel(self, run: PickRun) -> None:
        with self._step_lock:  # never between a control step's tick and its publication
            with self._lock:
                out = run.out = run.seq.cancel()
                self._rest.held()
            self.out.step(out, run.fruit_id)

    def _recover(self) -> bool:
        """One step of the start-up recovery; False once it is over (goals are taken from then on)."""
        t = self._now()
        if t <= 0.0:
            return True  # no clock yet
        with self._lock:
            if self._recovery is None:
                self._recovery = StartupRecovery(self.robot.geom, self.arm.sequencer_params(stereo=True), t,
                                                 store_slot=self._rest.store_slot((0.0, 0.0, 0.0)))
            rec, decided = self._recovery, self._recovery.held is not None
            step = rec.step(t, self._q, self._gripper(), self._beam_blocked)
        if step.trajectory is not None:
            self.out.trajectory(step.trajectory)
        if step.release_gripper:
            self.out.release_gripper()
        if step.phase is not None:
            self.out.state(ServoReport.of(None, step.phase, ""))
        if not decided and rec.held is not None:
            self.get_logger().warn(f"start-up: {rec.message}")
        if rec.finished is None:
            return True
        with self._lock:
            self._rest.stowed, self._recovering = rec.finished == "home", False
        (self.get_logger().info if rec.finished == "home" else self.get_logger().error)(
            f"start-up recovery {rec.finished}: {rec.message}; taking goals")
        return False

    def _on_timer(self) -> None:
        if self._run is None and self.period != self.arm.sequencer.control_period_s:  # a new rate, between picks
            self.period = self.arm.sequencer.control_period_s
            self._timer.timer_period_ns = int(self.period * 1e9)
        if self._recovering and self._recover():
            return
        with self._lock:
            run = self._run
            if run is None:
                idle = self._rest.step(self._now(), self._q)
            elif run.seq.result is not None:
                return
            else:
                inp = run.inputs(self._q, bool(self._beam_blocked), self._gripper())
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
            self.out.step(out, "" if stowing else run.fruit_id, ARM_STOWING if stowing else None)
            wall_ms = 1e3 * (time.perf_counter() - w0)
            self.get_logger().debug(f"control step {out.phase.value}: {wall_ms:.1f} ms wall", throttle_duration_sec=0.5)

    def _apply_idle(self, idle: IdleStep) -> None:
        if idle.trajectory is not None:
            self.out.trajectory(idle.trajectory)
        if idle.stow_timed_out:
            self.get_logger().warn("stow: the arm did not reach the home pose in time")
        if idle.phase is not None:
            self.out.state(ServoReport.of(None, idle.phase, ""))


def main(args: list[str] | None = None) -> int:
    return run_node(ArmServoNode, args, threads=4)


if __name__ == "__main__":
    raise SystemExit(main())
