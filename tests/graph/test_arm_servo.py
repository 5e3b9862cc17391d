"""arm_servo as a real process against sim_bridge and gripper: a full pick, UNREACHABLE, cancel.

The test plays the planner: it reads the fruit from sim/fruits (truth) and sends it, 1.2 cm off, as the
goal's global estimate; the servo itself only sees hand-camera pixels.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pytest
from rosgraph import wait_for

BRIDGE_ARGS = (
    "-p",
    "scenario:=lab_box",
    "-p",
    "scenario_overrides:='{params: {vertex: 2}}'",
    "-p",
    "rtf:=1.0",
    "-p",
    "hand_camera_rate_hz:=30.0",
    "-p",
    "stereo_rate_hz:=0.0",
    "-p",
    "fixed_camera_rate_hz:=0.0",
)
SIM_TIME = ("-p", "use_sim_time:=true")
ESTIMATE_OFFSET = np.array([0.006, 0.008, -0.006])  # m, the global estimate's error


class Client:
    def __init__(self, node) -> None:  # noqa: ANN001
        from picker_common import qos
        from picker_interfaces.action import Pick
        from picker_interfaces.msg import Event, FruitArray, ServoState
        from rclpy.action import ActionClient
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        self.node = node
        self.Pick = Pick
        self.client = ActionClient(node, Pick, "arm/pick")
        self.fruits: list = []
        self.events: list[str] = []
        self.states: list = []
        self.joints: list = []
        self.feedback: list[str] = []
        node.create_subscription(FruitArray, "sim/fruits", lambda m: self.fruits.append(m), qos.STATE)
        node.create_subscription(Event, "sim/events", lambda m: self.events.append(m.kind), qos.STATE)
        # A deep reliable queue: this test process spins one callback at a time and must not drop any.
        deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(ServoState, "arm/servo_state", self.states.append, deep)
        node.create_subscription(JointState, "joint_states", self.joints.append, qos.STATE)

    def goal(self, position, diameter: float = 0.07):  # noqa: ANN001, ANN201
        g = self.Pick.Goal()
        g.header.frame_id = "base_link"
        g.target.id = "box_2"
        g.target.position.x, g.target.position.y, g.target.position.z = (float(v) for v in position)
        g.target.diameter = diameter
        return g

    def send(self, goal):  # noqa: ANN001, ANN201
        wait_for(lambda: self.client.server_is_ready(), 30.0, self.node, "arm/pick action server")
        fut = self.client.send_goal_async(goal, feedback_callback=self._on_feedback)
        wait_for(fut.done, 10.0, self.node, "goal response")
        handle = fut.result()
        assert handle.accepted
        return handle

    def _on_feedback(self, msg) -> None:  # noqa: ANN001
        self.feedback.append(msg.feedback.phase)

    def result(self, handle, timeout: float):  # noqa: ANN001, ANN201
        fut = handle.get_result_async()
        wait_for(fut.done, timeout, self.node, "pick result")
        return fut.result().result

    def sim_now(self) -> float:
        st = self.joints[-1].header.stamp
        return st.sec + st.nanosec * 1e-9

    def wait_sim(self, dt: float) -> None:
        t_end = self.sim_now() + dt
        wait_for(lambda: self.sim_now() >= t_end, 30.0 + 10 * dt, self.node, f"{dt} s of sim time")

    def q(self) -> np.ndarray:
        js = self.joints[-1]
        idx = {n: i for i, n in enumerate(js.name)}
        names = ["lift_joint", "waist_joint", "shoulder_joint", "elbow_joint", "wrist_joint"]
        return np.array([js.position[idx[n]] for n in names])


@pytest.fixture
def client(node) -> Iterator[Client]:  # noqa: ANN001
    c = Client(node)
    yield c
    # destroy_node leaves an action client's entities in the graph: later tests would count it.
    c.client.destroy()


@pytest.mark.timeout(300)
def test_pick_unreachable_and_cancel(node, launch, client: Client) -> None:
    from picker_interfaces.action import Pick

    c = client
    launch("picker_sim", "sim_bridge", *BRIDGE_ARGS)
    launch("picker_control", "gripper", *SIM_TIME)
    launch(
        "picker_control",
        "arm_servo",
        *SIM_TIME,
        "-p",
        "controller:=mehta_tsmc",
        "--log-level",
        "arm_servo:=debug",
    )
    wait_for(lambda: c.fruits and c.joints, 60.0, node, "sim/fruits and joint_states")
    # arm_servo refuses goals during its start-up recovery; "idle" or "done" says it is over.
    wait_for(lambda: any(s.phase in ("idle", "done") for s in c.states), 60.0, node, "arm_servo past start-up")
    truth = next(f for f in c.fruits[-1].fruits if f.id == "box_2")
    fruit = np.array([truth.position.x, truth.position.y, truth.position.z])

    # 1. A target the IK cannot reach: UNREACHABLE at once, and the arm does not move.
    q0 = c.q()
    handle = c.send(c.goal([0.0, -1.5, 1.0]))
    res = c.result(handle, 20.0)
    assert not res.success and res.code == Pick.Goal.UNREACHABLE, res.message
    assert "unreachable" in res.message
    c.wait_sim(0.5)
    assert np.max(np.abs(c.q() - q0)) < 1e-3

    # 2. Cancel during the pre-position: the result is CANCELED and the arm stops.
    c.feedback.clear()
    handle = c.send(c.goal(fruit + ESTIMATE_OFFSET))
    wait_for(lambda: "pre_position" in c.feedback, 20.0, node, "pre_position feedback")
    q_start = c.q()
    wait_for(lambda: np.max(np.abs(c.q() - q_start)) > 0.05, 30.0, node, "the arm moving to the pre-position")
    cancel = handle.cancel_goal_async()
    wait_for(cancel.done, 10.0, node, "cancel response")
    res = c.result(handle, 20.0)
    assert res.code == Pick.Goal.CANCELED
    c.wait_sim(1.0)  # sim time, not wall time: on a loaded machine the simulation runs slower
    q_stop = c.q()
    c.wait_sim(1.0)
    # The arm stays where it stopped (the joints settle onto their held setpoints; the trajectory would
    # have turned the waist by ~0.4 rad in that second).
    assert np.max(np.abs(c.q() - q_stop)) < 0.05
    # At rest but not home: the node says "done", never "idle" (a client must not swing a held arm).
    n = len(c.states)
    wait_for(lambda: any(s.phase == "done" and not s.fruit_id for s in c.states[n:]), 10.0, node, "rest state")
    assert not any(s.phase == "idle" for s in c.states[n:])

    # 3. A full pick: pre-position, servo on pixels, grasp on the beam, detach, store, release; then the node
    # stows the arm by itself (stow_after_pick): servo_state "retreat" without a fruit id, then "idle" at home.
    c.feedback.clear()
    c.states.clear()
    c.events.clear()
    handle = c.send(c.goal(fruit + ESTIMATE_OFFSET))
    res = c.result(handle, 150.0)
    assert res.success and res.code == Pick.Goal.OK, f"{res.code}: {res.message}; phases {set(c.feedback)}"
    for phase in ("pre_position", "servo", "grasp", "detach", "store", "release"):
        assert phase in c.feedback, f"no {phase} feedback in {sorted(set(c.feedback))}"
    assert "retreat" not in c.feedback  # the retreat is no longer part of the Pick
    n_at_result = len(c.states)
    wait_for(lambda: any(s.phase == "idle" for s in c.states[n_at_result:]), 30.0, node, "servo_state idle")
    after = [(s.phase, s.fruit_id) for s in c.states[n_at_result:]]
    first_idle = next(i for i, (ph, _f) in enumerate(after) if ph == "idle")
    assert ("retreat", "") in after[:first_idle], f"no stow before idle: {after[:first_idle + 1][-5:]}"
    home = c.q()
    assert abs(home[2] - math.radians(120.0)) < 0.02 and abs(home[3] + math.radians(120.0)) < 0.02, home
    assert abs(abs(home[1]) - math.pi / 2) < 0.02, home
    servo = [s for s in c.states if s.phase in ("servo", "rotation", "blind_approach")]
    assert len(servo) >= 10
    stamps = [s.header.stamp.sec + s.header.stamp.nanosec * 1e-9 for s in servo]
    rate = (len(stamps) - 1) / max(stamps[-1] - stamps[0], 1e-6)
    gaps = np.round(np.diff(stamps) * 30.0).astype(int)  # in control periods
    # A state per control step; the 30 Hz control rate itself is a benchmark figure (it depends on the CPU
    # left to the node), so this only checks that the stream kept up in sim time.
    assert rate >= 10.0, f"arm/servo_state at {rate:.1f} Hz (sim time); gaps {np.bincount(gaps).tolist()}"
    speeds = np.array([s.joint_velocity for s in c.states])
    assert np.all(np.abs(speeds) <= np.array([0.5, 1.5, 1.2, 1.5, 2.0]) + 1e-9)
    # mehta_tsmc publishes its settling-time bound on every step that computed a command.
    commanded = [s for s in servo if s.phase == "servo" and math.isfinite(s.pixel_error)]
    assert len(commanded) >= 5
    assert all(math.isfinite(s.time_bound) and s.time_bound > 0 for s in commanded)
    wait_for(lambda: "fruit_in_bin" in c.events, 20.0, node, "fruit_in_bin event")
