"""Bags built without a ROS graph for the bag tests: a synthetic harvest run with known answers.

`synthetic_run(path)` writes a bag with the project's topics (truth, estimates with known offsets, events,
servo_state, gripper/state, odom, /tf, planner status) and returns the facts the analysis must recover.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from picker_bag.qos import DURABILITY_TRANSIENT_LOCAL, RELIABILITY_BEST_EFFORT, QosSpec
from picker_bag.types import TypeRegistry
from picker_bag.writer import BagSummary, TopicSpec, WriterOptions, write_bag

T0_NS = 1_000_000_000_000  # log time of sim time 0 (the recorder's clock is not sim time here)


@dataclass(frozen=True)
class SyntheticFacts:
    ripe_reachable: int
    picked: int
    unripe_picked: int
    stereo_offset_cm: float
    fixed_offset_cm: float
    cycles_s: tuple[float, ...]
    summary: BagSummary


class _Builder:
    def __init__(self, reg: TypeRegistry) -> None:
        self.reg = reg
        self.ts = reg.store
        self.msgs: list[tuple[str, int, bytes]] = []
        self.types: dict[str, str] = {}

    def t(self, name: str) -> Any:
        self.reg.ensure(name)
        return self.ts.types[name]

    def stamp(self, t_s: float) -> Any:
        ns = int(round(t_s * 1e9))
        return self.t("builtin_interfaces/msg/Time")(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)

    def header(self, t_s: float, frame: str) -> Any:
        return self.t("std_msgs/msg/Header")(stamp=self.stamp(t_s), frame_id=frame)

    def add(self, topic: str, msgtype: str, t_s: float, msg: Any) -> None:
        self.types[topic] = msgtype
        self.msgs.append((topic, T0_NS + int(round(t_s * 1e9)), bytes(self.ts.serialize_cdr(msg, msgtype))))

    def fruit(self, fid: str, xyz: Any, stage: int, state: int, source: str) -> Any:
        p = self.t("geometry_msgs/msg/Point")(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))
        return self.t("picker_interfaces/msg/Fruit")(
            id=fid,
            position=p,
            diameter=0.07,
            ripeness=0.9 if stage == 2 else 0.2,
            stage=stage,
            confidence=1.0,
            source=source,
            state=state,
        )


# (id, position in map, stage); t6 is ripe but out of the lift's reach (z 2.5 m).
FRUITS = [
    ("t0", (1.0, -0.40, 0.80), 2),
    ("t1", (1.3, -0.40, 0.85), 2),
    ("t2", (1.6, -0.42, 0.90), 2),
    ("t3", (1.9, -0.38, 0.95), 2),
    ("t4", (1.45, -0.40, 0.90), 0),
    ("t5", (2.2, 0.40, 1.00), 1),
    ("t6", (1.2, 0.40, 2.50), 2),
]
# Picks: (fruit, start s, outcome) with outcome in bin / dropped / not detached.
PICKS = [("t0", 2.0, "in_bin"), ("t1", 6.0, "in_bin"), ("t2", 10.0, "dropped"), ("t3", 14.0, "released")]


def synthetic_run(path: Path, registry: TypeRegistry | None = None) -> SyntheticFacts:
    reg = registry or TypeRegistry()
    b = _Builder(reg)
    state = {fid: 1 for fid, _, _ in FRUITS}
    duration = 20.0
    # Chassis: 0.1 m/s along +x on y = 0 from t = 0; odom and /tf at 10 Hz, map->odom identity.
    quat = b.t("geometry_msgs/msg/Quaternion")
    for k in range(int(duration * 10) + 1):
        t = k / 10.0
        x = min(0.1 * t, 1.6)
        pose = b.t("geometry_msgs/msg/Pose")(
            position=b.t("geometry_msgs/msg/Point")(x=x, y=0.0, z=0.0),
            orientation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        )
        odom = b.t("nav_msgs/msg/Odometry")(
            header=b.header(t, "odom"),
            child_frame_id="base_link",
            pose=b.t("geometry_msgs/msg/PoseWithCovariance")(pose=pose, covariance=np.zeros(36)),
            twist=b.t("geometry_msgs/msg/TwistWithCovariance")(
                twist=b.t("geometry_msgs/msg/Twist")(
                    linear=b.t("geometry_msgs/msg/Vector3")(x=0.1, y=0.0, z=0.0),
                    angular=b.t("geometry_msgs/msg/Vector3")(x=0.0, y=0.0, z=0.0),
                ),
                covariance=np.zeros(36),
            ),
        )
        b.add("/odom", "nav_msgs/msg/Odometry", t, odom)
        tr = b.t("geometry_msgs/msg/Transform")(
            translation=b.t("geometry_msgs/msg/Vector3")(x=x, y=0.0, z=0.0),
            rotation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        )
        ident = b.t("geometry_msgs/msg/Transform")(
            translation=b.t("geometry_msgs/msg/Vector3")(x=0.0, y=0.0, z=0.0),
            rotation=quat(x=0.0, y=0.0, z=0.0, w=1.0),
        )
        ts_ = b.t("geometry_msgs/msg/TransformStamped")
        tfm = b.t("tf2_msgs/msg/TFMessage")(
            transforms=[
                ts_(header=b.header(t, "odom"), child_frame_id="base_link", transform=tr),
                ts_(header=b.header(t, "map"), child_frame_id="odom", transform=ident),
            ]
        )
        b.add("/tf", "tf2_msgs/msg/TFMessage", t, tfm)
    # Estimates at t = 0.5 s (robot at x = 0.05 m), in base_link: stereo +1 cm in x, fixed +2 cm in y.
    # The turning fruit t5 is called ripe by stereo (one confusion-matrix error).
    for source, topic, offset in (
        ("stereo", "/global/stereo/fruits", (0.01, 0, 0)),
        ("fixed", "/global/fixed/fruits", (0, 0.02, 0)),
    ):
        for k in range(3):
            t = 0.5 + 0.001 * k
            robot = np.array([0.1 * t, 0.0, 0.0])
            fr = []
            for fid, xyz, stage in FRUITS:
                est_stage = 2 if (source == "stereo" and fid == "t5") else stage
                fr.append(b.fruit("", np.array(xyz) - robot + np.array(offset), est_stage, 0, source))
            b.add(
                topic,
                "picker_interfaces/msg/FruitArray",
                t,
                b.t("picker_interfaces/msg/FruitArray")(header=b.header(t, "base_link"), fruits=fr),
            )
    event = b.t("picker_interfaces/msg/Event")
    servo = b.t("picker_interfaces/msg/ServoState")
    grip = b.t("picker_interfaces/msg/GripperState")
    events: list[tuple[float, str, str]] = []
    for fid, t_start, outcome in PICKS:
        phases = [
            ("rotation", 0.5),
            ("servo", 1.5),
            ("grasp", 0.4),
            ("detach", 0.5),
            ("store", 0.6),
            ("release", 0.3),
        ]
        t = t_start
        for phase, dur in phases:
            n = int(dur * 30)
            for k in range(n):
                tt = t + k / 30.0
                e = 40.0 * math.exp(-3.0 * (tt - t_start))
                b.add(
                    "/arm/servo_state",
                    "picker_interfaces/msg/ServoState",
                    tt,
                    servo(
                        header=b.header(tt, "hand_camera_optical_frame"),
                        controller="shi_p",
                        phase=phase,
                        fruit_id=fid,
                        e_omega=np.zeros(3),
                        e_v=np.array([e, -0.5 * e, 0.0]),
                        pixel_error=e * math.sqrt(1.25),
                        depth_estimate=math.nan,
                        time_bound=math.nan,
                        joint_velocity=np.zeros(5),
                    ),
                )
            if phase == "grasp":
                events.append((t + dur, "fruit_grasped", fid))
                b.add(
                    "/gripper/state",
                    "picker_interfaces/msg/GripperState",
                    t + dur,
                    grip(
                        header=b.header(t + dur, ""),
                        state=3,
                        beam_blocked=True,
                        fruit_id=fid,
                        detail="closed",
                        finger_closure=0.8,
                    ),
                )
            if phase == "detach":
                if outcome == "released":
                    events.append((t + dur, "fruit_released", fid))
                    break
                events.append((t + dur, "fruit_detached", fid))
                state[fid] = 3
            if phase == "store" and outcome == "dropped":
                events.append((t + dur, "fruit_dropped", fid))
                state[fid] = 5
                break
            if phase == "release" and outcome == "in_bin":
                events.append((t + dur, "fruit_in_bin", fid))
                state[fid] = 4
            t += dur
    events.append((19.0, "fruit_unloaded", "t0"))  # the bin emptied into a crate: not arm time
    for t_e, kind, fid in events:
        b.add(
            "/sim/events",
            "picker_interfaces/msg/Event",
            t_e,
            event(header=b.header(t_e, "map"), kind=kind, fruit_id=fid, detail=""),
        )
    truth_state: dict[str, int] = {fid: 1 for fid, _, _ in FRUITS}
    ev_sorted = sorted(events)
    for k in range(int(duration * 2) + 1):
        t = k / 2.0
        for t_e, kind, fid in ev_sorted:
            if t_e <= t:
                truth_state[fid] = {"fruit_detached": 3, "fruit_dropped": 5, "fruit_in_bin": 4}.get(
                    kind, truth_state[fid]
                )
        fr = [b.fruit(fid, xyz, stage, truth_state[fid], "truth") for fid, xyz, stage in FRUITS]
        b.add(
            "/sim/fruits",
            "picker_interfaces/msg/FruitArray",
            t,
            b.t("picker_interfaces/msg/FruitArray")(header=b.header(t, "map"), fruits=fr),
        )
    status = {
        "phase": "done",
        "picked": 2,
        "failed": 2,
        "failed_by_reason": {"dropped": 1, "grip_failed": 1},
        "driving_share": 0.3,
    }
    b.add(
        "/planner/status",
        "std_msgs/msg/String",
        duration,
        b.t("std_msgs/msg/String")(data=json.dumps(status)),
    )
    # The planner's last track table: t2's track (fixed camera only, 8 cm off: inside that source's 10 cm
    # gate) failed (dropped twice); the tracks near t3 are a stereo one 8 cm off (outside the 6 cm stereo
    # gate) and one 25 cm above it: t3 counts as never detected.
    tracks = {"stamp": duration, "revision": 9, "frame": "map", "tracks": [
        {"id": "fruit_0001", "xyz": [1.0, -0.4, 0.8], "status": "picked", "why_not": "picked: OK",
         "reasons": ["OK: picked and stored"], "n_obs": 3, "sources": ["stereo"]},
        {"id": "fruit_0003", "xyz": [1.68, -0.42, 0.9], "status": "failed", "n_obs": 3, "sources": ["fixed"],
         "why_not": "failed: DROPPED: lost", "reasons": ["DROPPED: lost", "DROPPED: lost"]},
        {"id": "fruit_0007", "xyz": [1.9, -0.30, 0.95], "status": "pending", "n_obs": 1, "sources": ["stereo"],
         "why_not": "stage unripe (ripe vote 0.00)", "reasons": []},
        {"id": "fruit_0004", "xyz": [1.605, -0.42, 0.9], "status": "merged", "merged_into": "fruit_0003"},
        {"id": "fruit_0009", "xyz": [1.9, -0.38, 1.2], "status": "pending", "why_not": "1 of 2 views",
         "reasons": [], "n_obs": 1},
    ]}
    b.add("/planner/tracks", "std_msgs/msg/String", duration,
          b.t("std_msgs/msg/String")(data=json.dumps(tracks)))
    b.msgs.sort(key=lambda m: m[1])
    qos_tl = QosSpec(durability=DURABILITY_TRANSIENT_LOCAL, depth=1)
    topics = [
        TopicSpec(t, typ, (qos_tl,) if t == "/tf_static" else (QosSpec(depth=50),))
        for t, typ in sorted(b.types.items())
    ]
    topics.append(
        TopicSpec(
            "/stereo/left/image_raw", "sensor_msgs/msg/Image", (QosSpec(reliability=RELIABILITY_BEST_EFFORT),)
        )
    )
    summary = write_bag(path, reg, topics, b.msgs, WriterOptions(reserve_bytes=0))
    in_bin_times = [t for t, k, _ in sorted(events) if k == "fruit_in_bin"]
    return SyntheticFacts(
        ripe_reachable=4,
        picked=2,
        unripe_picked=0,
        stereo_offset_cm=1.0,
        fixed_offset_cm=2.0,
        cycles_s=tuple(np.diff([0.0, *in_bin_times]).tolist()),
        summary=summary,
    )
