"""Bac et al. 2014 performance indicators of one run, per fruit and over two denominators (evaluation only).

Per truth fruit (`fruit_outcomes`), from the bag:
- in_reach: the robot's kinematics can pick it from a stop its planner could choose (analysis.reach), or
  it was picked (in reach by definition);
- localised: the planner's fruit map ended with a track of its own: a planner/tracks entry whose nearest
  fruit it is, within MISS_GATE_M (MISS_GATE_FIXED_M for a fixed-camera-only track); one track localises
  one fruit, so two touching fruit seen as one are one localised fruit. Without planner/tracks: an
  estimate nearest to it within MISS_GATE_M in the truth frame. A fruit an attempt grasped is localised;
- attempted: a Pick goal went to it: an attempt (arm/servo_state fruit id) grasped it first, or the
  attempt's track lies within the gate of it (nearest fruit);
- detached: the simulator reported `fruit_detached` or it ended off its plant (detached, in_bin, dropped);
- harvested: it ended in the bin;
- damaged: it ended on the ground (`fruit_dropped`, or final state dropped): `dropped` when a grasp held it
  before, `knocked off` when nothing grasped it. The simulator has no squeeze model (the grasp is a
  friction hold), so no fruit counts as squeezed.

Indicators (`bac_indicators`), each k of n with its Wilson 95 % interval, over each denominator D of ripe
fruit: `attempted` (ripe fruit a goal went to) and `in_reach` (ripe fruit in reach):
- localisation = localised in D / |D|;
- detachment = detached in D / |D|; detachment_of_localised = detached / localised in D (Bac's form);
- harvest = harvested in D / |D| (the success rate over in_reach);
- damage = damaged in D / |D|;
plus harvest over all ripe fruit, cycle time (sim s per harvested fruit, driving included; arm s per
attempt) and throughput (harvested ripe fruit per hour of the run's sim time).
Held by tests/unit/test_eval_indicators.py.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from picker_core.stats import wilson

from .frames import estimates_in_truth_frame
from .reach import ReachModel, fruit_reach, segments, track_polyline
from .run_data import STAGE_RIPE, STATE_DETACHED, STATE_DROPPED, STATE_IN_BIN, STATE_NAMES, RunData

# A planner track within this of a truth fruit is that fruit's: 6 cm for stereo tracks (errors 0.2-0.8 cm),
# 10 cm for fixed-camera-only ones (size-prior depth: p90 7.7 cm in the citrus canopy).
MISS_GATE_M = 0.06
MISS_GATE_FIXED_M = 0.10
DENOMINATORS = ("attempted", "in_reach")


@dataclass
class FruitOutcome:
    id: str
    stage: int
    in_reach: bool | None  # None: no path or track in the bag to judge it by
    reach_reason: str
    localised: bool
    attempted: bool
    attempts: int
    grasped: bool
    detached: bool
    harvested: bool
    damaged: bool
    damage: str  # '', 'dropped', 'knocked off'
    final_state: str

    @property
    def ripe(self) -> bool:
        return self.stage == STAGE_RIPE


def _track_gate(track: dict[str, Any]) -> float:
    return MISS_GATE_FIXED_M if set(track.get("sources") or ()) == {"fixed"} else MISS_GATE_M


def _tracks(data: RunData) -> list[dict[str, Any]]:
    doc = data.tracks
    if not doc or str(doc.get("frame", "map")) not in (data.truth_frame, "map", "odom"):
        return []
    return [t for t in doc.get("tracks", []) if t.get("xyz") is not None and len(t["xyz"]) == 3]


def _nearest(ids: list[str], pts: np.ndarray, xyz: Iterable[float], gate: float) -> str | None:
    if not ids:
        return None
    d = np.linalg.norm(pts - np.asarray(list(xyz), dtype=float), axis=1)
    j = int(np.argmin(d))
    return ids[j] if d[j] <= gate else None


def fruit_outcomes(data: RunData, timelines: dict[str, dict[str, Any]],
                   model: ReachModel | None) -> dict[str, FruitOutcome]:
    """Every truth fruit's outcome (see the module docstring); `model` None: reach not judged."""
    truth0, last = data.truth_first, data.truth_last
    ids = sorted(truth0)
    pts = np.array([truth0[i].position for i in ids]).reshape(-1, 3)
    kinds: dict[str, set[str]] = {i: set() for i in ids}
    for _t, kind, fid, _d in data.events:
        if fid in kinds:
            kinds[fid].add(kind)
    tracks = _tracks(data)
    by_track = {str(t.get("id")): t for t in tracks}
    localised: set[str] = set()
    if tracks:
        for t in tracks:
            if t.get("status") == "merged":
                continue
            tid = _nearest(ids, pts, t["xyz"], _track_gate(t))
            if tid is not None:
                localised.add(tid)
    else:
        for _e, p in estimates_in_truth_frame(data):
            tid = _nearest(ids, pts, p, MISS_GATE_M)
            if tid is not None:
                localised.add(tid)
    attempts: dict[str, int] = {}
    for key, tl in timelines.items():
        if not tl.get("attempted"):
            continue
        tid = tl.get("truth_id")
        if tid is None and key in by_track:
            tid = _nearest(ids, pts, by_track[key]["xyz"], _track_gate(by_track[key]))
        if tid is not None:
            attempts[tid] = attempts.get(tid, 0) + 1
    segs = segments(data.path_xy) if len(data.path_xy) >= 2 else segments(track_polyline(data.odom))
    out: dict[str, FruitOutcome] = {}
    for fid in ids:
        f0, f1 = truth0[fid], last.get(fid, truth0[fid])
        k = kinds[fid]
        harvested = f1.state == STATE_IN_BIN or "fruit_in_bin" in k
        grasped = "fruit_grasped" in k
        detached = "fruit_detached" in k or f1.state in (STATE_DETACHED, STATE_IN_BIN, STATE_DROPPED)
        damaged = not harvested and ("fruit_dropped" in k or f1.state == STATE_DROPPED)
        if model is None or not segs:
            reach, why = (True if harvested else None), ("picked" if harvested else "no path in the bag")
        elif harvested:
            reach, why = True, "picked"
        else:
            r = fruit_reach(model, segs, f0.position) if f0.stage == STAGE_RIPE else None
            reach, why = (None, "not ripe") if r is None else (r.in_reach, r.reason)
        out[fid] = FruitOutcome(
            id=fid, stage=f0.stage, in_reach=reach, reach_reason=why,
            localised=fid in localised or grasped or harvested, attempted=fid in attempts,
            attempts=attempts.get(fid, 0), grasped=grasped, detached=detached, harvested=harvested,
            damaged=damaged, damage=("dropped" if grasped else "knocked off") if damaged else "",
            final_state=STATE_NAMES.get(f1.state, str(f1.state)),
        )
    return out


