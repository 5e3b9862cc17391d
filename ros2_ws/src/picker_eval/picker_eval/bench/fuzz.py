"""Malformed messages of the right type, seeded: what the fault benchmark's fuzzing phase publishes.

`Fuzzer(seed).message(kind, now_s)` builds one message of `kind` (a key of KINDS: the command topics the
simulator subscribes, the planner's fruit arrays and arm reports) whose content is drawn from the ways an
input goes wrong: NaN/inf and huge fields, empty, short and oversized arrays, wrong and garbage frames,
unknown or repeated joint names, stages and sizes no camera gives, non-increasing times, and stamps from long
ago, the future or before the previous message (out of order); images of a wrong encoding or size and camera
models with NaN or singular intrinsics. Well-formed messages are mixed in (about one in eight) so a stream
also holds commands an actuator would execute.
`strict=True` (the live benchmark, which fuzzes a running harvest) makes every message one its receiver must
drop: each carries a non-finite value, a wrong size or an unknown phase, never a well-formed or merely huge
(clamped, hence executed) command, nor an empty trajectory (a cancel) or an empty fruit array.
Tests: tests/unit/test_fuzz_commands.py, tests/unit/test_fuzz_planner.py, tests/unit/test_fuzz_strict.py.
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
from sensor_msgs.msg import CameraInfo, Image
from std_msgs.msg import Float64, Float64MultiArray
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

BAD_FLOATS = (math.nan, math.inf, -math.inf, 1e308, -1e308, 1e9, -1e9, 5e-324, -0.0)
FRAMES = ("", "base_link", "map", "odom", "tool_link", "\x00", "base_link\n", "x" * 4096)
OVERSIZED = 20_000  # elements of an oversized array
WELL_FORMED_SHARE = 0.125
NON_FINITE = (math.nan, math.inf, -math.inf)
UNKNOWN_PHASES = ("STORE", "idle\x00", "x" * 2000, "recover_storex", "pick ")
ENCODINGS = ("rgb8", "bgr8", "mono8", "32FC1", "", "rgb8\x00", "yuv422")


class Fuzzer:
    def __init__(self, seed: int, strict: bool = False) -> None:
        self.rng = np.random.default_rng(seed)
        self.strict = strict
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
        return not self.strict and bool(self.rng.random() < WELL_FORMED_SHARE)

    def non_finite(self) -> float:
        return float(NON_FINITE[self.rng.integers(len(NON_FINITE))])

    def _spoil(self, values: list[float]) -> list[float]:
        """Strict mode: `values` with one entry non-finite unless one already is (an empty list stays)."""
        if self.strict and values and all(math.isfinite(v) for v in values):
            values[int(self.rng.integers(len(values)))] = self.non_finite()
        return values

    # ---- messages ---------------------------------------------------------------------------------
    def cmd_vel(self, now_s: float) -> TwistStamped:
        msg = TwistStamped()
        ok = self.well_formed()
        msg.header.stamp = Time() if ok else self.stamp(now_s)
        msg.header.frame_id = "base_link" if ok else self.frame()
        vals = self.rng.uniform(-0.3, 0.3, 6).tolist() if ok else self._spoil(self.numbers(6, -2.0, 2.0))
        t = msg.twist
        t.linear.x, t.linear.y, t.linear.z, t.angular.x, t.angular.y, t.angular.z = vals
        return msg

    def arm_velocity(self, now_s: float) -> Float64MultiArray:
        if self.well_formed():
            return Float64MultiArray(data=[float(v) for v in self.rng.uniform(-0.2, 0.2, 5)])
        data = self.numbers(self.length(5), -3.0, 3.0)
        return Float64MultiArray(data=self._spoil(data) if len(data) == 5 else data)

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
        n_points = int(self.rng.choice([1, 2, 3, 100] if self.strict else [0, 1, 2, 3, 100]))  # 0: a cancel
        secs = self.rng.choice([0, 1, -1, 3, 2**31 - 1], size=n_points).tolist()
        nsecs = self.rng.integers(0, 999_999_999, size=n_points).tolist()
        sizes = [self.length(len(msg.joint_names)) % 64 for _ in range(min(n_points, 4))]
        rows = [self.numbers(n, -4.0, 4.0) for n in sizes]  # a long trajectory repeats its last rows
        if rows:
            rows[0] = self._spoil(rows[0])
        msg.points = [JointTrajectoryPoint(positions=rows[min(i, 3)], time_from_start=Duration(sec=sec, nanosec=ns))
                      for i, (sec, ns) in enumerate(zip(secs, nsecs))]
        return msg

    def gripper(self, now_s: float) -> Float64:
        if self.strict:
            return Float64(data=self.non_finite())
        return Float64(data=float(self.rng.uniform(0.0, 1.0)) if self.well_formed() else self.number(-1.0, 2.0))

    def fruits(self, now_s: float) -> FruitArray:
        """A fruit array: NaN/inf or absurd positions, stages and sizes no camera gives, empty or huge."""
        msg = FruitArray()
        msg.header.stamp = Time() if self.well_formed() else self.stamp(now_s)
        msg.header.frame_id = "base_link" if self.rng.random() < 0.5 else self.frame()
        n = int(self.rng.choice([1, 3, 12, 300] if self.strict else [0, 1, 3, 12, 300]))  # 300: > any view
        pos = np.column_stack([self.numbers(n, 0.3, 2.5), self.numbers(n, -0.6, 0.6), self.numbers(n, 0.3, 1.6)])
        f32 = np.asarray([math.nan, math.inf, -math.inf, 3e38, -3e38, -1.0, 0.0, 7.0])  # float32 fields
        good = self.rng.uniform([0.05, 0.0, 0.3], [0.09, 1.0, 1.0], (n, 3))
        vals = np.where(self.rng.random((n, 3)) < 0.5, f32[self.rng.integers(len(f32), size=(n, 3))], good).tolist()
        stages = self.rng.choice([0, 1, 2, 3, 255], size=n).tolist()
        source = self.frame()[:16]
        for k, (p, (d, r, c), st) in enumerate(zip(pos.tolist(), vals, stages)):
            if self.strict and all(math.isfinite(v) for v in (*p, d)):
                d = self.non_finite()
            f = Fruit(id=f"fuzz_{k}", source=source, diameter=d, ripeness=r, confidence=c, stage=st)
            f.position.x, f.position.y, f.position.z = p
            msg.fruits.append(f)
        return msg

    def servo_state(self, now_s: float) -> ServoState:
        """An arm report: phases the arm never says, garbage fruit ids, arrays of any length."""
        msg = ServoState()
        msg.header.stamp = self.stamp(now_s)
        phases = UNKNOWN_PHASES if self.strict else ("idle", "store", "", "STORE", "idle\x00", "x" * 2000,
                                                     "recover_store")
        msg.phase = phases[int(self.rng.integers(len(phases)))]  # not rng.choice: numpy drops trailing NULs
        ids = ("", "fuzz_0", "\x00" * 8, "y" * 5000) if self.strict else ("", "stereo_0", "\x00" * 8, "y" * 5000)
        msg.fruit_id = ids[int(self.rng.integers(len(ids)))]
        msg.e_omega = self.numbers(self.length(3), -4.0, 4.0)
        msg.joint_velocity = self.numbers(self.length(5), -3.0, 3.0)
        msg.pixel_error = self.number(0.0, 300.0)
        return msg

    def image(self, now_s: float) -> Image:
        """An image whose bytes do not fit its size, encoding or step (or whose encoding no node reads)."""
        msg = Image()
        msg.header.stamp = self.stamp(now_s)
        msg.header.frame_id = self.frame()[:64]
        msg.encoding = str(ENCODINGS[self.rng.integers(len(ENCODINGS))])
        msg.height, msg.width = (int(v) for v in self.rng.choice([0, 1, 48, 480, 100_000], size=2))
        bpp = 4 if msg.encoding == "32FC1" else 1 if msg.encoding == "mono8" else 3
        msg.step = int(self.rng.choice([0, msg.width * bpp, msg.width * bpp + 1, 2**31 - 1]))
        right = msg.step * msg.height
        size = int(self.rng.choice([0, 7, 64 * 48 * 3, 48 * 48 * 3]))
        if self.strict and size == right and msg.encoding in ("rgb8", "bgr8", "mono8", "32FC1"):
            size += 1  # a whole, readable image would be a spoof, not a malformed one
        msg.data = bytes(self.rng.integers(0, 256, size, dtype=np.uint8))
        return msg

    def camera_info(self, now_s: float) -> CameraInfo:
        """A camera model with NaN/inf or zero intrinsics, a wrong-length distortion, a zero size."""
        msg = CameraInfo()
        msg.header.stamp = self.stamp(now_s)
        msg.header.frame_id = self.frame()[:64]
        msg.height, msg.width = (int(v) for v in self.rng.choice([0, 1, 480, 720, 1 << 20], size=2))
        models = ("plumb_bob", "", "rational_polynomial", "fisheye\x00")
        msg.distortion_model = models[int(self.rng.integers(len(models)))]
        msg.d = self.numbers(int(self.rng.choice([0, 1, 5, 8, 500])), -1.0, 1.0)
        k = self.numbers(9, 0.0, 1000.0)
        if self.rng.random() < 0.3:
            k = [0.0] * 9  # singular
        msg.k = self._spoil(k) if k[0] != 0.0 else k
        msg.p = self._spoil(self.numbers(12, 0.0, 1000.0))  # P is the model a node builds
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
    "stereo_image": ("stereo/left/image_raw", Fuzzer.image),
    "stereo_info": ("stereo/right/camera_info", Fuzzer.camera_info),
    "hand_image": ("hand_camera/image_raw", Fuzzer.image),
    "hand_info": ("hand_camera/camera_info", Fuzzer.camera_info),
}
COMMAND_KINDS = ("arm_velocity", "cmd_vel", "gripper", "trajectory")  # what the simulator executes
