"""Offline analysis of a recorded run (no ROS graph): per-fruit timelines, outcomes, cycle times, servo
error curves, ranging error against ground truth, ripeness confusion, chassis path.

Reads a rosbag2 bag with rosbags (messages decoded from the bag's own schemas). Topics (all optional; what
is absent is reported as absent): `sim/fruits` (truth, `map` frame), `global/stereo/fruits`,
`global/fixed/fruits` (estimates, usually `base_link`), `sim/events`, `arm/servo_state`, `gripper/state`,
`odom`, `/tf`, `/tf_static`, `planner/status` (std_msgs/String, one JSON object), `planner/path`,
`planner/stop_point`, `arm/pick/_action/feedback` and `status`, `/clock`.

Time base: message header stamps (sim time when a simulator runs) where a message has a header; for the
others the log time is mapped onto the same base through the recorded `/clock` (or used as is).
Ground truth is used here for evaluation only.
"""

from __future__ import annotations

import json
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from picker_core.transforms import StampedTransform, TransformError, TransformTree, quaternion_to_matrix

STAGE_NAMES = ("unripe", "turning", "ripe")
STATE_NAMES = {0: "unknown", 1: "attached", 2: "grasped", 3: "detached", 4: "in_bin", 5: "dropped"}
STAGE_RIPE = 2
STATE_ATTACHED = 1
STATE_IN_BIN = 4
STATE_DROPPED = 5
# An estimate is the same fruit as a truth fruit if their centres are within this distance (m).
MATCH_RADIUS_M = 0.10
# Shi eq. 7 pick box relative to the arm base, with the lift's range (config/robot.yaml): a ripe fruit
# counts as reachable if its lateral distance from the chassis track and its height fit the box.
REACH_LATERAL_M = (0.30, 0.50)
REACH_HEIGHT_M = (0.15 + 0.15, 0.15 + 1.2 + 0.45)

TOPICS = {
    "truth": ("sim/fruits",),
    "stereo": ("global/stereo/fruits",),
    "fixed": ("global/fixed/fruits",),
    "events": ("sim/events",),
    "servo": ("arm/servo_state",),
    "gripper": ("gripper/state",),
    "odom": ("odom",),
    "tf": ("/tf", "/tf_static"),
    "status": ("planner/status",),
    "tracks": ("planner/tracks",),
    "path": ("planner/path",),
    "stop": ("planner/stop_point",),
    "feedback": ("arm/pick/_action/feedback",),
    "action_status": ("arm/pick/_action/status",),
    "clock": ("/clock",),
}


class BagAnalysisError(RuntimeError):
    """The bag cannot be analysed (unreadable, corrupt, or nothing to analyse)."""


def _norm(topic: str) -> str:
    return topic.lstrip("/")


def _stamp_s(msg: Any) -> float | None:
    h = getattr(msg, "header", None)
    if h is None:
        return None
    s = float(h.stamp.sec) + 1e-9 * float(h.stamp.nanosec)
    return s if s > 0.0 else None


@dataclass
class FruitTruth:
    id: str
    position: NDArray[np.float64]
    stage: int
    state: int
    diameter: float


@dataclass
class Estimate:
    t_s: float
    source: str
    frame: str
    id: str
    position: NDArray[np.float64]
    stage: int
    ripeness: float
    confidence: float