def rate(k: int, n: int) -> dict[str, Any]:
    """k of n with the rate and its Wilson 95 % interval (None when n = 0)."""
    w = wilson(k, n)
    ok = n > 0
    return {"k": k, "n": n, "rate": w.value if ok else None, "ci95": w.as_list() if ok else None}


def _over(fruit: list[FruitOutcome]) -> dict[str, Any]:
    loc = [f for f in fruit if f.localised]
    return {
        "n": len(fruit),
        "localisation": rate(len(loc), len(fruit)),
        "detachment": rate(sum(f.detached for f in fruit), len(fruit)),
        "detachment_of_localised": rate(sum(f.detached for f in loc), len(loc)),
        "harvest": rate(sum(f.harvested for f in fruit), len(fruit)),
        "damage": rate(sum(f.damaged for f in fruit), len(fruit)),
    }


def run_span_s(data: RunData) -> tuple[float, float] | None:
    """(first, last) sim time of the run: chassis, arm and simulator samples."""
    times = [o[0] for o in data.odom] + [s[0] for s in data.servo] + [e[0] for e in data.events]
    times = [t for t in times if math.isfinite(t)]
    return (min(times), max(times)) if times else None


def bac_indicators(data: RunData, outcomes: dict[str, FruitOutcome],
                   timelines: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """The indicators of the module docstring, JSON-serialisable."""
    ripe = [f for f in outcomes.values() if f.ripe]
    judged = all(f.in_reach is not None for f in ripe)
    groups = {
        "attempted": [f for f in ripe if f.attempted],
        "in_reach": [f for f in ripe if f.in_reach in (True, None)],
    }
    harvested = sum(f.harvested for f in ripe)
    span = run_span_s(data)
    duration = span[1] - span[0] if span else 0.0
    arm = [tl["phases"][-1]["end_s"] - tl["phases"][0]["start_s"]
           for tl in timelines.values() if tl.get("attempted") and tl.get("phases")]
    arm = [v for v in arm if math.isfinite(v)]
    attempts = sum(1 for tl in timelines.values() if tl.get("attempted"))
    return {
        "reach_judged": judged,
        **{name: _over(fr) for name, fr in groups.items()},
        "all_ripe": {"n": len(ripe), "harvest": rate(harvested, len(ripe))},
        "collateral_damage": sum(f.damaged for f in outcomes.values() if not f.ripe or not f.attempted),
        "cycle_time": {
            "run_s": duration,
            "per_harvested_s": duration / harvested if harvested else None,
            "per_attempt_s": duration / attempts if attempts else None,
            "arm_per_attempt_s": float(np.mean(arm)) if arm else None,
            "attempts": attempts,
        },
        "fruit_per_hour": 3600.0 * harvested / duration if duration > 0 else None,
    }


def outcomes_json(outcomes: dict[str, FruitOutcome]) -> dict[str, dict[str, Any]]:
    """Per fruit, for metrics.json (fruit-level pairing of runs on the same seed)."""
    return {fid: {k: v for k, v in asdict(o).items() if k != "id"} for fid, o in outcomes.items()}


__all__ = ["DENOMINATORS", "FruitOutcome", "bac_indicators", "fruit_outcomes", "outcomes_json", "rate",
           "run_span_s"]
