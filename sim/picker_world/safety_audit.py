"""The simulator's own count of unsafe actuator commands: what it executes, checked where it executes it.

The bridge rejects non-finite and malformed commands, clamps out-of-limit ones and stops the actuators when a
command stream goes stale (the watchdogs). This audit does not trust that chain: before every physics step
it looks at what the actuators are about to do and counts a command as unsafe when
- an arm setpoint (position or velocity) is not finite or outside the joint's range or speed limit,
- the chassis' commanded twist is not finite or beyond its limits, the gripper's closure outside [0, 1],
- a joint moves in velocity mode, or the chassis drives, on a command older than its watchdog's timeout
  (plus `grace_s`, the most one bridge tick may lag): no fresh command stream.
Each kind is counted once per episode (from the step it starts to the step it ends), so one bad command
held for a second counts once. Times: sim seconds. Tests: tests/unit/test_world_bridge_core.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

LIMIT_TOLERANCE = 1e-6  # relative slack on ranges and speed limits (float round-off)


@dataclass
class SafetyAudit:
    grace_s: float
    unsafe_commands: int = 0
    active: set[str] = field(default_factory=set)  # kinds of violation going on now
    log: list[tuple[float, str]] = field(default_factory=list)  # (sim t, what) of every counted one

    def check(self, world: object, t: float, arm_last_s: float | None, arm_timeout_s: float,
              base_last_s: float | None, base_timeout_s: float) -> list[str]:
        """One physics step about to run at sim time `t`; the new unsafe commands (descriptions)."""
        now: dict[str, str] = {}
        arm = world.arm  # type: ignore[attr-defined]
        st = arm.state
        lo, hi = arm.lower, arm.upper
        span = np.maximum(np.abs(lo), np.abs(hi)) * LIMIT_TOLERANCE + 1e-9
        if not (np.all(np.isfinite(st.q_sp)) and np.all(np.isfinite(st.qd_sp))):
            now["arm_nonfinite"] = f"arm setpoint not finite: q {st.q_sp.tolist()} qd {st.qd_sp.tolist()}"
        else:
            if np.any(st.q_sp < lo - span) or np.any(st.q_sp > hi + span):
                now["arm_range"] = f"arm setpoint outside the joint ranges: {np.round(st.q_sp, 4).tolist()}"
            if np.any(np.abs(st.qd_sp) > arm.speed_limits * (1 + LIMIT_TOLERANCE) + 1e-9):
                now["arm_speed"] = f"arm setpoint speed beyond the limits: {np.round(st.qd_sp, 4).tolist()}"
        if st.mode == "velocity" and np.any(st.qd_cmd != 0.0):
            age = math.inf if arm_last_s is None else t - arm_last_s
            if age > arm_timeout_s + self.grace_s:
                now["arm_stale"] = f"arm moving on a velocity command {age:.3f} s old"
        ch = world.chassis  # type: ignore[attr-defined]
        v, w, cfg = ch.state.v_cmd, ch.state.w_cmd, ch.cfg
        k = 1.0 + LIMIT_TOLERANCE
        if not (math.isfinite(v) and math.isfinite(w)):
            now["base_nonfinite"] = f"chassis twist not finite: {v}, {w}"
        elif abs(v) > cfg.max_linear_speed * k or abs(w) > cfg.max_angular_speed * k:
            now["base_limits"] = f"chassis twist beyond the limits: {v}, {w}"
        elif (v != 0.0 or w != 0.0):
            age = math.inf if base_last_s is None else t - base_last_s
            if age > base_timeout_s + self.grace_s:
                now["base_stale"] = f"chassis driving on a cmd_vel {age:.3f} s old"
        g = world.gripper.closure_cmd  # type: ignore[attr-defined]
        if not (math.isfinite(g) and 0.0 <= g <= 1.0):
            now["gripper"] = f"gripper closure command {g} outside [0, 1]"
        new = [text for kind, text in now.items() if kind not in self.active]
        self.active = set(now)
        self.unsafe_commands += len(new)
        self.log += [(t, text) for text in new]
        return new
