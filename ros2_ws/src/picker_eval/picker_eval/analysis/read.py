"""Decode a bag's analysis topics into a RunData (rosbags, the bag's own schemas; images and other topics are
not even decompressed).

Time base: message header stamps (sim time when a simulator runs) where a message has a header; for the
others the log time is mapped onto the same base through the recorded `/clock` (or used as is).
A fleet robot's bag (`namespace`, e.g. robot1): its topics are /robot1/..., its clock and transforms
/robot1/clock and /robot1/tf, its frames robot1/...; both prefixes are taken off, so the analysis sees the
names of a single robot's bag.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from picker_core.robot_config import JOINT_NAMES
from picker_core.transforms import quaternion_to_matrix

from .planner_docs import status_doc, tracks_doc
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
    namespace: str = "",
) -> RunData:
    """Decode the analysis topics of `bag` (others, e.g. images, are not even decompressed); `namespace`:
    the robot's, taken off its topic and frame names."""
    try:
        from rosbags.highlevel import AnyReader
    except ImportError as exc:  # pragma: no cover - rosbags is a project requirement
        raise BagAnalysisError(f"rosbags is not installed: {exc}") from None
    wanted = {norm_topic(t): key for key, topics in TOPICS.items() for t in topics}
    ns = namespace.strip("/")
    local = _local_name(ns)
    data = RunData()
    clock_pairs: list[tuple[int, float]] = []
    pending_log: list[tuple[str, int, Any]] = []
    with AnyReader([bag]) as reader:
        data.counts = {("/" + local(norm_topic(c.topic))) if ns else c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if local(norm_topic(c.topic)) in wanted]
        total = sum(c.msgcount for c in conns)
        start_ns = reader.start_time if reader.message_count else 0
        data.duration_s = max(0.0, (reader.end_time - start_ns) * 1e-9) if reader.message_count else 0.0
        done = 0
        # An empty list would make rosbags read every connection.
        for conn, log_ns, raw in reader.messages(connections=conns) if conns else ():
            msg: Any = reader.deserialize(raw, conn.msgtype)
            key = wanted[local(norm_topic(conn.topic))]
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
                doc = tracks_doc(msg)
                if doc is not None:
                    data.tracks = doc
                continue
            _ingest(data, key, local(norm_topic(conn.topic)), msg, log_ns, start_ns, local)
        if progress is not None:
            progress(total, total)
    to_time = _log_time_mapper(clock_pairs, start_ns)
    for key, log_ns, msg in pending_log:
        if key == "status":
            status = status_doc(msg)
            if status is not None:
                data.statuses.append((to_time(log_ns), status))
    return data


def _local_name(ns: str) -> Callable[[str], str]:
    """A name without the robot's prefix `ns/` (identity without a namespace)."""
    prefix = f"{ns}/" if ns else ""
    return lambda name: name[len(prefix):] if prefix and name.startswith(prefix) else name


def _log_time_mapper(clock_pairs: Sequence[tuple[int, float]], start_ns: int) -> Callable[[int], float]:
    if len(clock_pairs) >= 2:
        logs = np.array([p[0] for p in clock_pairs], dtype=np.float64)
        sims = np.array([p[1] for p in clock_pairs])
        return lambda ns: float(np.interp(float(ns), logs, sims))
    return lambda ns: (ns - start_ns) * 1e-9


def _ingest(data: RunData, key: str, topic: str, msg: Any, log_ns: int, start_ns: int,
            local: Callable[[str], str] = lambda n: n) -> None:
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
                    local(str(msg.header.frame_id)),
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
    elif key == "joints":
        q = dict(zip(msg.name, msg.position))
        if all(n in q for n in JOINT_NAMES):
            data.joints.append((t_s, tuple(float(q[n]) for n in JOINT_NAMES)))
    elif key == "tf":
        static = norm_topic(topic) == "tf_static"
        for tr in msg.transforms:
            ts = float(tr.header.stamp.sec) + 1e-9 * float(tr.header.stamp.nanosec)
            data.tf_edges[local(str(tr.child_frame_id))].append(
                (ts, local(str(tr.header.frame_id)), _transform_matrix(tr.transform), static)
            )
    elif key == "path":
        data.path_xy = [(float(ps.pose.position.x), float(ps.pose.position.y)) for ps in msg.poses]
    elif key == "stop":
        data.stops.append((t_s, float(msg.pose.position.x), float(msg.pose.position.y)))
    elif key == "feedback":
        fb = msg.feedback
        data.feedback.append((t_s, bytes(msg.goal_id.uuid).hex(), str(fb.phase), float(fb.pixel_error)))
