"""The chassis_planner node as a real process against stand-ins in the test process.

The stand-ins (kinematic chassis publishing odom + joint_states, a FOV-limited "perception" publishing
global/stereo/fruits in base_link, and an arm/pick action server) are deliberately simple: this tests
the node's wiring (topics, frames, services, action, latched outputs), not the simulator.
"""

from __future__ import annotations

import json
import math
import time

import numpy as np
import pytest
from rosgraph import wait_for

FRUITS = {  # map positions (m), ripe?
    "f0": (np.array([0.50, -0.42, 0.65]), True),
    "f1": (np.array([0.80, 0.40, 0.90]), True),
    "f2": (np.array([0.60, -0.40, 0.95]), False),
}


class StandIns:
    def __init__(self, node) -> None:  # noqa: ANN001
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry, Path
        from picker_common import qos
        from picker_interfaces.action import Pick
        from picker_interfaces.msg import FruitArray
        from rclpy.action import ActionServer
        from sensor_msgs.msg import JointState
        from std_msgs.msg import String
        from trajectory_msgs.msg import JointTrajectory

        self.node = node
        self.x, self.y, self.yaw = -1.1, 0.0, 0.0
        self.v = self.w = 0.0
        self.lift, self.lift_target = 0.4, 0.4
        self.t_last = time.monotonic()
        self.picked: set[str] = set()
        self.goals: list[str] = []
        self.status: list[dict] = []
        self.paths: list = []
        self.max_v = 0.0
        self._Odometry, self._JointState, self._FruitArray = Odometry, JointState, FruitArray
        self._odom = node.create_publisher(Odometry, "odom", qos.STATE)
        self._js = node.create_publisher(JointState, "joint_states", qos.STATE)
        self._fruits = node.create_publisher(FruitArray, "global/stereo/fruits", qos.STATE)
        node.create_subscription(TwistStamped, "cmd_vel", self._on_cmd, qos.COMMAND)
        node.create_subscription(JointTrajectory, "arm_controller/joint_trajectory", self._on_traj,
                                 qos.COMMAND)
        node.create_subscription(String, "planner/status", lambda m: self.status.append(json.loads(m.data)),
                                 qos.STATE)
        node.create_subscription(Path, "planner/path", self.paths.append, qos.LATCHED)
        self.tracks: list[dict] = []
        node.create_subscription(String, "planner/tracks", lambda m: self.tracks.append(json.loads(m.data)),
                                 qos.LATCHED)
        self.server = ActionServer(node, Pick, "arm/pick", execute_callback=self._execute)
        self._Pick = Pick
        node.create_timer(0.02, self._tick)
        node.create_timer(0.2, self._perceive)

    def _on_cmd(self, msg) -> None:  # noqa: ANN001
        self.v, self.w = msg.twist.linear.x, msg.twist.angular.z
        self.max_v = max(self.max_v, abs(self.v))

    def _on_traj(self, msg) -> None:  # noqa: ANN001
        assert list(msg.joint_names) == ["lift_joint"]
        self.lift_target = msg.points[-1].positions[0]

    def _tick(self) -> None:
        now = time.monotonic()
        dt, self.t_last = now - self.t_last, now
        self.x += self.v * math.cos(self.yaw) * dt
        self.y += self.v * math.sin(self.yaw) * dt
        self.yaw += self.w * dt
        self.lift += max(-0.5 * dt, min(0.5 * dt, self.lift_target - self.lift))
        stamp = self.node.get_clock().now().to_msg()
        od = self._Odometry()
        od.header.stamp, od.header.frame_id, od.child_frame_id = stamp, "odom", "base_link"
        od.pose.pose.position.x, od.pose.pose.position.y = self.x, self.y
        q = od.pose.pose.orientation
        q.z, q.w = math.sin(self.yaw / 2), math.cos(self.yaw / 2)
        self._odom.publish(od)
        js = self._JointState(name=["lift_joint"], position=[self.lift])
        js.header.stamp = stamp
        self._js.publish(js)

    def base(self, p: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = p[:2] - [self.x, self.y]
        return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], p[2]])

    def _perceive(self) -> None:
        from picker_interfaces.msg import Fruit

        msg = self._FruitArray()
        msg.header.stamp = self.node.get_clock().now().to_msg()
        msg.header.frame_id = "base_link"
        cam = np.array([0.20, 0.0, 0.15 + self.lift])
        for fid, (p, ripe) in FRUITS.items():
            if fid in self.picked:
                continue
            b = self.base(p)
            rel = b - cam
            if rel[0] < 0.3 or abs(rel[1]) > 0.53 * rel[0] or abs(rel[2]) > 0.30 * rel[0]:
                continue
            f = Fruit(id=f"det_{fid}", stage=Fruit.RIPE if ripe else Fruit.UNRIPE, confidence=0.9,
                      ripeness=0.9 if ripe else 0.1, diameter=0.07, source="stereo")
            f.position.x, f.position.y, f.position.z = (float(v) for v in b)
            msg.fruits.append(f)
        self._fruits.publish(msg)

    def _execute(self, handle):  # noqa: ANN001, ANN202
        target = handle.request.target
        assert handle.request.header.frame_id == "base_link"
        self.goals.append(target.id)
        pb = np.array([target.position.x, target.position.y, target.position.z])
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        pm = np.array([self.x + c * pb[0] - s * pb[1], self.y + s * pb[0] + c * pb[1], pb[2]])
        fid, (p, ripe) = min(FRUITS.items(), key=lambda kv: np.linalg.norm(kv[1][0] - pm))
        res = self._Pick.Result()
        b = self.base(p)
        if np.linalg.norm(p - pm) < 0.03 and abs(b[0]) <= 0.21 and fid not in self.picked:
            assert ripe, "an unripe fruit was sent"
            self.picked.add(fid)
            res.success, res.code, res.message = True, self._Pick.Goal.OK, f"picked {fid}"
        else:
            res.success, res.code, res.message = False, self._Pick.Goal.LOST_TARGET, "nothing there"
        handle.succeed()
        return res


