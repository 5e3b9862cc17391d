"""Metrics of a run from its RunData: ranging error against truth, ripeness confusion, per-fruit timelines and
outcomes, cycle times, servo error curves, the harvest summary, why ripe fruit were missed; `analyse`
gathers them into one JSON-serialisable document (metrics.json). Ground truth is used for evaluation only.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .frames import estimates_in_truth_frame
from .run_data import (
    MATCH_RADIUS_M,
    REACH_HEIGHT_M,
    REACH_LATERAL_M,
    STAGE_NAMES,
    STAGE_RIPE,
    STATE_ATTACHED,
    STATE_DROPPED,
    STATE_IN_BIN,
    STATE_NAMES,
    TOPICS,
    FruitTruth,
    RunData,
    norm_topic,
)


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
    present = {k: any(data.counts.get(t, 0) or data.counts.get("/" + norm_topic(t), 0) for t in ts)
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