@dataclass
class RunData:
    """Everything extracted from a bag, in one time base (s)."""

    duration_s: float = 0.0
    counts: dict[str, int] = field(default_factory=dict)
    truth_first: dict[str, FruitTruth] = field(default_factory=dict)
    truth_last: dict[str, FruitTruth] = field(default_factory=dict)
    truth_frame: str = "map"
    truth_state_changes: dict[str, list[tuple[float, int]]] = field(default_factory=lambda: defaultdict(list))
    estimates: list[Estimate] = field(default_factory=list)
    events: list[tuple[float, str, str, str]] = field(default_factory=list)
    servo: list[tuple[float, str, str, str, tuple[float, ...], float, float, float]] = field(
        default_factory=list
    )
    gripper: list[tuple[float, int, str, str]] = field(default_factory=list)
    odom: list[tuple[float, float, float, float]] = field(default_factory=list)
    tf_edges: dict[str, list[tuple[float, str, NDArray[np.float64], bool]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    statuses: list[tuple[float, dict[str, Any]]] = field(default_factory=list)
    tracks: dict[str, Any] = field(default_factory=dict)  # the last planner/tracks document (JSON)
    path_xy: list[tuple[float, float]] = field(default_factory=list)
    stops: list[tuple[float, float, float]] = field(default_factory=list)
    feedback: list[tuple[float, str, str, float]] = field(default_factory=list)


# ---------------------------------------------------------------------------------------------- reading


def _transform_matrix(tr: Any) -> NDArray[np.float64]:
    q = tr.rotation
    t = tr.translation
    m = np.eye(4)
    m[:3, :3] = quaternion_to_matrix([q.x, q.y, q.z, q.w])
    m[:3, 3] = [t.x, t.y, t.z]
    return m


def _pose_yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def read_run(
    bag: Path,
    progress: Callable[[int, int], None] | None = None,
) -> RunData:
    """Decode the analysis topics of `bag` (others, e.g. images, are not even decompressed)."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:  # pragma: no cover - rosbags is a project requirement
        raise BagAnalysisError(f"rosbags is not installed: {exc}") from None
    wanted = {_norm(t): key for key, topics in TOPICS.items() for t in topics}
    data = RunData()
    clock_pairs: list[tuple[int, float]] = []
    pending_log: list[tuple[str, int, Any]] = []
    with AnyReader([bag]) as reader:
        data.counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if _norm(c.topic) in wanted]
        total = sum(c.msgcount for c in conns)
        start_ns = reader.start_time if reader.message_count else 0
        data.duration_s = max(0.0, (reader.end_time - start_ns) * 1e-9) if reader.message_count else 0.0
        done = 0
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            key = wanted[_norm(conn.topic)]
            done += 1
            if progress is not None and done % 500 == 0:
                progress(done, total)
            if key == "clock":
                clock_pairs.append((log_ns, float(msg.clock.sec) + 1e-9 * float(msg.clock.nanosec)))
                continue
            if key in ("status",):
                pending_log.append((key, log_ns, msg))
                continue
            if key == "tracks":
                try:
                    doc = json.loads(msg.data)
                except (ValueError, TypeError):
                    continue
                if isinstance(doc, dict) and isinstance(doc.get("tracks"), list):
                    data.tracks = doc
                continue
            _ingest(data, key, conn.topic, msg, log_ns, start_ns)
        if progress is not None:
            progress(total, total)
    to_time = _log_time_mapper(clock_pairs, start_ns)
    for key, log_ns, msg in pending_log:
        if key == "status":
            try:
                status = json.loads(msg.data)
            except (ValueError, TypeError):
                continue
            if isinstance(status, dict):
                data.statuses.append((to_time(log_ns), status))
    return data


def _log_time_mapper(clock_pairs: Sequence[tuple[int, float]], start_ns: int) -> Callable[[int], float]:
    if len(clock_pairs) >= 2:
        logs = np.array([p[0] for p in clock_pairs], dtype=np.float64)
        sims = np.array([p[1] for p in clock_pairs])
        return lambda ns: float(np.interp(float(ns), logs, sims))
    return lambda ns: (ns - start_ns) * 1e-9


def _ingest(data: RunData, key: str, topic: str, msg: Any, log_ns: int, start_ns: int) -> None:
    t = _stamp_s(msg)
    t_s = t if t is not None else (log_ns - start_ns) * 1e-9
    if key == "truth":
        data.truth_frame = str(msg.header.frame_id) or "map"
        snap = {
            str(f.id): FruitTruth(
                str(f.id),
                np.array([f.position.x, f.position.y, f.position.z], dtype=np.float64),
                int(f.stage),
                int(f.state),
                float(f.diameter),
            )
            for f in msg.fruits
        }
        if not data.truth_first:
            data.truth_first = dict(snap)
        for fid, ft in snap.items():
            changes = data.truth_state_changes[fid]
            if not changes or changes[-1][1] != ft.state:
                changes.append((t_s, ft.state))
            data.truth_first.setdefault(fid, ft)
        data.truth_last.update(snap)
    elif key in ("stereo", "fixed"):
        for f in msg.fruits:
            data.estimates.append(
                Estimate(
                    t_s,
                    key,
                    str(msg.header.frame_id),
                    str(f.id),
                    np.array([f.position.x, f.position.y, f.position.z], dtype=np.float64),
                    int(f.stage),
                    float(f.ripeness),
                    float(f.confidence),
                )
            )
    elif key == "events":
        data.events.append((t_s, str(msg.kind), str(msg.fruit_id), str(msg.detail)))
    elif key == "servo":
        data.servo.append(
            (
                t_s,
                str(msg.fruit_id),
                str(msg.phase),
                str(msg.controller),
                tuple(float(v) for v in msg.e_v),
                float(msg.pixel_error),
                float(msg.depth_estimate),
                float(msg.time_bound),
            )
        )
    elif key == "gripper":
        data.gripper.append((t_s, int(msg.state), str(msg.fruit_id), str(msg.detail)))
    elif key == "odom":
        p = msg.pose.pose
        data.odom.append((t_s, float(p.position.x), float(p.position.y), _pose_yaw(p.orientation)))
    elif key == "tf":
        static = _norm(topic) == "tf_static"
        for tr in msg.transforms:
            ts = float(tr.header.stamp.sec) + 1e-9 * float(tr.header.stamp.nanosec)
            data.tf_edges[str(tr.child_frame_id)].append(
                (ts, str(tr.header.frame_id), _transform_matrix(tr.transform), static)
            )
    elif key == "path":
        data.path_xy = [(float(ps.pose.position.x), float(ps.pose.position.y)) for ps in msg.poses]
    elif key == "stop":
        data.stops.append((t_s, float(msg.pose.position.x), float(msg.pose.position.y)))
    elif key == "feedback":
        fb = msg.feedback
        data.feedback.append((t_s, bytes(msg.goal_id.uuid).hex(), str(fb.phase), float(fb.pixel_error)))


# ------------------------------------------------------------------------------------------- transforms


class TfHistory:
    """Transform lookups at a time from recorded /tf and /tf_static (nearest sample per edge)."""

    def __init__(self, edges: dict[str, list[tuple[float, str, NDArray[np.float64], bool]]]) -> None:
        self._edges = {c: sorted(v, key=lambda e: e[0]) for c, v in edges.items() if v}
        self._times = {c: np.array([e[0] for e in v]) for c, v in self._edges.items()}

    def tree_at(self, t_s: float) -> TransformTree:
        tree = TransformTree()
        for child, samples in self._edges.items():
            times = self._times[child]
            i = int(np.clip(np.searchsorted(times, t_s), 0, len(times) - 1))
            if i > 0 and abs(times[i - 1] - t_s) <= abs(times[i] - t_s):
                i -= 1
            ts, parent, m, static = samples[i]
            try:
                tree.set(StampedTransform(parent, child, m, ts, static))
            except TransformError:
                continue
        return tree


def _odom_tree(odom: Sequence[tuple[float, float, float, float]], t_s: float) -> TransformTree | None:
    if not odom:
        return None
    times = np.array([o[0] for o in odom])
    i = int(np.argmin(np.abs(times - t_s)))
    _t, x, y, yaw = odom[i]
    m = np.eye(4)
    m[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
    m[:2, 3] = [x, y]
    tree = TransformTree()
    tree.set(StampedTransform("odom", "base_link", m, t_s, False))
    tree.set(StampedTransform("map", "odom", np.eye(4), t_s, True))
    return tree


def estimates_in_truth_frame(data: RunData) -> list[tuple[Estimate, NDArray[np.float64]]]:
    """Each estimate with its position in the truth frame (via /tf at its stamp, else odom, else as is)."""
    tf = TfHistory(data.tf_edges)
    out: list[tuple[Estimate, NDArray[np.float64]]] = []
    cache: dict[tuple[float, str], NDArray[np.float64] | None] = {}
    for e in data.estimates:
        key = (e.t_s, e.frame)
        if key not in cache:
            cache[key] = _lookup(tf, data, data.truth_frame, e.frame, e.t_s)
        m = cache[key]
        if m is None:
            continue
        out.append((e, (m @ np.append(e.position, 1.0))[:3]))
    return out


def _lookup(tf: TfHistory, data: RunData, target: str, source: str, t_s: float) -> NDArray[np.float64] | None:
    if target == source or not source:
        return np.eye(4)
    for tree in (tf.tree_at(t_s), _odom_tree(data.odom, t_s)):
        if tree is None:
            continue
        try:
            return tree.lookup(target, source)
        except TransformError:
            continue
    return None


# ----------------------------------------------------------------------------------------------- metrics


def _stats(values: Iterable[float]) -> dict[str, float | int | None]:
    a = np.asarray([v for v in values if math.isfinite(v)], dtype=np.float64)
    if a.size == 0:
        return {"n": 0, "mean": None, "median": None, "p90": None, "max": None}
    return {
        "n": int(a.size),
        "mean": float(a.mean()),
        "median": float(np.median(a)),
        "p90": float(np.percentile(a, 90)),
        "max": float(a.max()),
    }


def ranging(data: RunData) -> dict[str, Any]:
    """Per source: |estimate - truth| (cm) for estimates matched to a truth fruit within MATCH_RADIUS_M."""
    truth = data.truth_first
    if not truth:
        return {"available": False, "reason": "no sim/fruits truth in the bag"}
    ids = list(truth)
    pts = np.array([truth[i].position for i in ids])
    out: dict[str, Any] = {"available": True, "match_radius_m": MATCH_RADIUS_M, "sources": {}}
    per: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for est, p in estimates_in_truth_frame(data):
        d = np.linalg.norm(pts - p, axis=1)
        j = int(np.argmin(d))
        if d[j] > MATCH_RADIUS_M:
            per[est.source].append({"matched": False})
            continue
        tr = truth[ids[j]]
        per[est.source].append(
            {
                "matched": True,
                "t_s": est.t_s,
                "truth_id": tr.id,
                "error_cm": float(d[j] * 100.0),
                "error_xyz_cm": [float(v) for v in (p - tr.position) * 100.0],
                "range_m": float(np.linalg.norm(est.position)),
                "est_stage": est.stage,
                "truth_stage": tr.stage,
            }
        )
    for source, rows in per.items():
        matched = [r for r in rows if r["matched"]]
        out["sources"][source] = {
            "estimates": len(rows),
            "matched": len(matched),
            "unmatched": len(rows) - len(matched),
            "error_cm": _stats(r["error_cm"] for r in matched),
            "samples": matched,
        }
    return out


def confusion(rang: dict[str, Any]) -> dict[str, Any]:
    """Ripeness confusion per source: rows truth stage, columns estimated stage (one vote per estimate)."""
    out: dict[str, Any] = {}
    for source, res in rang.get("sources", {}).items():
        m = np.zeros((3, 3), dtype=int)
        for r in res["samples"]:
            if 0 <= r["truth_stage"] < 3 and 0 <= r["est_stage"] < 3:
                m[r["truth_stage"], r["est_stage"]] += 1
        n = int(m.sum())
        out[source] = {
            "labels": list(STAGE_NAMES),
            "matrix": m.tolist(),
            "accuracy": float(np.trace(m) / n) if n else None,
            # The decision that matters: "ripe" vs "not ripe".
            "ripe_precision": float(m[2, 2] / m[:, 2].sum()) if m[:, 2].sum() else None,
            "ripe_recall": float(m[2, 2] / m[2, :].sum()) if m[2, :].sum() else None,
        }
    return out


def _track_xy(data: RunData) -> NDArray[np.float64] | None:
    if data.path_xy:
        return np.array(data.path_xy, dtype=np.float64)
    if data.odom:
        return np.array([(o[1], o[2]) for o in data.odom], dtype=np.float64)
    return None


def _segment_distance(p: NDArray[np.float64], poly: NDArray[np.float64]) -> float:
    if len(poly) == 1:
        return float(np.linalg.norm(p - poly[0]))
    a, b = poly[:-1], poly[1:]
    ab = b - a
    denom = np.maximum((ab * ab).sum(axis=1), 1e-12)
    s = np.clip(((p - a) * ab).sum(axis=1) / denom, 0.0, 1.0)
    closest = a + ab * s[:, None]
    return float(np.min(np.linalg.norm(closest - p, axis=1)))


def reachable(data: RunData, fruit: FruitTruth) -> bool | None:
    """Geometric reachability (Shi eq. 7 box + lift range) against the chassis track; None if no track."""
    track = _track_xy(data)
    if track is None or len(track) == 0:
        return None
    lateral = _segment_distance(fruit.position[:2], track)
    return (
        REACH_LATERAL_M[0] - 0.05 <= lateral <= REACH_LATERAL_M[1] + 0.05
        and REACH_HEIGHT_M[0] <= fruit.position[2] <= REACH_HEIGHT_M[1]
    )


def _attempt_owners(
    phases: dict[str, list[list[Any]]], events: list[tuple[float, str, str, str]], truth_ids: set[str]
) -> dict[str, str]:
    """Attempt id -> truth id. Attempts are named by the planner (its track ids), events by the simulator
    (truth ids): an attempt owns the fruit it grasped first inside its servo window (a truth id used as the
    attempt id owns itself). A fruit belongs to one attempt at most."""
    owned: dict[str, str] = {}
    taken: set[str] = set()
    for fid in sorted(phases, key=lambda f: phases[f][0][1]):
        if fid in truth_ids:
            owned[fid] = fid
            taken.add(fid)
            continue
        a, b = phases[fid][0][1], phases[fid][-1][2]
        grasps = sorted(
            (t, tid) for t, kind, tid, _d in events
            if kind == "fruit_grasped" and tid and tid not in taken and a - 0.5 <= t <= b + 0.5
        )  # fmt: skip
        if grasps:
            owned[fid] = grasps[0][1]
            taken.add(grasps[0][1])
    return owned


def fruit_timelines(data: RunData) -> dict[str, dict[str, Any]]:
    """Per pick attempt (planner track id; `attempted` true) and per other fruit the simulator reports
    events for (truth id, e.g. knocked off; `attempted` false): phase intervals (servo), gripper states,
    sim events of the fruit, outcome and reason."""
    phases: dict[str, list[list[Any]]] = defaultdict(list)
    for t, fid, phase, *_rest in data.servo:
        if not fid:
            continue
        rows = phases[fid]
        if rows and rows[-1][0] == phase:
            rows[-1][2] = t
        else:
            rows.append([phase, t, t])
    events: dict[str, list[tuple[float, str, str]]] = defaultdict(list)
    for t, kind, fid, detail in data.events:
        if fid:
            events[fid].append((t, kind, detail))
    grip: dict[str, list[tuple[float, int, str]]] = defaultdict(list)
    for t, state, fid, detail in data.gripper:
        if fid:
            grip[fid].append((t, state, detail))
    owner = _attempt_owners(phases, data.events, set(data.truth_first) | set(data.truth_last))
    owned = set(owner.values())
    keys = sorted(phases) + sorted(k for k in events if k not in owned and k not in phases)
    out: dict[str, dict[str, Any]] = {}
    for key in keys:
        tid = owner.get(key) if key in phases else key
        evs = events.get(tid, []) if tid else []
        kinds = [k for _, k, _ in evs]
        truth = data.truth_last.get(tid) if tid else None
        final_state = truth.state if truth is not None else None
        if "fruit_in_bin" in kinds or final_state == STATE_IN_BIN:
            outcome, reason = "picked", ""
        elif "fruit_dropped" in kinds or final_state == STATE_DROPPED:
            outcome, reason = "failed", "dropped"
        else:
            outcome = "failed"
            last_phase = phases[key][-1][0] if phases.get(key) else "never servoed"
            reason = _failure_reason(last_phase, kinds)
        rows = phases.get(key, [])
        start = min([r[1] for r in rows] + [t for t, _, _ in evs] or [math.nan])
        end = max([r[2] for r in rows] + [t for t, _, _ in evs] or [math.nan])
        out[key] = {
            "attempted": key in phases,
            "truth_id": tid,
            "outcome": outcome,
            "reason": reason,
            "start_s": start,
            "end_s": end,
            "phases": [{"phase": p, "start_s": a, "end_s": b} for p, a, b in rows],
            "events": [{"t_s": t, "kind": k, "detail": d} for t, k, d in evs],
            "gripper": [{"t_s": t, "state": s, "detail": d} for t, s, d in grip.get(key, [])],
            "truth_stage": None
            if truth is None
            else STAGE_NAMES[truth.stage]
            if 0 <= truth.stage < 3
            else None,
            "final_state": None if final_state is None else STATE_NAMES.get(final_state, str(final_state)),
        }
    return out


def _failure_reason(last_phase: str, kinds: Sequence[str]) -> str:
    if "fruit_released" in kinds and "fruit_detached" not in kinds:
        return "released on the plant (not detached)"
    if "fruit_grasped" in kinds and "fruit_detached" not in kinds:
        return f"not detached (last phase {last_phase})"
    return f"ended in phase {last_phase}"


def cycle_times(data: RunData, timelines: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Sim seconds between consecutive fruit_in_bin events (the first one from the start of the run)."""
    in_bin = sorted(t for t, k, _fid, _d in data.events if k == "fruit_in_bin")
    if not in_bin:
        return {"n": 0, "mean_s": None, "cycles_s": []}
    # The run starts with the first odometry or servo sample (the chassis drives before the first pick).
    t_first = [t for t, *_ in data.servo[:1]] + [o[0] for o in data.odom[:1]]
    t0 = min(t_first) if t_first else in_bin[0]
    starts = [t0, *in_bin[:-1]]
    cycles = [b - a for a, b in zip(starts, in_bin)]
    picked = [tl for tl in timelines.values() if tl["outcome"] == "picked"]
    # Arm time: the pick's first to last action phase (the fruit's own timeline also holds later events,
    # e.g. `fruit_unloaded` when the bin is emptied into a crate).
    servo_s = [tl["phases"][-1]["end_s"] - tl["phases"][0]["start_s"] for tl in picked if tl.get("phases")]
    servo_s = [v for v in servo_s if math.isfinite(v)]
    return {
        "n": len(cycles),
        "mean_s": float(np.mean(cycles)),
        "median_s": float(np.median(cycles)),
        "cycles_s": [float(c) for c in cycles],
        "arm_time_per_pick_s": _stats(servo_s),
    }


def servo_curves(data: RunData) -> dict[str, dict[str, list[float]]]:
    """Per fruit: t (s from its first sample), pixel error, e_u, e_v, depth estimate, time bound."""
    curves: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for t, fid, _phase, _ctrl, e_v, pix, depth, bound in data.servo:
        if not fid or not math.isfinite(pix):
            continue
        c = curves[fid]
        t0 = c["t_abs"][0] if c["t_abs"] else t
        c["t_abs"].append(t)
        c["t"].append(t - t0)
        c["pixel_error"].append(pix)
        c["e_u"].append(e_v[0] if len(e_v) > 0 else math.nan)
        c["e_v"].append(e_v[1] if len(e_v) > 1 else math.nan)
        c["depth"].append(depth)
        c["time_bound"].append(bound)
    return {k: dict(v) for k, v in curves.items()}


def harvest_summary(
    data: RunData, timelines: dict[str, dict[str, Any]], cycles: dict[str, Any]
) -> dict[str, Any]:
    truth = data.truth_last
    ripe = [f for f in data.truth_first.values() if f.stage == STAGE_RIPE]
    reach = [reachable(data, f) for f in ripe]
    ripe_reachable = [f for f, r in zip(ripe, reach) if r is None or r]
    in_bin_ripe = [
        f for f in ripe_reachable if truth.get(f.id) is not None and truth[f.id].state == STATE_IN_BIN
    ]
    unripe_picked = [
        f.id
        for f in data.truth_first.values()
        if f.stage != STAGE_RIPE and truth.get(f.id) is not None and truth[f.id].state != STATE_ATTACHED
    ]
    failed: dict[str, int] = defaultdict(int)
    collateral: dict[str, int] = defaultdict(int)
    for tl in timelines.values():
        if tl["outcome"] == "failed":
            (failed if tl["attempted"] else collateral)[tl["reason"]] += 1
    last_status = data.statuses[-1][1] if data.statuses else {}
    in_bin_all = sum(1 for f in truth.values() if f.state == STATE_IN_BIN)
    return {
        "fruits_total": len(data.truth_first),
        "fruits_ripe": len(ripe),
        "fruits_ripe_reachable": len(ripe_reachable),
        "reachability": "geometric (Shi eq. 7 box, lift range) vs chassis track"
        if any(r is not None for r in reach)
        else "no track in bag: every ripe fruit counted",
        "picked": in_bin_all,
        "picked_ripe_reachable": len(in_bin_ripe),
        "success_rate": (len(in_bin_ripe) / len(ripe_reachable)) if ripe_reachable else None,
        "unripe_picked": len(unripe_picked),
        "unripe_picked_ids": unripe_picked,
        "attempted": sum(1 for tl in timelines.values() if tl["attempted"]),
        # The planner's reasons come from the Pick results (authoritative); ours from events and phases.
        "failed_by_reason": dict(last_status.get("failed_by_reason", {}) or {}) or dict(failed),
        "failed_by_reason_observed": dict(failed),
        # Fruit never sent but moved by the robot (knocked off, dropped from a neighbour's pick).
        "collateral": dict(collateral),
        "mean_cycle_s": cycles.get("mean_s"),
        "driving_share": last_status.get("driving_share"),
        "sim_duration_s": max([t for t, *_ in data.odom] + [t for t, *_ in data.events] or [0.0]),
    }


# A planner track within this of a missed fruit is taken as its track: 6 cm for stereo tracks (errors
# 0.2-0.8 cm), 10 cm for fixed-camera-only ones (size-prior depth: p90 7.7 cm in the citrus canopy).
MISS_GATE_M = 0.06
MISS_GATE_FIXED_M = 0.10


def _miss_category(track: dict[str, Any]) -> str:
    status = str(track.get("status", ""))
    why = str(track.get("why_not", ""))
    if status == "failed":
        last = (track.get("reasons") or [""])[-1]
        return f"failed {str(last).split(':', 1)[0]}".strip()
    if status == "skipped":
        return "skipped: " + why.split(":", 1)[-1].strip()
    if status == "picked":
        return "its track was picked (another fruit went to the bin)"
    if status == "pending":
        if why.startswith("stage"):
            return "stage vote not ripe"
        if "views" in why:
            return "too few views"
        return "pending at the end" if not why else why
    return status or "unknown"


def missed_fruit(data: RunData) -> dict[str, Any]:
    """Why each ripe reachable fruit that is not in the bin was missed, from the planner's last
    planner/tracks snapshot (matched by position, evaluation only): never detected (no track within
    MISS_GATE_M), or its track's status and reason."""
    truth = data.truth_last
    ripe = [f for f in data.truth_first.values() if f.stage == STAGE_RIPE]
    missed = [f for f in ripe if reachable(data, f) in (None, True)
              and not (truth.get(f.id) is not None and truth[f.id].state == STATE_IN_BIN)]
    doc = data.tracks
    if not doc:
        return {"available": False, "fruit": [f.id for f in missed]}
    tracks = [t for t in doc.get("tracks", []) if t.get("status") != "merged" and t.get("xyz") is not None]
    same_frame = str(doc.get("frame", "map")) in (data.truth_frame, "map", "odom")
    xyz = np.asarray([t["xyz"] for t in tracks], dtype=float).reshape(-1, 3)
    gates = np.asarray([MISS_GATE_FIXED_M if set(t.get("sources") or ()) == {"fixed"} else MISS_GATE_M
                        for t in tracks], dtype=float)
    rows: list[dict[str, Any]] = []
    by_reason: dict[str, int] = defaultdict(int)
    for f in missed:
        d = np.linalg.norm(xyz - f.position, axis=1) if len(xyz) and same_frame else np.zeros(0)
        k = int(np.argmin(np.where(d <= gates, d, np.inf))) if len(d) else -1
        row: dict[str, Any]
        if k < 0 or d[k] > gates[k]:
            k = int(np.argmin(d)) if len(d) else -1
            category = "not detected"
            row = {"id": f.id, "category": category, "track": None,
                   "nearest_track_m": round(float(d[k]), 3) if k >= 0 else None}
        else:
            t = tracks[k]
            category = _miss_category(t)
            row = {"id": f.id, "category": category, "track": t.get("id"),
                   "track_error_m": round(float(d[k]), 3), "status": t.get("status"),
                   "why_not": t.get("why_not"), "n_obs": t.get("n_obs"), "min_ahead_m": t.get("min_ahead_m")}
        rows.append(row)
        by_reason[category] += 1
    return {"available": True, "fruit": rows, "by_reason": dict(by_reason)}


def analyse(data: RunData) -> dict[str, Any]:
    """All metrics of a run (JSON-serialisable; NaN where unknown)."""
    timelines = fruit_timelines(data)
    cycles = cycle_times(data, timelines)
    rang = ranging(data)
    present = {k: any(data.counts.get(t, 0) or data.counts.get("/" + _norm(t), 0) for t in ts)
               for k, ts in TOPICS.items()}  # fmt: skip
    return {
        "bag": {"duration_s": data.duration_s, "messages": sum(data.counts.values()), "topics": data.counts},
        "present": present,
        "harvest": harvest_summary(data, timelines, cycles),
        "cycle_times": cycles,
        "missed": missed_fruit(data),
        "fruits": timelines,
        "ranging": {
            k: ({kk: vv for kk, vv in v.items() if kk != "samples"} if isinstance(v, dict) else v)
            for k, v in rang.get("sources", {}).items()
        }
        if rang.get("available")
        else rang,
        "ripeness_confusion": confusion(rang) if rang.get("available") else {},
        "servo": {
            fid: {"samples": len(c["t"]), "final_pixel_error": c["pixel_error"][-1]}
            for fid, c in servo_curves(data).items()
        },  # fmt: skip
    }
