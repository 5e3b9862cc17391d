"""Where a run's time goes and how far it is from the kinematic limit: the per-phase breakdown of the cycle
and the kinematic lower bound (picker_core.motion.bound) of the picks the run made, from its bag.

Breakdown: every instant from the run's start to its last fruit in the bin (the span mean_cycle_s divides)
gets one label: the arm phase of a pick that ended in the bin (`pick:PHASE`, from arm/servo_state), an
attempt that did not (`failed_attempt`), else the chassis driving (odom), a survey at rest (planner/status
phase), the planner's drive phase with the chassis standing (`drive_standing`: a survey sweep that outlasts
the drive, the final creep, the wait for the arm), the arm stowing, or `other` (decisions, goal latency).
Per fruit, the labels sum to mean_cycle_s.
Bound: each picked fruit's moves as recorded (joint_states at its phase boundaries: where it started, the
pre-position, contact, the end of the detach, the store pose), each aisle's length (the planner's arc length
on it, else the odom's net travel); cycle_over_bound = mean_cycle_s / kinematic_bound_s.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Any

import numpy as np
from numpy.typing import NDArray
from picker_core.motion.bound import MotionLimits, PickPoses, drive_time, pick_bound
from picker_core.robot_config import RobotConfigError, load_robot_config

from .run_data import RunData

GRID_S = 0.02  # breakdown resolution (s)
SAMPLE_HOLD_S = 0.25  # a servo_state sample labels at most this long after it (the arm publishes at 30 Hz)
MOVING_MPS = 0.005  # chassis faster than this counts as driving
MOVED_M = 0.01  # the chassis moved between two picks: the later one is the first of a new stop
SERVO_PHASES = ("rotation", "servo", "blind_approach")
GRASP_PHASES = ("contact", "grasp")


def _in_bin_span(data: RunData) -> tuple[float, float, int] | None:
    in_bin = sorted(t for t, k, _f, _d in data.events if k == "fruit_in_bin")
    if not in_bin:
        return None
    t_first = [t for t, *_ in data.servo[:1]] + [o[0] for o in data.odom[:1]]
    return (min(t_first) if t_first else in_bin[0]), in_bin[-1], len(in_bin)


def _last_before(ts: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.int64]:
    return np.searchsorted(ts, t, side="right") - 1


def breakdown(data: RunData, timelines: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Seconds per fruit by label (summing to mean_cycle_s) and the mean arm time per phase of a pick."""
    span = _in_bin_span(data)
    if span is None:
        return {"available": False, "reason": "no fruit in the bin"}
    t0, t1, n = span
    grid = np.arange(t0, t1, GRID_S)
    labels = np.full(grid.shape, "other", dtype=object)
    done = np.zeros(grid.shape, dtype=bool)
    picked = {k for k, tl in timelines.items() if tl["attempted"] and tl["outcome"] == "picked"}
    servo = sorted(data.servo, key=lambda r: r[0])
    if servo:
        ts = np.array([r[0] for r in servo])
        idx = _last_before(ts, grid)
        fresh = (idx >= 0) & (grid - ts[np.maximum(idx, 0)] <= SAMPLE_HOLD_S)
        for i in np.nonzero(fresh)[0]:
            _t, fid, phase, *_ = servo[idx[i]]
            if fid:
                labels[i] = f"pick:{phase}" if fid in picked else "failed_attempt"
                done[i] = True
            elif phase == "retreat":
                labels[i] = "stow"
    if len(data.odom) >= 2:
        od = sorted(data.odom)
        ot = np.array([o[0] for o in od])
        xy = np.array([(o[1], o[2]) for o in od])
        speed = np.hypot(*np.diff(xy, axis=0).T) / np.maximum(np.diff(ot), 1e-6)
        k = np.clip(_last_before(ot, grid), 0, len(speed) - 1)
        moving = (speed[k] > MOVING_MPS) & ~done
        labels[moving] = "drive"
        done |= moving
    if data.statuses:
        st = np.array([t for t, _ in data.statuses])
        k = _last_before(st, grid)
        phase = np.array([str(data.statuses[j][1].get("phase", "")) if j >= 0 else "" for j in k], dtype=object)
        surveying = (phase == "survey") & ~done & (labels != "stow")
        labels[surveying] = "survey"
        # Arrived (or not yet moving) but the drive phase goes on: a survey sweep that outlasts the drive,
        # the last millimetres of the approach, or the wait for the arm before a drive.
        labels[(phase == "drive") & ~done & (labels == "other")] = "drive_standing"
    per: dict[str, float] = defaultdict(float)
    for lab in labels:
        per[str(lab)] += GRID_S / n
    arm_phase = {k[5:]: v for k, v in per.items() if k.startswith("pick:")}
    return {
        "available": True,
        "fruit": n,
        "span_s": t1 - t0,
        "per_fruit_s": dict(sorted(per.items(), key=lambda kv: -kv[1])),
        "pick_phase_per_fruit_s": dict(sorted(arm_phase.items(), key=lambda kv: -kv[1])),
        "groups_per_fruit_s": _groups(per),
    }