@pytest.mark.timeout(150)
def test_chassis_planner_harvests_stand_in_aisle(node, launch) -> None:
    from std_srvs.srv import Trigger

    world = StandIns(node)
    proc = launch("picker_planning", "chassis_planner",
                  "-p", "aisle_x_range:=[-1.1, 1.6]", "-p", "survey_lifts:=[0.35, 0.8]")
    wait_for(lambda: bool(world.status) and bool(world.paths), 30.0, node,
             "planner/status and latched planner/path")
    assert world.status[-1]["phase"] == "idle"
    assert len(world.paths[-1].poses) >= 2 and world.paths[-1].header.frame_id == "map"
    start = node.create_client(Trigger, "planner/start")
    wait_for(start.service_is_ready, 20.0, node, "planner/start")
    fut = start.call_async(Trigger.Request())
    wait_for(fut.done, 10.0, node, "planner/start response")
    assert fut.result().success, fut.result().message
    wait_for(lambda: world.status and world.status[-1]["phase"] == "done", 110.0, node, "harvest done")
    assert world.picked == {"f0", "f1"}
    assert len(world.goals) == 2
    st = world.status[-1]
    assert st["picked"] == 2 and st["failed"] == 0 and st["unripe_seen"] == 1
    assert world.max_v <= 0.5 + 1e-9
    assert abs(world.x - 1.6) < 0.01  # drove to the aisle end
    # The latched track table: both ripe fruit picked, the unripe one pending with its reason.
    wait_for(lambda: bool(world.tracks) and len(world.tracks[-1]["tracks"]) >= 3, 10.0, node, "planner/tracks")
    rows = world.tracks[-1]["tracks"]
    assert sorted(t["status"] for t in rows) == ["pending", "picked", "picked"], rows
    assert next(t for t in rows if t["status"] == "pending")["why_not"].startswith("stage unripe")
    assert proc.alive(), proc.output()
