"""The harvest's state as plain data, so that a restarted planner resumes the aisle where it was (pure).

`snapshot(manager)` is a JSON-ready dict: the fruit map (every track, fused position and information, stage
votes, status, attempts and reasons), where the mission is (phase, leg, target, the picks of the stop, the
outstanding goal with its UUID), the survey and stop bookkeeping and the run's counters. `restore(manager,
doc)` puts it into a freshly built manager of the same configuration and cruise path: a harvest that was
running resumes by itself (picking at the stop it stood at, re-driving to its target, or surveying again),
no fruit is re-picked (picked and failed tracks stay so) or skipped (pending ones stay pending), and the
outstanding goal stays outstanding, for the node to ask the arm for its result. Times are of the clock the
manager was driven with (ROS time: the simulator's clock keeps running across a restart).
Version mismatch or a different cruise path raise PlanningError. Tests: tests/unit/test_planning_persist.py.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

from picker_core.planning.cruise import Leg, Polyline
from picker_core.planning.errors import PlanningError
from picker_core.planning.fruit_map import FruitMap, Track, TrackStatus
from picker_core.planning.picks import Pending

if TYPE_CHECKING:
    from picker_core.planning.harvest import HarvestManager

VERSION = 1


def _f(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _uf(v: Any) -> float:
    return math.nan if v is None else float(v)


def _inf(v: Any) -> float:
    return math.inf if v is None else float(v)


def track_doc(tr: Track) -> dict[str, Any]:
    return {
        "id": tr.id, "position": [float(v) for v in tr.position], "weight": tr.weight, "n_obs": tr.n_obs,
        "stage_votes": {str(k): v for k, v in tr.stage_votes.items()}, "ripeness": tr.ripeness,
        "diameter": _f(tr.diameter), "confidence": tr.confidence, "sources": sorted(tr.sources),
        "first_seen_s": tr.first_seen_s, "last_seen_s": tr.last_seen_s, "min_range_m": _f(tr.min_range_m),
        "min_ahead_m": _f(tr.min_ahead_m), "info": None if tr.info is None else tr.info.tolist(),
        "merged_into": tr.merged_into, "status": tr.status.value, "attempts": tr.attempts,
        "reasons": list(tr.reasons),
    }


def track_of(d: dict[str, Any]) -> Track:
    return Track(
        id=str(d["id"]), position=np.asarray(d["position"], dtype=float), weight=float(d["weight"]),
        n_obs=int(d["n_obs"]), stage_votes={int(k): float(v) for k, v in d["stage_votes"].items()},
        ripeness=float(d["ripeness"]), diameter=_uf(d["diameter"]), confidence=float(d["confidence"]),
        sources=set(d["sources"]), first_seen_s=float(d["first_seen_s"]), last_seen_s=float(d["last_seen_s"]),
        min_range_m=_inf(d["min_range_m"]), min_ahead_m=_inf(d["min_ahead_m"]),
        info=None if d["info"] is None else np.asarray(d["info"], dtype=float),
        merged_into=d["merged_into"], status=TrackStatus(d["status"]), attempts=int(d["attempts"]),
        reasons=[str(r) for r in d["reasons"]],
    )


def fruit_map_doc(fmap: FruitMap) -> dict[str, Any]:
    return {"next": fmap._next, "revision": fmap.revision, "tracks": [track_doc(t) for t in fmap.tracks()]}


def restore_fruit_map(fmap: FruitMap, doc: dict[str, Any]) -> None:
    fmap._tracks = {t.id: t for t in (track_of(d) for d in doc["tracks"])}
    fmap._next = int(doc["next"])
    fmap.revision = int(doc["revision"]) + 1  # a restored map is published again


def _legs_key(legs: list[Leg]) -> list[list[list[float]]]:
    return [np.round(leg.line.points, 4).tolist() for leg in legs]


def snapshot(m: HarvestManager) -> dict[str, Any]:
    """The manager's state as a JSON-ready dict."""
    pq, pend, t = m.picks, m.picks.pending, m.tally
    return {
        "version": VERSION,
        "legs": _legs_key(m.legs),
        "phase": m.phase.value,
        "needs_begin": m._needs_begin,
        "leg": m._leg,
        "start_leg": None if m._start_leg is None else m._start_leg.line.points.tolist(),
        "target_s": m._target_s,
        "picks_on_arrival": list(m._picks_on_arrival),
        "queue": list(pq.queue),
        "pending": None if pend is None else {
            "fruit_id": pend.fruit_id, "t_sent": pend.t_sent, "goal_id": pend.goal_id,
            "accepted": pend.accepted, "last_phase": pend.last_phase, "cancel_reason": pend.cancel_reason},
        "arm_losses": dict(pq.arm_losses), "refusals": dict(pq.refusals), "lost_goals": dict(pq.lost_goals),
        "held_lost": pq.held_lost, "arm_lost": pq.wait_arm_since is not None,
        "survey_last_s": m.survey.last_s, "picked_since": m.survey.picked_since,
        "look_backs": [[k[0], k[1], v] for k, v in m.stop_planner._look_backs.items()],
        "repositioned": sorted(m.stop_planner._repositioned), "deferred": sorted(m.stop_planner._deferred),
        "tally": {"message": t.message, "stops": t.stops, "surveys": t.surveys, "moving_surveys": t.moving_surveys,
                  "late_arrays": t.late_arrays, "phase_time_s": dict(t.phase_time_s),
                  "failed_by_reason": dict(t.failed_by_reason), "attempts_log": [list(a) for a in t.attempts_log]},
        "arm_wait_timeouts": m.arm.timeouts,
        "fruit_map": fruit_map_doc(m.fruit_map),
    }


