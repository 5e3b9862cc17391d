"""Malformed messages of the right type, seeded: what the fault benchmark's fuzzing phase publishes.

`Fuzzer(seed).message(kind, now_s)` builds one message of `kind` (a key of KINDS: the command topics the
simulator subscribes, the planner's fruit arrays and arm reports) whose content is drawn from the ways an
input goes wrong: NaN/inf and huge fields, empty, short and oversized arrays, wrong and garbage frames,
unknown or repeated joint names, stages and sizes no camera gives, non-increasing times, and stamps from long
ago, the future or before the previous message (out of order). Well-formed messages are mixed in (about one
in eight) so a stream also holds commands an actuator would execute.
Tests: tests/unit/test_fuzz_commands.py, tests/unit/test_fuzz_planner.py.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import TwistStamped
from picker_core.robot_config import JOINT_NAMES
from picker_interfaces.msg import Fruit, FruitArray, ServoState
from std_msgs.msg import Float64, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

BAD_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 1e9, -1e9, 5e-324, -0.0)
FRAMES = ("", "base_link", "map", "odom", "tool_link", "\x00", "base_link\n", "x" * 4096)
OVERSIZED = 20_000  # elements of an oversized array
WELL_FORMED_SHARE = 0.125


class Fuzzer:
    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self._last_stamp_s = 0.0
        self.sent: dict[str, int] = {}

    # ---- values -----------------------------------------------------------------------------------
    def number(self, lo: float = -1.0, hi: float = 1.0) -> float:
        """A bad float, or a plausible one in [lo, hi]."""
        if self.rng.random() < 0.5:
            return float(BAD_FLOATS[self.rng.integers(len(BAD_FLOATS))])
        return float(self.rng.uniform(lo, hi))

    def numbers(self, n: int, lo: float = -1.0, hi: float = 1.0) -> list[float]:
        """`n` floats, each bad or plausible as in `number`."""
        good = self.rng.uniform(lo, hi, n)
        bad = np.asarray(BAD_FLOATS)[self.rng.integers(len(BAD_FLOATS), size=n)]
        return np.where(self.rng.random(n) < 0.5, bad, good).tolist()

    def length(self, right: int) -> int:
        """An array length: empty, short, right, one too many or oversized."""
        return int(self.rng.choice([0, max(right - 1, 0), right, right + 1, OVERSIZED, 1]))

    def frame(self) -> str:
        return str(FRAMES[self.rng.integers(len(FRAMES))])

    def stamp(self, now_s: float) -> Time:
        """Zero (unstamped), now, long ago, far ahead, or before the previous stamp given."""
        choice = self.rng.integers(5)
        t = (0.0, now_s, now_s - 1e4, now_s + 1e6, self._last_stamp_s - 1.0)[choice]
        t = float(min(max(t, 1e-3 if choice else 0.0), 2.0**31 - 2))  # only choice 0 is unstamped
        self._last_stamp_s = max(self._last_stamp_s, t)
        sec = int(t)
        return Time(sec=sec, nanosec=min(int((t - sec) * 1e9), 999_999_999))

    def well_formed(self) -> bool:
        return bool(self.rng.random() < WELL_FORMED_SHARE)

    # ---- messages ---------------------------------------------------------------------------------
    def cmd_vel(self, now_s: float) -> TwistStamped:
        msg = TwistStamped()
        ok = self.well_formed()
        msg.header.stamp = Time() if ok else self.stamp(now_s)
        msg.header.frame_id = "base_link" if ok else self.frame()
        vals = self.rng.uniform(-0.3, 0.3, 6).tolist() if ok else self.numbers(6, -2.0, 2.0)
        t = msg.twist
        t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = vals
        return msg

    def arm_velocity(self, now_s: float) -> Float64MultiArray:
        if self.well_formed():
            return Float64MultiArray(data=[float(v) for v in self.rng.uniform(-0.2, 0.2, 5)])
        return Float64MultiArray(data=self.numbers(self.length(5), -3.0, 3.0))

    def trajectory(self, now_s: float) -> JointTrajectory:
        msg = JointTrajectory()
        if self.well_formed():
            msg.joint_names = list(JOINT_NAMES)
            msg.points = [JointTrajectoryPoint(positions=[0.3, 0.0, 0.0, 0.0, 0.0],
                                               time_from_start=Duration(sec=1))]
            return msg
        msg.header.stamp = self.stamp(now_s)
        names = list(JOINT_NAMES) + ["tail_joint", "", "lift_joint"]
        msg.joint_names = [names[i] for i in self.rng.integers(len(names), size=self.length(5) % 64)]
        n_points = int(self.rng.choice([0, 1, 2, 3, 100]))
        secs = self.rng.choice([0, 1, -1, 3, 2**31 - 1], size=n_points).tolist()
        nsecs = self.rng.integers(0, 999_999_999, size=n_points).tolist()
        sizes = [self.length(len(msg.joint_names)) % 64 for _ in range(min(n_points, 4))]
        rows = [self.numbers(n, -4.0, 4.0) for n in sizes]  # a long trajectory repeats its last rows
        msg.points = [JointTrajectoryPoint(positions=rows[min(i, 3)], time_from_start=Duration(sec=sec, nanosec=ns))
                      for i, (sec, ns) in enumerate(zip(secs, nsecs))]
        return msg

    def gripper(self, now_s: float) -> Float64:
        return Float64(data=float(self.rng.uniform(0.0, 1.0)) if self.well_formed() else self.number(-1.0, 2.0))

    def fruits(self, now_s: float) -> FruitArray:
        """A fruit array: NaN/inf or absurd positions, stages and sizes no camera gives, empty or huge."""
        msg = FruitArray()
        msg.header.stamp = Time() if self.well_formed() else self.stamp(now_s)
        msg.header.frame_id = "base_link" if self.rng.random() < 0.5 else self.frame()
        n = int(self.rng.choice([0, 1, 3, 12, 300]))  # 300: more than any camera view holds
        pos = np.column_stack([self.numbers(n, 0.3, 2.5), self.numbers(n, -0.6, 0.6), self.numbers(n, 0.3, 1.6)])
        f32 = np.asarray([math.nan, math.inf, -math.inf, 3e38, -3e38, -1.0, 0.0, 7.0])  # float32 fields
        good = self.rng.uniform([0.05, 0.0, 0.3], [0.09, 1.0, 1.0], (n, 3))
        vals = np.where(self.rng.random((n, 3)) < 0.5, f32[self.rng.integers(len(f32), size=(n, 3))], good).tolist()
        stages = self.rng.choice([0, 1, 2, 3, 255], size=n).tolist()
        source = self.frame()[:16]
        for k, (p, (d, r, c), st) in enumerate(zip(pos.tolist(), vals, stages)):
            f = Fruit(id=f"fuzz_{k}", source=source, diameter=d, ripeness=r, confidence=c, stage=st)
            f.position.x, f.position.y, f.position.z = p
            msg.fruits.append(f)
        return msg

    def servo_state(self, now_s: float) -> ServoState:
        """An arm report: phases the arm never says, garbage fruit ids, arrays of any length."""
        msg = ServoState()
        msg.header.stamp = self.stamp(now_s)
        msg.phase = str(self.rng.choice(["idle", "store", "", "STORE", "idle\x00", "x" * 2000, "recover_store"]))
        msg.fruit_id = str(self.rng.choice(["", "stereo_0", "\x00" * 8, "y" * 5000]))
        msg.e_omega = self.numbers(self.length(3), -4.0, 4.0)
        msg.joint_velocity = self.numbers(self.length(5), -3.0, 3.0)
        msg.pixel_error = self.number(0.0, 300.0)
        return msg

    def message(self, kind: str, now_s: float) -> Any:
        """One message of `kind` (a KINDS key), stamps relative to `now_s` (the receiver's clock, s)."""
        self.sent[kind] = self.sent.get(kind, 0) + 1
        return KINDS[kind][1](self, now_s)


# kind -> (topic, builder)
KINDS: dict[str, tuple[str, Callable[[Fuzzer, float], Any]]] = {
    "cmd_vel": ("cmd_vel", Fuzzer.cmd_vel),
    "arm_velocity": ("arm_controller/commands", Fuzzer.arm_velocity),
    "trajectory": ("arm_controller/joint_trajectory", Fuzzer.trajectory),
    "gripper": ("gripper/command", Fuzzer.gripper),
    "fruits": ("global/stereo/fruits", Fuzzer.fruits),
    "servo_state": ("arm/servo_state", Fuzzer.servo_state),
}
COMMAND_KINDS = ("arm_velocity", "cmd_vel", "gripper", "trajectory")  # what the simulator executes
