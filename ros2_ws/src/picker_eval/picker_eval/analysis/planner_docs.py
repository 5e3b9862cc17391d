"""The planner's typed planner/status (PlannerStatus) and planner/tracks (FruitTrackArray) as the plain
documents the metrics read, and the same documents from older bags that carried them as JSON in a
std_msgs/String. Duck-typed: works on rclpy messages and on rosbags-deserialized ones alike.
"""

from __future__ import annotations

import json
import math
from typing import Any

_COUNTERS = ("stops", "surveys", "moving_surveys", "repositions", "late_arrays", "arm_wait_timeouts",
             "attempts", "tracks", "ripe_seen", "unripe_seen", "picked", "failed", "skipped", "pending_ripe")


def _stamp_s(header: Any) -> float:
    return float(header.stamp.sec) + 1e-9 * float(header.stamp.nanosec)


def _opt(v: float) -> float | None:
    return None if not math.isfinite(float(v)) else float(v)


def _json_doc(msg: Any) -> dict[str, Any] | None:
    try:
        doc = json.loads(msg.data)
    except (ValueError, TypeError):
        return None
    return doc if isinstance(doc, dict) else None


def status_doc(msg: Any) -> dict[str, Any] | None:
    """A planner/status message (typed, or a JSON String of an older bag) as its document; None if it is
    not one."""
    if hasattr(msg, "data"):
        return _json_doc(msg)
    doc: dict[str, Any] = {key: str(getattr(msg, key)) or None
                           for key in ("leg", "current_fruit", "arm_phase")}
    doc.update(phase=str(msg.phase), message=str(msg.message), odom_ok=bool(msg.odom_ok),
               aisle=None if int(msg.aisle) < 0 else int(msg.aisle), s=_opt(msg.s), target_s=_opt(msg.target_s),
               queue=[str(q) for q in msg.queue], driving_share=float(msg.driving_share),
               stamp=_stamp_s(msg.header))
    doc.update({key: int(getattr(msg, key)) for key in _COUNTERS})
    doc["failed_by_reason"] = {str(k): int(v) for k, v in zip(msg.failed_reasons, msg.failed_counts)}
    doc["phase_time_s"] = {str(k): float(v) for k, v in zip(msg.phase_names, msg.phase_time_s)}
    return doc


def tracks_doc(msg: Any) -> dict[str, Any] | None:
    """A planner/tracks message (typed, or a JSON String of an older bag) as {stamp, revision, frame,
    tracks: [{id, xyz, stage, status, why_not, ...}]}; None if it is not one."""
    if hasattr(msg, "data"):
        doc = _json_doc(msg)
        return doc if doc is not None and isinstance(doc.get("tracks"), list) else None
    tracks = []
    for t in msg.tracks:
        p = t.position
        tracks.append({
            "id": str(t.id), "xyz": [float(p.x), float(p.y), float(p.z)], "stage": int(t.stage),
            "diameter": _opt(t.diameter), "n_obs": int(t.n_obs), "sources": [str(s) for s in t.sources],
            "min_ahead_m": _opt(t.min_ahead_m), "status": str(t.status), "attempts": int(t.attempts),
            "merged_into": str(t.merged_into) or None, "pickable": bool(t.pickable), "why_not": str(t.why_not),
            "reasons": [str(r) for r in t.reasons],
        })
    return {"stamp": _stamp_s(msg.header), "revision": int(msg.revision), "frame": str(msg.header.frame_id),
            "tracks": tracks}