def _groups(per: dict[str, float]) -> dict[str, float]:
    """The labels in the issue's terms: pre-position, servo (rotation, servo, blind approach), grasp,
    detach, store, release, and the rest by name."""
    out: dict[str, float] = defaultdict(float)
    for k, v in per.items():
        ph = k[5:] if k.startswith("pick:") else None
        if ph is None:
            out[k] += v
        elif ph in SERVO_PHASES:
            out["servo"] += v
        elif ph in GRASP_PHASES:
            out["grasp"] += v
        else:
            out[ph] += v
    return dict(sorted(out.items(), key=lambda kv: -kv[1]))


def _joints(data: RunData) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    rows = sorted(data.joints, key=lambda r: r[0])
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows], dtype=float).reshape(-1, 5)


def _first_sample(rows: list[dict[str, Any]], names: tuple[str, ...]) -> float | None:
    return next((r["start_s"] for r in rows if r["phase"] in names), None)


def _pose_at(ts: NDArray[np.float64], qs: NDArray[np.float64], t: float) -> NDArray[np.float64]:
    """The joint vector at t (the latest sample at or before it)."""
    i = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1))
    return np.asarray(qs[i], dtype=float)


def _chassis_moved(data: RunData, a: float, b: float) -> bool:
    pts = [(x, y) for t, x, y, _ in data.odom if a <= t <= b]
    return any(math.dist(p, pts[0]) > MOVED_M for p in pts)


def _aisle_lengths(data: RunData) -> list[dict[str, Any]]:
    """Per aisle index: the planner's largest arc length on it (its driven length); else the odom's net travel."""
    reach: dict[int, list[float]] = defaultdict(list)
    for _t, st in data.statuses:
        a, s = st.get("aisle"), st.get("s")
        if isinstance(a, int) and isinstance(s, (int, float)) and math.isfinite(s):
            reach[a].append(float(s))
    if reach:
        return [{"aisle": a, "length_m": max(0.0, max(v) - min(0.0, min(v)))} for a, v in sorted(reach.items())]
    if len(data.odom) >= 2:
        od = sorted(data.odom)
        return [{"aisle": 0, "length_m": math.dist(od[0][1:3], od[-1][1:3])}]
    return []


def kinematic_bound(data: RunData, timelines: dict[str, dict[str, Any]],
                    limits: MotionLimits | None = None) -> dict[str, Any]:
    """The run's kinematic lower bound per picked fruit, per pick and per aisle (s)."""
    if limits is None:
        try:
            limits = MotionLimits.from_robot(load_robot_config())
        except RobotConfigError as exc:
            return {"available": False, "reason": f"robot.yaml: {exc}"}
    if not data.joints:
        return {"available": False, "reason": "no joint_states in the bag"}
    ts, qs = _joints(data)
    attempts = sorted(((k, tl) for k, tl in timelines.items() if tl["attempted"] and tl["phases"]),
                      key=lambda kv: kv[1]["phases"][0]["start_s"])
    picks: list[dict[str, Any]] = []
    prev_end: float | None = None
    for key, tl in attempts:
        rows = tl["phases"]
        start, end = rows[0]["start_s"], rows[-1]["end_s"]
        if tl["outcome"] == "picked":
            marks = (_first_sample(rows, ("pre_position",)), _first_sample(rows, SERVO_PHASES),
                     _first_sample(rows, GRASP_PHASES), _first_sample(rows, ("store",)),
                     _first_sample(rows, ("release",)))
            times = [m for m in marks if m is not None]
            if len(times) == len(marks):
                after_drive = prev_end is None or _chassis_moved(data, prev_end, start)
                truth = data.truth_first.get(tl["truth_id"] or "")
                q = [_pose_at(ts, qs, m) for m in times]
                poses = PickPoses.of(q[0], q[1], q[2], q[3], q[4], after_drive=after_drive,
                                     diameter_m=truth.diameter if truth else math.nan)
                b = pick_bound(poses, limits)
                release_end = next((r["end_s"] for r in rows if r["phase"] == "release"), end)
                picks.append({"attempt": key, "truth_id": tl["truth_id"], "after_drive": after_drive,
                              "bound_s": b.total_s, "bound_phases_s": b.phases,
                              "measured_s": release_end - start, "t_start_s": start})
        prev_end = end
    aisles = _aisle_lengths(data)
    for a in aisles:
        a["drive_bound_s"] = drive_time(a["length_m"], limits)
    total = sum(p["bound_s"] for p in picks) + sum(a["drive_bound_s"] for a in aisles)
    per_fruit = total / len(picks) if picks else None
    phase_sum: dict[str, float] = defaultdict(float)
    for p in picks:
        for k, v in p["bound_phases_s"].items():
            phase_sum[k] += v / len(picks)
    return {
        "available": bool(picks),
        "fruit": len(picks),
        "kinematic_bound_s": per_fruit,
        "picks_bound_s": sum(p["bound_s"] for p in picks),
        "drive_bound_s": sum(a["drive_bound_s"] for a in aisles),
        "phase_bound_per_fruit_s": dict(phase_sum),
        "drive_bound_per_fruit_s": (sum(a["drive_bound_s"] for a in aisles) / len(picks)) if picks else None,
        "aisles": aisles,
        "picks": picks,
    }
