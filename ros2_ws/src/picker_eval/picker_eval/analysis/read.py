"""Decode a bag's analysis topics into a RunData (rosbags, the bag's own schemas; images and other topics are
not even decompressed).

Time base: message header stamps (sim time when a simulator runs) where a message has a header; for the
others the log time is mapped onto the same base through the recorded `/clock` (or used as is).
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from picker_core.transforms import quaternion_to_matrix

from .run_data import TOPICS, BagAnalysisError, Estimate, FruitTruth, RunData, norm_topic


def _stamp_s(msg: Any) -> float | None:
    h = getattr(msg, "header", None)
    if h is None:
        return None
    s = float(h.stamp.sec) + 1e-9 * float(h.stamp.nanosec)
    return s if s > 0.0 else None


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
    wanted = {norm_topic(t): key for key, topics in TOPICS.items() for t in topics}
    data = RunData()
    clock_pairs: list[tuple[int, float]] = []
    pending_log: list[tuple[str, int, Any]] = []
    with AnyReader([bag]) as reader:
        data.counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if norm_topic(c.topic) in wanted]
        total = sum(c.msgcount for c in conns)
        start_ns = reader.start_time if reader.message_count else 0
        data.duration_s = max(0.0, (reader.end_time - start_ns) * 1e-9) if reader.message_count else 0.0
        done = 0
        for conn, log_ns, raw in reader.messages(connections=conns):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            key = wanted[norm_topic(conn.topic)]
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
        static = norm_topic(topic) == "tf_static"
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
