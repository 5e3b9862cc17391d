"""What the sim_bridge node does, without ROS: commands in, physics paced, what to publish when.

The node converts each message to plain values once and calls SimBridgeCore; the core checks and clamps
commands (bridge.py), steps the World at the real-time factor, runs the watchdogs, and tells the node per
tick which streams are due (TickPlan). Warnings to log and events to publish come back as Notices. Times:
"sim" from World.time_s, "wall" from the caller's monotonic clock (seconds). Held by
tests/unit/test_world_bridge.py (the pure pieces) and tests/graph/test_sim_bridge.py (the node).
"""

from __future__ import annotations

import math
import statistics
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from picker_core.params import ParameterError
from picker_core.robot_config import FINGER_JOINT_NAMES, JOINT_NAMES, RobotConfigError
from picker_core.transforms import matrix_to_quaternion

from picker_world.bridge import (
    CommandRejected,
    Pacer,
    RateGate,
    Throttle,
    TrajectoryPlan,
    Watchdog,
    clamp_report,
    finite_vector,
    plan_trajectory,
)
from picker_world.bridge_params import SimBridgeParams, parse_overrides
from picker_world.world import World

# (camera key, ((world camera name, topic namespace), ...)): the stereo pair is rendered together.
CAMERA_GROUPS: tuple[tuple[str, tuple[tuple[str, str], ...]], ...] = (
    ("stereo", (("stereo_left", "stereo/left"), ("stereo_right", "stereo/right"))),
    ("fixed_camera", (("fixed_camera", "fixed_camera"),)),
    ("hand_camera", (("hand_camera", "hand_camera"),)),
)
CAPTURE_KEYS = ("stereo", "fixed_camera")  # cameras with a capture (Trigger) service
# Catch-up per tick, bounded to about one odom period (25 ms of sim: 6 steps at 240 Hz): after a slow tick
# (a render, a busy CPU) the debt is worked off over several ticks, with commands read and odom sent in
# between, instead of moving the robot for up to the pacer's max_lag_s (0.25 s) on a stale cmd_vel at once.
MAX_CATCH_UP_PER_TICK_S = 0.025
THROTTLE_PERIOD_S = 2.0  # wall seconds between two warnings of one kind
RENDER_SAMPLES = 30  # render times kept per camera group for the diagnostics median
STEPS_WINDOW = 400  # ticks kept for the achieved physics rate
DIAG_WINDOW_S = 3.0  # wall seconds over which the achieved physics rate is measured
RTF_WARN_FRACTION = 0.9  # diagnostics WARN below this fraction of the target real-time factor
HOLONOMIC = (1, 2, 3, 4)  # cmd_vel components (linear y, z, angular x, y) a differential chassis ignores


@dataclass(frozen=True)
class Notice:
    """A warning for the node's log and/or an event (kind, fruit_id, detail) for sim/events."""

    warning: str | None = None
    event: tuple[str, str, str] | None = None


@dataclass(frozen=True)
class TickPlan:
    """What is due at this tick. cameras: key -> "frame" (render + camera_info), "info" (camera_info only)."""

    joint_states: bool
    tf: bool
    beam: bool
    fruits: bool
    cameras: dict[str, str] = field(default_factory=dict)
    diagnostics: bool = False


@dataclass(frozen=True)
class Diagnostics:
    warn: bool
    message: str
    values: dict[str, object]


