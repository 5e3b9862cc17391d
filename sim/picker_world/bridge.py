"""Pure logic of the sim_bridge node (no rclpy): watchdogs, command checks, trajectories, pacing, rates.

Times are seconds. "sim" times come from World.time_s, "wall" times from time.monotonic().
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from picker_world.errors import WorldCommandError
from picker_world.robot_config import JOINT_NAMES

MAX_TRAJECTORY_POINTS = 10_000


class CommandRejected(WorldCommandError):
    """A command was refused; `reason` is a short tag (non_finite, size, unknown_joint, ...)."""

    def __init__(self, reason: str, message: str) -> None:
        super().__init__(message)
        self.reason = reason


class Watchdog:
    """Trips when no command was fed for `timeout_s` (sim time). `check` reports the trip once."""

    def __init__(self, timeout_s: float) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"watchdog timeout must be > 0 s, got {timeout_s}")
        self.timeout_s = timeout_s
        self._last_s: float | None = None
        self._tripped = True  # nothing commanded yet: actuators idle

    def feed(self, now_s: float) -> None:
        self._last_s = now_s
        self._tripped = False

    @property
    def last_s(self) -> float | None:
        """When the latest command came (None: none since the last reset)."""
        return self._last_s

    def reset(self) -> None:
        self._last_s = None
        self._tripped = True

    @property
    def tripped(self) -> bool:
        return self._tripped

    def check(self, now_s: float) -> bool:
        """True exactly once, at the first check after the command went stale."""
        if self._tripped or self._last_s is None:
            return False
        if now_s - self._last_s > self.timeout_s:
            self._tripped = True
            return True
        return False


def finite_vector(values: ArrayLike, size: int, what: str) -> NDArray[np.float64]:
    """The values as a float vector; CommandRejected if the size is wrong or any value is NaN/inf."""
    v = np.asarray(values, dtype=float).reshape(-1)
    if v.shape != (size,):
        raise CommandRejected("size", f"{what}: expected {size} values, got {v.size}")
    if not np.all(np.isfinite(v)):
        raise CommandRejected("non_finite", f"{what}: non-finite value in {v.tolist()}")
    return v


def clamp_report(
    values: NDArray[np.float64], lo: NDArray[np.float64], hi: NDArray[np.float64], names: Sequence[str]
) -> tuple[NDArray[np.float64], list[str]]:
    """(clamped values, names of the clamped entries)."""
    out = np.clip(values, lo, hi)
    return out, [n for n, a, b in zip(names, values, out) if a != b]


@dataclass(frozen=True)
class TrajectoryPlan:
    """A validated joint trajectory: piecewise-linear positions over time since its start (sim)."""

    joint_index: tuple[int, ...]  # indices into JOINT_NAMES of the commanded joints
    times_s: NDArray[np.float64]  # (N,), strictly increasing, > 0, relative to start_s
    positions: NDArray[np.float64]  # (N, len(joint_index)) within the joint ranges
    start_q: NDArray[np.float64]  # (5,) joint positions when the plan started
    start_s: float

    def sample(self, now_s: float) -> NDArray[np.float64]:
        """Target joint vector (5,) at sim time now_s (holds the last point after the end)."""
        t = now_s - self.start_s
        q = self.start_q.copy()
        lead = self.times_s[0] > 0.0  # interpolate from the start position to the first point
        ts = np.concatenate([[0.0], self.times_s]) if lead else self.times_s
        for k, j in enumerate(self.joint_index):
            ps = np.concatenate([[self.start_q[j]], self.positions[:, k]]) if lead else self.positions[:, k]
            q[j] = float(np.interp(t, ts, ps))
        return q

    def done(self, now_s: float) -> bool:
        return now_s - self.start_s >= float(self.times_s[-1])


def plan_trajectory(
    joint_names: Sequence[str],
    times_s: Sequence[float],
    positions: Sequence[Sequence[float]],
    start_q: ArrayLike,
    start_s: float,
    lower: ArrayLike,
    upper: ArrayLike,
) -> tuple[TrajectoryPlan, list[str]]:
    """Validate a JointTrajectory's content; returns (plan, names of joints whose points were clamped).

    Rejected (CommandRejected): no points or joints, unknown or duplicate joint names, a point whose
    position count differs from the joint count, non-finite values, negative or not strictly increasing
    times. Joints not named hold their start position; velocities/accelerations of the points are ignored
    (piecewise-linear targets, approached by the world at the joint speed limits).
    """
    names = list(joint_names)
    if not names:
        raise CommandRejected("empty", "trajectory has no joint names")
    unknown = [n for n in names if n not in JOINT_NAMES]
    if unknown:
        raise CommandRejected(
            "unknown_joint", f"trajectory names unknown joints {unknown} (known: {list(JOINT_NAMES)})"
        )
    if len(set(names)) != len(names):
        raise CommandRejected("duplicate_joint", f"trajectory names a joint twice: {names}")
    n = len(times_s)
    if n == 0:
        raise CommandRejected("empty", "trajectory has no points")
    if n > MAX_TRAJECTORY_POINTS:
        raise CommandRejected("too_long", f"trajectory has {n} points (max {MAX_TRAJECTORY_POINTS})")
    if len(positions) != n:
        raise CommandRejected("size", f"{len(positions)} position rows for {n} times")
    t = np.asarray(times_s, dtype=float)
    if not np.all(np.isfinite(t)):
        raise CommandRejected("non_finite", "non-finite time_from_start")
    if t[0] < 0.0 or np.any(np.diff(t) <= 0.0):
        raise CommandRejected(
            "time_order", f"times must be >= 0 and strictly increasing, got {t.tolist()[:6]}"
        )
    rows = []
    for i, row in enumerate(positions):
        r = np.asarray(row, dtype=float).reshape(-1)
        if r.shape != (len(names),):
            raise CommandRejected("size", f"point {i} has {r.size} positions for {len(names)} joints")
        if not np.all(np.isfinite(r)):
            raise CommandRejected("non_finite", f"point {i} has a non-finite position {r.tolist()}")
        rows.append(r)
    idx = tuple(JOINT_NAMES.index(nm) for nm in names)
    pos = np.array(rows)
    lo = np.asarray(lower, dtype=float)[list(idx)]
    hi = np.asarray(upper, dtype=float)[list(idx)]
    clamped_pos = np.clip(pos, lo, hi)
    clamped = [names[k] for k in range(len(names)) if np.any(clamped_pos[:, k] != pos[:, k])]
    q0 = np.asarray(start_q, dtype=float).reshape(-1)
    return TrajectoryPlan(idx, t, clamped_pos, q0.copy(), float(start_s)), clamped


class RateGate:
    """Fires at most `rate_hz` times per (sim or wall) second, without drift and without bursts."""

    def __init__(self, rate_hz: float) -> None:
        if not (math.isfinite(rate_hz) and rate_hz >= 0):
            raise ValueError(f"rate must be >= 0 Hz, got {rate_hz}")
        self.period_s = 1.0 / rate_hz if rate_hz > 0 else math.inf
        self._next_s: float | None = None

    def due(self, now_s: float) -> bool:
        if math.isinf(self.period_s):
            return False
        if self._next_s is None or now_s >= self._next_s:
            nxt = (self._next_s if self._next_s is not None else now_s) + self.period_s
            # After a stall, do not fire a burst to catch up.
            self._next_s = nxt if nxt > now_s else now_s + self.period_s
            return True
        return False

    def reset(self) -> None:
        self._next_s = None


class Pacer:
    """How many fixed physics steps to run now to follow `rtf` x wall time (rtf 0 = free-run).

    If the simulation falls more than `max_lag_s` (sim) behind, the debt is dropped: the achieved RTF
    then shows the shortfall instead of the sim racing afterwards.
    """

    def __init__(self, rtf: float, step_s: float, free_run_chunk: int = 8, max_lag_s: float = 0.25) -> None:
        if not (math.isfinite(rtf) and rtf >= 0):
            raise ValueError(f"rtf must be >= 0, got {rtf}")
        self.rtf, self.step_s, self.chunk, self.max_lag_s = rtf, step_s, free_run_chunk, max_lag_s
        self._anchor: tuple[float, float] | None = None
        self._history: deque[tuple[float, float]] = deque()

    def anchor(self, wall_s: float, sim_s: float) -> None:
        """(Re)start pacing from here (start, resume after pause, reset)."""
        self._anchor = (wall_s, sim_s)
        self._history.clear()

    def steps_due(self, wall_s: float, sim_s: float) -> int:
        if self._anchor is None:
            self.anchor(wall_s, sim_s)
        if self.rtf == 0.0:
            return self.chunk
        assert self._anchor is not None
        w0, s0 = self._anchor
        target = s0 + self.rtf * (wall_s - w0)
        lag = target - sim_s
        if lag > self.max_lag_s:
            self._anchor = (wall_s, sim_s + self.max_lag_s)  # forgive the debt beyond max_lag_s
            lag = self.max_lag_s
        return max(0, int(math.floor(lag / self.step_s + 1e-9)))

    def record(self, wall_s: float, sim_s: float, window_s: float = 3.0) -> None:
        self._history.append((wall_s, sim_s))
        while len(self._history) > 2 and wall_s - self._history[0][0] > window_s:
            self._history.popleft()

    def achieved_rtf(self) -> float:
        """sim seconds per wall second over the recent window (NaN until there are two samples)."""
        if len(self._history) < 2:
            return math.nan
        (w0, s0), (w1, s1) = self._history[0], self._history[-1]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else math.nan


class Throttle:
    """At most one message per key every `period_s` (wall): throttled warnings."""

    def __init__(self, period_s: float = 2.0) -> None:
        self.period_s = period_s
        self._last: dict[str, float] = {}
        self.suppressed: dict[str, int] = {}

    def allow(self, key: str, now_s: float) -> bool:
        last = self._last.get(key)
        if last is None or now_s - last >= self.period_s:
            self._last[key] = now_s
            return True
        self.suppressed[key] = self.suppressed.get(key, 0) + 1
        return False
