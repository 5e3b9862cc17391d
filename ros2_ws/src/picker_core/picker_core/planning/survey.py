"""Surveys: the views taken of the aisle ahead, and which survey (and pose) each fruit array belongs to.

A survey at rest sweeps the lift through `survey_lifts` (the stereo camera rides on it; a survey of the
fixed camera alone is one view): per view lift -> settle -> capture, middle views captured as the lift
passes them (`capture_while_lifting`), then its arrays are collected, or, with on-demand cameras
(`decide_before_arrays`), the decision is taken at once and the arrays are fused when they come, with the
survey's pose. A survey taken while driving (`survey_while_driving`) sweeps the lift during a drive and
places each array with the odom pose at its stamp. Both only once the previous survey got arrays from every
source (perception is alive); otherwise the survey waits for its arrays.

The lift moves only when the arm gate allows it (an arm that stows would be in view and rides on it).
Tests: tests/unit/test_planning_harvest.py (survey_* and late-array tests).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from picker_core.planning.config import HarvestConfig
from picker_core.planning.cruise import Pose2D
from picker_core.planning.fruit_map import Observation
from picker_core.planning.status import Tally

# Arrays stamped up to this long after a capture request taken while driving belong to it (the simulator
# renders at its next tick; there is no other capture in between).
MOVING_CAPTURE_WINDOW_S = 0.25
KEPT_RECORDS = 4  # finished surveys whose late arrays are still placed

Ready = Callable[[], bool]


@dataclass
class Survey:
    """A survey at rest."""

    heights: list[float | None]
    index: int = 0
    stage: str = "lift"  # per view: lift -> settle -> capture; after the last view: collect
    t_stage: float = 0.0
    fresh_after: float | None = None  # the first capture: arrays stamped before it are not this survey's
    t_last_capture: float = math.inf  # end of the last view's capture hold: later frames may be moving
    got: dict[str, int] = field(default_factory=dict)  # arrays per source
    warnings: list[str] = field(default_factory=list)

    def summary(self, early: bool) -> str:
        done = "survey captured (arrays still coming)" if early else "survey done"
        return done + (f" ({'; '.join(self.warnings)})" if self.warnings else "")


@dataclass
class Sweep:
    """A survey taken while driving: the lift sweeps `heights`, each view captured as the lift passes it."""

    heights: list[float]
    index: int = 0
    t_stage: float = 0.0  # when the current view's lift move began (its timeout)
    s_first: float | None = None  # aisle s of the first view (m): the next survey is due from there
    record: SurveyRecord | None = None  # created at the first capture
    warnings: list[str] = field(default_factory=list)


@dataclass
class SurveyRecord:
    """A finished survey: arrays stamped within [t_from, t_to] are its views, taken at `pose` (map; None:
    taken while driving, each array placed with the odom pose at its stamp)."""

    t_from: float
    t_to: float
    pose: Pose2D | None
    got: dict[str, int]


class Surveys:
    def __init__(self, config: HarvestConfig, tally: Tally) -> None:
        self.config = config
        self.tally = tally
        self.current: Survey | None = None
        self.sweep: Sweep | None = None  # a survey taken during the current drive
        self.records: list[SurveyRecord] = []  # the last few, for arrays that come after the decision
        self.last_s: float | None = None  # aisle s of the latest survey (None: none on this leg yet)
        self.lift_command: float | None = None
        self.picked_since = False  # a fruit was picked since the latest survey (look-back)
        # Cleared by the node when a camera has no capture service (a streaming camera): then every survey
        # waits for its arrays, since the frame of the last view may come after the lift has moved on.
        self.on_demand = True
        self._capture: tuple[str, ...] = ()

    def take_capture(self) -> tuple[str, ...]:
        """The sources to trigger a frame from now (once per view)."""
        capture, self._capture = self._capture, ()
        return capture

    def abort(self) -> None:
        self.current = None
        self.sweep = None

    # ------------------------------------------------------------------ when and how
    def sweeps_lift(self) -> bool:
        """Does a survey sweep the lift (a source's camera rides on it)?"""
        return any(src in self.config.lift_sources for src in self.config.sources)

    def heights(self, lift: float | None) -> list[float]:
        """The survey's lift heights in sweep order: from the end nearer the lift (less travel)."""
        heights = sorted(self.config.survey_lifts)
        if lift is not None and abs(lift - heights[-1]) < abs(lift - heights[0]):
            heights.reverse()
        return heights

    def may_decide_before_arrays(self) -> bool:
        c = self.config
        if not (c.decide_before_arrays and self.on_demand and self.records):
            return False
        prev = self.records[-1]
        return all(prev.got.get(src, 0) > 0 for src in c.sources)

    def may_sweep(self) -> bool:
        """May the next due survey be taken while driving?"""
        return (self.config.survey_while_driving and self.sweeps_lift() and self.last_s is not None
                and self.may_decide_before_arrays())

    # ------------------------------------------------------------------ at rest
    def start(self, t_s: float, lift: float | None, ready: Ready) -> None:
        hs: list[float | None] = list(self.heights(lift)) if self.sweeps_lift() else [None]
        self.current = Survey(hs, t_stage=t_s)
        self.lift_command = hs[0] if ready() else None
        self.picked_since = False
        self.tally.surveys += 1
        self.tally.message = f"survey {self.tally.surveys}: {len(hs)} view(s)"

    def step(self, t_s: float, lift: float | None, ready: Ready) -> tuple[Survey, bool] | None:
        """Advance the survey; (the survey, early) once it is over, early when decided before its arrays."""
        sv = self.current
        c = self.config
        assert sv is not None
        h = sv.heights[sv.index] if sv.index < len(sv.heights) else None
        if sv.stage == "lift":
            if not ready():
                # The arm still stows: the lift (which carries it) must not move, and it would be in view.
                self.lift_command = None
                sv.t_stage = t_s
                return None
            last = sv.heights[-1]
            if c.capture_while_lifting and h is not None and last is not None and 0 < sv.index < len(sv.heights) - 1:
                self.lift_command = last  # keep moving: capture as the lift passes h
                up = 1.0 if last >= h else -1.0
                passed = lift is not None and (lift - h) * up >= -c.lift_tolerance_m
                if passed or t_s - sv.t_stage > c.lift_timeout_s:
                    if not passed:
                        sv.warnings.append(f"lift did not pass {h:.2f} m (at {lift})")
                    self._capture = tuple(c.sources)
                    sv.index += 1
                    sv.t_stage = t_s
                return None
            self.lift_command = h
            if h is None or (lift is not None and abs(lift - h) <= c.lift_tolerance_m):
                sv.stage, sv.t_stage = "settle", t_s
            elif t_s - sv.t_stage > c.lift_timeout_s:
                sv.warnings.append(f"lift did not reach {h:.2f} m (at {lift})")
                sv.stage, sv.t_stage = "settle", t_s
            return None
        if sv.stage == "settle":
            if t_s - sv.t_stage >= (c.lift_settle_s if h is not None else 0.0):
                sv.stage, sv.t_stage = "capture", t_s
                if sv.fresh_after is None:
                    sv.fresh_after = t_s
                self._capture = tuple(c.sources)
            return None
        if sv.stage == "capture":
            if t_s - sv.t_stage < c.capture_hold_s:
                return None
            sv.index += 1
            if sv.index < len(sv.heights):
                sv.stage, sv.t_stage = "lift", t_s
                self.lift_command = sv.heights[sv.index]
                return None
            sv.stage, sv.t_stage = "collect", t_s
            sv.t_last_capture = t_s
            if self.may_decide_before_arrays():
                return sv, True
        # collect: one array per view and source, or what came within survey_timeout_s of the last capture
        views = len(sv.heights)
        if all(sv.got.get(src, 0) >= views for src in c.sources) or t_s - sv.t_stage > c.survey_timeout_s:
            short = [f"{src} {sv.got.get(src, 0)}/{views}" for src in c.sources if sv.got.get(src, 0) < views]
            if short:
                sv.warnings.append(f"arrays missing: {', '.join(short)}")
            return sv, False
        return None

    def finish(self, sv: Survey, early: bool, pose: Pose2D | None) -> bool:
        """Close the survey (taken at `pose`); False when perception was silent and it must be taken again."""
        if sv.fresh_after is not None and pose is not None:
            self._keep(SurveyRecord(sv.fresh_after, sv.t_last_capture, pose, sv.got))
        self.current = None
        return bool(sv.got) or early

    def _keep(self, record: SurveyRecord) -> None:
        self.records.append(record)
        del self.records[:-KEPT_RECORDS]

    # ------------------------------------------------------------------ while driving
    def start_sweep(self, t_s: float, lift: float | None) -> None:
        self.sweep = Sweep(list(self.heights(lift)), t_stage=t_s)
        self.lift_command = None
        self.picked_since = False
        self.tally.surveys += 1
        self.tally.moving_surveys += 1

    def sweep_step(self, t_s: float, lift: float | None, aisle_s: float | None, ready: Ready) -> None:
        """Advance the survey taken while driving (`sweep` is None once its last view is captured)."""
        sw = self.sweep
        c = self.config
        assert sw is not None
        if not ready():
            # The arm still stows: the lift must not move yet.
            self.lift_command = None
            sw.t_stage = t_s
            return
        h, last = sw.heights[sw.index], sw.heights[-1]
        up = 1.0 if last >= sw.heights[0] else -1.0
        if sw.index == 0:
            # Reach the first height; a lift short of it in the sweep's direction captures it on the way.
            before = lift is not None and (h - lift) * up > c.lift_tolerance_m
            self.lift_command = last if before else h
            at = lift is not None and abs(lift - h) <= c.lift_tolerance_m
        else:
            self.lift_command = last
            at = lift is not None and (lift - h) * up >= -c.lift_tolerance_m
        if not at:
            if t_s - sw.t_stage <= c.lift_timeout_s:
                return
            sw.warnings.append(f"lift did not pass {h:.2f} m (at {lift})")
        self._capture = tuple(c.sources)
        if sw.record is None:
            sw.s_first = aisle_s
            sw.record = SurveyRecord(t_s, t_s + MOVING_CAPTURE_WINDOW_S, None, {})
            self._keep(sw.record)
        sw.record.t_to = t_s + MOVING_CAPTURE_WINDOW_S
        sw.index += 1
        sw.t_stage = t_s
        if sw.index < len(sw.heights):
            return
        self.sweep = None
        self.lift_command = None
        if sw.s_first is not None:
            self.last_s = sw.s_first
        self.tally.message = "survey on the way captured" + (f" ({'; '.join(sw.warnings)})" if sw.warnings else "")

    # ------------------------------------------------------------------ arrays
    def place(self, t_s: float, stamp_s: float, in_survey: bool, pose: Pose2D,
              pose_at: Callable[[float], Pose2D | None]) -> tuple[Pose2D, dict[str, int], bool] | None:
        """Where an array stamped `stamp_s` was taken, the arrays-per-source count it adds to, and whether it
        is late (after its survey's decision); None when it belongs to no survey (or came too late)."""
        sv = self.current
        if in_survey and sv is not None and sv.fresh_after is not None and stamp_s >= sv.fresh_after:
            return pose, sv.got, False  # the chassis stands still during a survey
        record = next((r for r in reversed(self.records) if r.t_from <= stamp_s <= r.t_to), None)
        if record is None or t_s - record.t_to > self.config.late_array_timeout_s:
            return None
        # A survey taken while driving has no pose of its own: the odom pose at the array's stamp.
        at = record.pose if record.pose is not None else pose_at(stamp_s)
        if at is None:
            return None
        return at, record.got, record.pose is not None


def observations(config: HarvestConfig, source: str, pose: Pose2D, in_map: bool, positions: NDArray[np.float64],
                 stages: Sequence[int], ripeness: Sequence[float], confidence: Sequence[float],
                 diameter: Sequence[float]) -> list[Observation]:
    """The detections of one array (base_link, or map when `in_map`) taken at `pose`, within the source's
    observation range ahead of the arm base, as map observations."""
    p = np.asarray(positions, dtype=float).reshape(-1, 3)
    c, s = math.cos(pose.yaw), math.sin(pose.yaw)
    if in_map:
        p_map = p
        d = p[:, :2] - np.array([pose.x, pose.y])
        p_base = np.column_stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1], p[:, 2]])
    else:
        p_base = p
        p_map = np.column_stack([pose.x + c * p[:, 0] - s * p[:, 1], pose.y + s * p[:, 0] + c * p[:, 1], p[:, 2]])
    ax, ay, az = config.arm_base_in_base_link
    limit = config.stereo_range_m if source == "stereo" else config.max_observation_range_m
    cam = dict(config.ray_origins_in_base_link).get(source)
    origin = None if cam is None else (pose.x + c * cam[0] - s * cam[1], pose.y + s * cam[0] + c * cam[1],
                                       float(cam[2]))
    obs: list[Observation] = []
    for i in range(len(p)):
        ahead = p_base[i, 0] - ax
        if not math.isfinite(ahead) or ahead > limit:
            continue
        rng = float(np.linalg.norm(p_base[i] - np.array([ax, ay, az])))
        obs.append(Observation(position=(float(p_map[i, 0]), float(p_map[i, 1]), float(p_map[i, 2])),
                               stage=int(stages[i]), ripeness=float(ripeness[i]),
                               confidence=float(confidence[i]), diameter=float(diameter[i]),
                               source=source, range_m=rng, ahead_m=float(ahead), origin=origin))
    return obs