def yaw_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of a rotation by yaw (rad) about z."""
    c, s = math.cos(yaw), math.sin(yaw)
    q = matrix_to_quaternion(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]]))
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def stamp_parts(t_s: float) -> tuple[int, int]:
    """(sec, nanosec) of a time in seconds; nanosec in [0, 1e9) also when the fraction rounds up."""
    total_ns = int(round(t_s * 1e9))
    return total_ns // 1_000_000_000, total_ns % 1_000_000_000


def with_realism(overrides: dict | None, profile: str) -> dict | None:
    """The scenario overrides with the `realism` parameter's profile under the overrides' own dials."""
    if not profile:
        return overrides
    out = dict(overrides or {})
    dials = out.get("realism")
    out["realism"] = {**dials, "profile": profile} if isinstance(dials, dict) else profile
    return out


class SimBridgeCore:
    """The bridge's state: the world, command watchdogs, the trajectory being followed, pacing and rates."""

    def __init__(self, cfg: SimBridgeParams) -> None:
        self.cfg = c = cfg
        overrides = with_realism(parse_overrides(c.scenario_overrides), c.realism)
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
        self.paused = c.start_paused
        chunk = max(1, int(math.ceil(c.physics_rate_hz / c.clock_rate_hz)))
        self.pacer = Pacer(c.rtf, w.time_step, free_run_chunk=chunk)
        self.max_steps_per_tick = max(1, round(MAX_CATCH_UP_PER_TICK_S / w.time_step))
        self.cmd_vel_dog = Watchdog(c.cmd_vel_timeout_s)
        self.arm_dog = Watchdog(c.arm_command_timeout_s)
        self.throttle = Throttle(THROTTLE_PERIOD_S)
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
        self.render_ms: dict[str, deque[float]] = {k: deque(maxlen=RENDER_SAMPLES) for k, _ in CAMERA_GROUPS}
        self.hand_camera_enabled = False
        self.steps_window: deque[tuple[float, int]] = deque(maxlen=STEPS_WINDOW)
        self.capture_requested: dict[str, bool] = {k: False for k in CAPTURE_KEYS}

    # ---- commands ----------------------------------------------------------------------------------

    def _reject(self, what: str, exc: Exception, wall: float) -> list[Notice]:
        reason = exc.reason if isinstance(exc, CommandRejected) else "invalid"
        key = f"{what}:{reason}"
        if not self.throttle.allow(key, wall):
            return []
        n = self.throttle.suppressed.pop(key, 0)
        more = f" ({n} more since the last warning)" if n else ""
        return [Notice(f"rejected {what}: {exc}; actuators hold{more}", ("command_rejected", "", f"{what}: {exc}"))]

    def _clamped(self, what: str, names: list[str], wall: float) -> list[Notice]:
        if names and self.throttle.allow(f"{what}:clamped", wall):
            return [Notice(f"{what}: clamped to the limits: {', '.join(names)}")]
        return []

    def cmd_vel(self, twist: Sequence[float], wall: float) -> list[Notice]:
        """twist = (linear x, y, z, angular x, y, z) in base_link (m/s, rad/s)."""
        try:
            v = finite_vector(twist, 6, "cmd_vel")
        except CommandRejected as exc:
            return self._reject("cmd_vel", exc, wall)
        out = []
        if np.any(v[list(HOLONOMIC)] != 0.0) and self.throttle.allow("cmd_vel:holonomic", wall):
            out.append(Notice("cmd_vel: the chassis is differential; only linear.x and angular.z are used"))
        vx, wz = self.world.set_base_twist(float(v[0]), float(v[5]))
        out += self._clamped(
            "cmd_vel", [n for n, a, b in (("linear.x", v[0], vx), ("angular.z", v[5], wz)) if a != b], wall
        )
        self.cmd_vel_dog.feed(self.world.time_s)
        return out

    def arm_velocity(self, data: Sequence[float], wall: float) -> list[Notice]:
        """Joint velocities in JOINT_NAMES order (m/s, rad/s); cancels a trajectory."""
        w = self.world
        try:
            qd = finite_vector(data, len(JOINT_NAMES), "arm_controller/commands")
        except CommandRejected as exc:
            return self._reject("arm_controller/commands", exc, wall)
        lim = w.joint_speed_limits
        qd, clamped = clamp_report(qd, -lim, lim, JOINT_NAMES)
        out = self._clamped("arm_controller/commands", clamped, wall)
        self.plan = None
        w.command_joint_velocities(qd)
        self.arm_dog.feed(w.time_s)
        return out

    def trajectory(
        self, names: Sequence[str], times_s: Sequence[float], positions: Sequence[Sequence[float]], wall: float
    ) -> list[Notice]:
        """A joint trajectory (time_from_start per point, s); no points: cancel and hold the arm."""
        w = self.world
        if not times_s:
            self.plan = None
            w.hold_arm()
            return []
        try:
            plan, clamped = plan_trajectory(
                names, times_s, positions, w.joint_positions(), w.time_s, w.joint_lower, w.joint_upper
            )
        except CommandRejected as exc:
            return self._reject("arm_controller/joint_trajectory", exc, wall)
        out = self._clamped("arm_controller/joint_trajectory", clamped, wall)
        self.plan = plan
        self.arm_dog.reset()  # trajectories are not watched: they end by themselves
        w.command_joint_positions(plan.sample(w.time_s))
        return out

    def gripper(self, closure: float, wall: float) -> list[Notice]:
        """0 open .. 1 closed."""
        try:
            v = finite_vector([closure], 1, "gripper/command")
        except CommandRejected as exc:
            return self._reject("gripper/command", exc, wall)
        applied = self.world.command_gripper(float(v[0]))
        return self._clamped("gripper/command", ["closure"] if applied != float(v[0]) else [], wall)

    # ---- services ----------------------------------------------------------------------------------

    def reset(self, wall: float) -> str:
        """Back to the scenario's start (sim time 0); pending world events are dropped."""
        self.world.reset()
        self.plan = None
        self.cmd_vel_dog.reset()
        self.arm_dog.reset()
        for g in [*self.gates.values(), self.clock_gate]:
            g.reset()
        self.pacer.anchor(wall, self.world.time_s)
        self.world.events()
        return f"scenario {self.cfg.scenario!r} reset, sim time 0"

    def pause(self, paused: bool, wall: float) -> str:
        was = self.paused
        self.paused = bool(paused)
        if was and not self.paused:
            self.pacer.anchor(wall, self.world.time_s)
        return "paused" if self.paused else "running"

    def capture(self, key: str) -> str:
        self.capture_requested[key] = True
        return f"{key}: a frame at the next tick"

    def enable_hand_camera(self, enabled: bool) -> str:
        self.hand_camera_enabled = bool(enabled)
        state = "enabled" if self.hand_camera_enabled else "disabled"
        if not self.cfg.hand_camera_on_demand:
            state += " (hand_camera_on_demand is false: it renders whenever subscribed)"
        return f"hand camera {state}"

    # ---- the loop ----------------------------------------------------------------------------------

    def advance(self, wall: float, on_clock: Callable[[float], None]) -> list[Notice]:
        """Run the physics steps due now (at most max_steps_per_tick); on_clock(sim time) at the /clock
        rate, also within a catch-up; then the watchdogs. Nothing while paused."""
        if self.paused:
            return []
        w = self.world
        n = min(self.pacer.steps_due(wall, w.time_s), self.max_steps_per_tick)
        for _ in range(n):
            if self.plan is not None:
                w.command_joint_positions(self.plan.sample(w.time_s))
            w.step()
            if self.clock_gate.due(w.time_s):
                on_clock(w.time_s)
        self.steps_window.append((wall, n))
        self.pacer.record(wall, w.time_s)
        return self._check_watchdogs(wall)

    def _check_watchdogs(self, wall: float) -> list[Notice]:
        w, out = self.world, []
        if self.cmd_vel_dog.check(w.time_s):
            w.set_base_twist(0.0, 0.0)
            out.append(self._watchdog(f"cmd_vel older than {self.cmd_vel_dog.timeout_s} s: chassis stopped", wall))
        if self.arm_dog.check(w.time_s):
            w.hold_arm()
            out.append(
                self._watchdog(f"arm_controller/commands older than {self.arm_dog.timeout_s} s: arm held", wall)
            )
        return out

    def _watchdog(self, text: str, wall: float) -> Notice:
        warning = f"watchdog: {text}" if self.throttle.allow(f"watchdog:{text}", wall) else None
        return Notice(warning, ("watchdog", "", text))

    def hand_camera_idle(self) -> bool:
        """The hand camera is on demand and not enabled: camera_info only."""
        return self.cfg.hand_camera_on_demand and not self.hand_camera_enabled

    def tick_plan(self, now: float, wall: float) -> TickPlan:
        """The streams due at sim time `now` (diagnostics at wall time `wall`); consumes capture requests."""
        g, c = self.gates, self.cfg
        joint_states = g["joint_states"].due(now)
        cam_due = {key: g[key].due(now) for key, _ in CAMERA_GROUPS}
        idle = {"hand_camera"} if self.hand_camera_idle() else set()
        if c.global_cameras_on_demand:
            idle |= set(self.capture_requested)  # these render on requests only
        rendering = any(d for k, d in cam_due.items() if k not in idle) or any(self.capture_requested.values())
        tf = g["tf"].due(now) or rendering  # also at every image tick: lookups at image stamps are exact
        beam = g["photoelectric"].due(now)
        fruits = g["fruits"].due(now)
        cameras: dict[str, str] = {}
        for key, due in cam_due.items():
            on_demand = c.global_cameras_on_demand and key in self.capture_requested
            if self.capture_requested.get(key, False):
                self.capture_requested[key] = False
                cameras[key] = "frame"
            elif due and on_demand:
                cameras[key] = "info"  # models keep flowing between captures
            elif due:
                cameras[key] = "frame"
        return TickPlan(joint_states, tf, beam, fruits, cameras, self.diag_gate.due(wall))

    # ---- what is published -------------------------------------------------------------------------

    def joint_state(self) -> tuple[list[str], list[float], list[float]]:
        """(names, positions, velocities): the arm joints (as the encoders read them), then the fingers."""
        w = self.world
        positions = [*(float(v) for v in w.measured_joint_positions()), *w.finger_positions()]
        velocities = [*(float(v) for v in w.joint_velocities()), *w.finger_velocities()]
        return [*JOINT_NAMES, *FINGER_JOINT_NAMES], positions, velocities

    def beam_range(self) -> tuple[float, float]:
        """(trigger distance (m), range): REP 117 fixed-distance, -inf = blocked, +inf = clear."""
        d = self.world.robot_config.gripper.beam_trigger_distance
        return d, -math.inf if self.world.photoelectric_blocked() else math.inf

    def render(self, key: str, camera: str) -> np.ndarray:
        """Render one camera of group `key`, recording the time it took (ms, wall) for the diagnostics."""
        t0 = time.perf_counter()
        rgb = self.world.render(camera).rgb
        self.render_ms[key].append((time.perf_counter() - t0) * 1e3)
        return rgb

    def diagnostics(self) -> Diagnostics:
        rtf = self.pacer.achieved_rtf()
        window = [s for s in self.steps_window if self.steps_window[-1][0] - s[0] <= DIAG_WINDOW_S]
        span = window[-1][0] - window[0][0] if len(window) > 1 else 0.0
        physics_hz = sum(n for _, n in window[1:]) / span if span > 0 else math.nan
        target = self.cfg.rtf
        warn = not self.paused and target > 0 and (not math.isfinite(rtf) or rtf < RTF_WARN_FRACTION * target)
        vals: dict[str, object] = {
            "rtf_target": target,
            "rtf_achieved": rtf,
            "physics_hz_achieved": physics_hz,
            "sim_time_s": self.world.time_s,
            "paused": self.paused,
            "renderer": self.world.renderer_name,
        }
        for cam, ms in self.render_ms.items():
            vals[f"render_ms_median.{cam}"] = statistics.median(ms) if ms else math.nan
        return Diagnostics(warn, f"rtf {rtf:.2f} (target {target})", vals)
