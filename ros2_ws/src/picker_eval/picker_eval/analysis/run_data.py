"""What the analysis extracts from a run, in one time base (s): truth and estimated fruit, events, servo,
gripper and chassis samples, transforms and planner documents; the message constants it interprets, and
the topics it reads (`TOPICS`: role -> topic names, all optional).
"""

from __future__ import annotations

from collections import defaultdict
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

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


def norm_topic(topic: str) -> str:
    """A topic name without its leading slash (bags record both forms)."""
    return topic.lstrip("/")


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