def restore(m: HarvestManager, doc: dict[str, Any], t_s: float) -> str:
    """Put `doc` (a snapshot) into the fresh manager `m` at time `t_s`; returns what it resumes, for the log."""
    from picker_core.planning.harvest import Phase

    if doc.get("version") != VERSION:
        raise PlanningError(f"planner state version {doc.get('version')!r}, expected {VERSION}")
    if doc.get("legs") != _legs_key(m.legs):
        raise PlanningError("planner state is of another cruise path (aisle map): not resumed")
    try:
        restore_fruit_map(m.fruit_map, doc["fruit_map"])
        ta = doc["tally"]
        t = m.tally
        t.message, t.stops, t.surveys = str(ta["message"]), int(ta["stops"]), int(ta["surveys"])
        t.moving_surveys, t.late_arrays = int(ta["moving_surveys"]), int(ta["late_arrays"])
        t.phase_time_s.update({k: float(v) for k, v in ta["phase_time_s"].items()})
        t.failed_by_reason = {k: int(v) for k, v in ta["failed_by_reason"].items()}
        t.attempts_log = [(float(a[0]), str(a[1]), str(a[2]), str(a[3])) for a in ta["attempts_log"]]
        m.arm.timeouts = int(doc["arm_wait_timeouts"])
        m._leg = int(doc["leg"])
        pts = doc["start_leg"]
        m._start_leg = None if pts is None else Leg(Polyline(pts), None, "to start")
        m._target_s = None if doc["target_s"] is None else float(doc["target_s"])
        m.survey.last_s = None if doc["survey_last_s"] is None else float(doc["survey_last_s"])
        m.survey.picked_since = bool(doc["picked_since"])
        sp = m.stop_planner
        sp._look_backs = {(int(a), int(b)): int(v) for a, b, v in doc["look_backs"]}
        sp._repositioned, sp._deferred = set(doc["repositioned"]), set(doc["deferred"])
        pq = m.picks
        pq.arm_losses = {k: int(v) for k, v in doc["arm_losses"].items()}
        pq.refusals = {k: int(v) for k, v in doc["refusals"].items()}
        pq.lost_goals = {str(k): str(v) for k, v in doc["lost_goals"].items()}
        pq.held_lost = doc["held_lost"]
        if doc["arm_lost"] or pq.held_lost is not None:
            pq.wait_arm_since = t_s
        phase = Phase(doc["phase"])
        picks = [f for f in doc["picks_on_arrival"] if f in m.fruit_map]
        queue = [f for f in doc["queue"] if f in m.fruit_map]
        pd = doc["pending"]
    except (KeyError, TypeError, ValueError) as exc:
        raise PlanningError(f"planner state unreadable: {exc!r}") from exc
    if pd is not None and pd["fruit_id"] in m.fruit_map and not pd["cancel_reason"]:
        pq.pending = Pending(str(pd["fruit_id"]), float(pd["t_sent"]), goal_id=str(pd["goal_id"]),
                             t_accepted=t_s if pd["accepted"] else math.nan, last_phase=str(pd["last_phase"]))
    elif pd is not None and pd["fruit_id"] in m.fruit_map:
        queue.insert(0, str(pd["fruit_id"]))  # a cancel was under way: that goal ended, pick it again
    running = phase in (Phase.DRIVE, Phase.SURVEY, Phase.PICK) or bool(doc["needs_begin"])
    if phase == Phase.DONE:
        m.phase = Phase.DONE
        return "harvest already complete"
    if phase == Phase.STOPPED or not running:
        m.phase = phase
        m._picks_on_arrival = queue + [f for f in picks if f not in queue]
        return f"harvest {phase.value}: waiting for planner/start"
    if phase == Phase.PICK:
        m.phase = Phase.PICK  # the robot stands at the stop it picked at
        pq.queue = queue
        return (f"resuming the picks at this stop: {len(queue)} queued"
                + (f", goal for {pq.pending.fruit_id} outstanding" if pq.pending is not None else ""))
    # Driving or surveying: drive to the target again (0 m if there), then carry on as planned.
    m.phase = Phase.IDLE
    m._needs_begin = True
    m._picks_on_arrival = queue + [f for f in picks if f not in queue]
    m._resume_survey = phase == Phase.SURVEY
    if m._resume_survey:
        return f"resuming: survey again at the stop s={m._target_s}, then {len(m._picks_on_arrival)} pick(s)"
    return f"resuming: drive to s={m._target_s} then {len(m._picks_on_arrival)} pick(s)"
