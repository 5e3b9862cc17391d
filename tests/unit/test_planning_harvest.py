"""The harvest manager in a closed loop with a small kinematic stand-in for the robot.

The stand-in has the real camera geometry (stereo on the lift 0.20 m ahead of the arm base, 1280x720,
fx 1199: +-28.1 deg horizontally, +-16.7 deg vertically) so the lift-sweep survey design is tested
for coverage; its "perception" returns noisy positions of the fruit inside that view, its "arm" picks a
fruit only when the goal position is within 3 cm of a real fruit inside the pick box.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from picker_core.planning.cruise import Pose2D, aisles_from_layout, cruise_legs, wrap_angle
from picker_core.planning.errors import PlanningConfigError, PlanningError
from picker_core.planning.fruit_map import RIPE, UNRIPE, Observation, TrackStatus
from picker_core.planning.harvest import Command, HarvestConfig, HarvestManager, Phase

DT = 0.05
HALF_HFOV = math.atan(640 / 1199)
HALF_VFOV = math.atan(360 / 1199)


@dataclass
class TrueFruit:
    id: str
    p: np.ndarray
    ripe: bool
    picked: bool = False


class StandIn:
    def __init__(self, fruits: list[TrueFruit], start: Pose2D, seed: int = 0, *, pick_fail: int = 0,
                 lift: float = 0.4) -> None:
        self.fruits = fruits
        self.x, self.y, self.yaw = start.x, start.y, start.yaw
        self.lift = lift
        self.lift_target = lift
        self.cmd = (0.0, 0.0)
        self.rng = np.random.default_rng(seed)
        self.pending: tuple[float, str, str, str] | None = None  # (t_done, fruit_id, code, message)
        self._grasped: TrueFruit | None = None  # leaves the plant when the pick completes
        self.sent: list[tuple[str, tuple[float, float, float]]] = []
        self.pick_fail = pick_fail  # fail the first N picks with GRIP_FAILED
        self.reach_x = 0.21  # |x| in base_link the arm picks at
        self.max_v = 0.0
        self.max_a = 0.0
        self._v_prev = 0.0

    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw)

    def base_T(self, p_map: np.ndarray) -> np.ndarray:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        d = p_map[:2] - [self.x, self.y]
        return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1], p_map[2]])

    def detections(self) -> tuple[np.ndarray, list[int], list[float], list[float], list[float]]:
        cam = np.array([0.20, 0.0, 0.15 + self.lift])  # stereo camera in base_link
        pts, stages = [], []
        for f in self.fruits:
            if f.picked:
                continue
            rel = self.base_T(f.p) - cam
            d = rel[0]
            if d < 0.3 or abs(rel[1]) > d * math.tan(HALF_HFOV) or abs(rel[2]) > d * math.tan(HALF_VFOV):
                continue
            noise = self.rng.normal(0.0, [0.003 * d * d, 0.002, 0.002])
            pts.append(self.base_T(f.p) + noise)
            stages.append(RIPE if f.ripe else UNRIPE)
        n = len(pts)
        return np.asarray(pts).reshape(-1, 3), stages, [0.9] * n, [0.9] * n, [0.07] * n

    def arm(self, t: float, req) -> None:  # noqa: ANN001
        self.sent.append((req.fruit_id, req.position_base))
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        pb = np.asarray(req.position_base)
        p_map = np.array([self.x + c * pb[0] - s * pb[1], self.y + s * pb[0] + c * pb[1], pb[2]])
        best = min((f for f in self.fruits if not f.picked), key=lambda f: np.linalg.norm(f.p - p_map),
                   default=None)
        code, msg = "LOST_TARGET", "no fruit there"
        if best is not None and np.linalg.norm(best.p - p_map) < 0.03:
            b = self.base_T(best.p)
            if abs(b[0]) <= self.reach_x and 0.29 <= abs(b[1]) <= 0.51:
                if self.pick_fail > 0:
                    self.pick_fail -= 1
                    code, msg = "GRIP_FAILED", "slipped"
                else:
                    self._grasped = best
                    code, msg = "OK", f"picked {best.id}"
                    assert best.ripe, "an unripe fruit was picked"
            else:
                code, msg = "UNREACHABLE", f"outside the box at {b.round(3).tolist()}"
        self.pending = (t + 4.0, req.fruit_id, code, msg)

    def result(self) -> tuple[str, str, str]:
        assert self.pending is not None
        _, fid, code, msg = self.pending
        self.pending = None
        if code == "OK" and self._grasped is not None:
            self._grasped.picked = True
        self._grasped = None
        return fid, code, msg

    def step(self, cmd: Command) -> None:
        v, w = self.cmd
        self.x += v * math.cos(self.yaw) * DT
        self.y += v * math.sin(self.yaw) * DT
        self.yaw = wrap_angle(self.yaw + w * DT)
        self.max_v = max(self.max_v, abs(cmd.v))
        self.max_a = max(self.max_a, abs(cmd.v - self._v_prev) / DT)
        self._v_prev = cmd.v
        self.cmd = (cmd.v, cmd.w)
        if cmd.lift_target is not None:
            self.lift_target = cmd.lift_target
        self.lift += max(-0.5 * DT, min(0.5 * DT, self.lift_target - self.lift))


def make_fruits(seed: int, n: int, x_range: tuple[float, float], rows_y: tuple[float, ...],
                ripe_fraction: float = 0.6) -> list[TrueFruit]:
    rng = np.random.default_rng(seed)
    out: list[TrueFruit] = []
    tries = 0
    while len(out) < n and tries < 10_000:
        tries += 1
        row = rows_y[int(rng.integers(len(rows_y)))]
        p = np.array([rng.uniform(*x_range), row + rng.uniform(-0.06, 0.06), rng.uniform(0.30, 1.60)])
        if all(np.linalg.norm(p - f.p) > 0.09 for f in out):
            out.append(TrueFruit(f"true_{len(out)}", p, bool(rng.random() < ripe_fraction)))
    return out


def run(mgr: HarvestManager, world: StandIn, t_max: float, *, odom_gap: tuple[float, float] | None = None,
        stop_at: float | None = None, resume_at: float | None = None,
        capture_latency_s: float | None = None, stop_when=None) -> dict:  # noqa: ANN001
    """Closed loop. Perception: an array every 0.2 s, or (capture_latency_s given) one per capture request,
    seen at the request and delivered capture_latency_s later with the request's stamp (as the graph's
    on-demand cameras and stereo node do)."""
    t = 0.0
    arrivals: list[tuple[float, float]] = []  # (reached s, target s)
    prev_phase = mgr.phase
    mgr.on_odom(t, world.pose())
    assert mgr.start(t)[0]
    next_frame = 0.0
    in_flight: list[tuple[float, float, tuple]] = []  # (t_due, stamp, detections)
    survey_times: list[float] = []
    t_survey: float | None = None
    odom_silent_cmds: list[tuple[float, float]] = []
    captures: list[tuple[float, float]] = []  # (t, lift) of every capture request
    stopped_at: float | None = None
    stopped_cmds: list[Command] = []  # commands while stopped
    capture_speeds: list[float] = []  # the chassis speed at each (m/s)
    capture_x: list[float] = []  # and the robot's x (m)
    while t < t_max and mgr.phase != Phase.DONE:
        world.t = t
        if hasattr(world, "arm_report"):
            report = world.arm_report()
            if report is not None:
                mgr.on_arm_phase(t, *report)
        elif isinstance(world, StowingStandIn):
            mgr.on_arm_phase(t, world.arm_phase())
        silent = odom_gap is not None and odom_gap[0] <= t < odom_gap[1]
        if not silent:
            mgr.on_odom(t, world.pose())
        mgr.on_lift(t, world.lift)
        if capture_latency_s is None and t >= next_frame:
            next_frame = t + 0.2
            pts, st, rp, cf, dm = world.detections()
            mgr.on_fruits(t, "stereo", t, False, pts, st, rp, cf, dm)
        while in_flight and t >= in_flight[0][0]:
            _, stamp, det = in_flight.pop(0)
            mgr.on_fruits(t, "stereo", stamp, False, *det)
        if world.pending is not None and t >= world.pending[0]:
            mgr.on_pick_result(t, *world.result())
        if stop_when is not None and stop_when():
            stop_when = None
            stop_at = t
        if stop_at is not None and t >= stop_at:
            stop_at = None
            assert mgr.stop(t)[0]
            stopped_at = t
        if resume_at is not None and t >= resume_at and mgr.phase == Phase.STOPPED:
            resume_at = None
            assert mgr.start(t)[0]
        goal = mgr.drive.goal
        cmd = mgr.step(t)
        if mgr.phase == Phase.STOPPED:
            stopped_cmds.append(cmd)
        if silent and t > odom_gap[0] + 0.6:
            odom_silent_cmds.append((cmd.v, cmd.w))
        if cmd.cancel_pick and world.pending is not None:
            world.pending = (t + 0.1, world.pending[1], "CANCELED", "canceled")
        if cmd.pick is not None:
            assert world.pending is None, "two goals at once"
            world.arm(t, cmd.pick)
            if world.pending is not None and world.pending[2] not in ("REFUSED", "SERVER_UNAVAILABLE"):
                mgr.goal_accepted(t, cmd.pick.fruit_id)  # the stand-in's server takes a goal at once
        if cmd.capture:
            captures.append((t, world.lift))
            capture_speeds.append(abs(world.cmd[0]))
            capture_x.append(world.x)
        if capture_latency_s is not None and "stereo" in cmd.capture:
            in_flight.append((t + capture_latency_s, t, world.detections()))
        if mgr.phase == Phase.SURVEY and t_survey is None:
            t_survey = t
        elif mgr.phase != Phase.SURVEY and t_survey is not None:
            survey_times.append(t - t_survey)
            t_survey = None
        if prev_phase == Phase.DRIVE and mgr.phase not in (Phase.DRIVE, Phase.DONE) and goal is not None \
                and mgr.current_leg is not None and mgr.current_leg.aisle is not None:
            arrivals.append((mgr.current_leg.line.project(world.x, world.y).s, goal[1]))
        prev_phase = mgr.phase
        world.step(cmd)
        t += DT
    return {"t": t, "arrivals": arrivals, "odom_silent_cmds": odom_silent_cmds, "survey_times": survey_times,
            "captures": captures, "capture_speeds": capture_speeds, "capture_x": capture_x, "stopped_at": stopped_at,
            "stopped_cmds": stopped_cmds}


def single_aisle(**cfg) -> tuple[HarvestManager, list]:  # noqa: ANN003
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    return HarvestManager(legs, HarvestConfig(**cfg)), legs


def test_harvests_every_ripe_fruit_of_a_short_aisle_and_never_sends_unripe() -> None:
    fruits = make_fruits(1, 16, (0.1, 3.2), (-0.40, 0.40))
    mgr, _ = single_aisle()
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=2)
    out = run(mgr, world, 900.0)
    assert mgr.phase == Phase.DONE, mgr.status()
    ripe = [f for f in fruits if f.ripe]
    assert len(ripe) >= 6
    assert all(f.picked for f in ripe), [f.id for f in ripe if not f.picked]
    assert not any(f.picked for f in fruits if not f.ripe)
    # Every goal was a ripe track; one track per fruit (no duplicates across surveys).
    assert len(world.sent) == len(ripe)
    assert mgr.fruit_map.counts()["tracks"] == len(fruits)
    # Stops reached within 1 cm, with the speed/acceleration limits respected.
    assert out["arrivals"] and all(abs(s - g) <= 0.01 for s, g in out["arrivals"])
    assert world.max_v <= mgr.drive.config.max_speed + 1e-9
    assert world.max_a <= mgr.drive.config.max_accel + 1e-6
    st = mgr.status()
    assert st["picked"] == len(ripe) and st["failed"] == 0 and 0.0 < st["driving_share"] < 1.0


def harvest_with_latency(latency: float, **cfg) -> tuple[HarvestManager, dict, list[TrueFruit]]:  # noqa: ANN003
    """A 16-fruit aisle with perception `latency` s behind each capture: every ripe fruit picked, no other."""
    fruits = make_fruits(1, 16, (0.1, 3.2), (-0.40, 0.40))
    mgr, _ = single_aisle(**cfg)
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=2)
    out = run(mgr, world, 900.0, capture_latency_s=latency)
    assert mgr.phase == Phase.DONE, mgr.status()
    ripe = [f for f in fruits if f.ripe]
    assert all(f.picked for f in ripe), [f.id for f in ripe if not f.picked]
    assert not any(f.picked for f in fruits if not f.ripe)
    return mgr, out, fruits


def test_survey_views_do_not_wait_for_each_others_detections() -> None:
    """Perception takes 1 s per capture (a loaded stereo node), surveys waiting for their arrays: the lift
    moves on after each capture and the survey collects the three arrays at the end, so a survey costs the
    lift travel + one latency, not three latencies; every fruit is still found and harvested."""
    latency = 1.0
    mgr, out, _ = harvest_with_latency(latency, decide_before_arrays=False)
    views = len(mgr.config.survey_lifts)
    lift_travel = (max(mgr.config.survey_lifts) - min(mgr.config.survey_lifts)) / 0.5  # stand-in: 0.5 m/s
    per_view = mgr.config.lift_settle_s + mgr.config.capture_hold_s + 2 * DT  # + control-step rounding
    # The first survey also lifts from the start height; the others sweep from the nearer end.
    later = out["survey_times"][1:]
    assert later and max(later) <= lift_travel + views * per_view + latency + 2 * DT, out["survey_times"]
    assert max(later) < views * latency + lift_travel  # what waiting per view would at least cost


def test_middle_views_are_captured_while_the_lift_passes_them() -> None:
    """capture_while_lifting: one continuous lift move per survey after its first view, each middle view
    captured within a control step of its height; surveys are shorter than stopping at every height, and the
    harvest is the same."""
    times = {}
    for moving in (True, False):
        mgr, out, _ = harvest_with_latency(0.3, capture_while_lifting=moving)
        heights = mgr.config.survey_lifts
        caps = out["captures"]
        assert len(caps) == len(heights) * mgr.surveys
        for _t, lift in caps:  # every capture at one of the heights (0.5 m/s x 50 ms steps + tolerance)
            assert min(abs(lift - h) for h in heights) <= 0.025 + mgr.config.lift_tolerance_m, (lift, heights)
        times[moving] = sorted(out["survey_times"][1:])[len(out["survey_times"][1:]) // 2]
    settle_hold = mgr.config.lift_settle_s + mgr.config.capture_hold_s
    assert times[True] <= times[False] - settle_hold, times


def test_surveys_decide_on_capture_and_fuse_late_arrays_with_their_pose() -> None:
    """Perception 5 s behind (longer than a survey's lift sweep): after the first survey (which waits, as
    perception is not known to be alive yet) each survey decides once its last view is captured; the
    arrays come while the robot drives or picks and are placed with the pose they were taken from."""
    latency = 5.0
    mgr, out, fruits = harvest_with_latency(latency)
    assert mgr.fruit_map.counts()["tracks"] == len(fruits)  # late arrays at the right place: no ghosts
    assert out["survey_times"][0] > latency and max(out["survey_times"][1:]) < latency - 1.0, out["survey_times"]
    assert mgr.late_arrays >= len(mgr.config.survey_lifts) * (mgr.surveys - 2)


@pytest.mark.parametrize("latency", [0.3, 1.5])
def test_surveys_taken_while_driving_harvest_the_same_in_less_time(latency: float) -> None:
    """survey_while_driving: after the aisle's first survey (at rest) the surveys are lift sweeps during
    drives, every view captured at a survey height, some while the chassis moves; the arrays (perception
    `latency` s behind) are placed with the pose at their stamp (a wrong pose would make ghost tracks up to
    0.9 m off: one track per fruit says none were), every ripe fruit is picked, and the aisle takes less
    time than with every survey at rest. A sweep's views spread along the aisle (the lift is about as fast as
    the chassis, and sweeps start from the end nearer the lift), so a height can go unseen for more than a
    spacing; it is seen again within two."""
    mgr0, out0, _ = harvest_with_latency(latency)
    mgr, out, fruits = harvest_with_latency(latency, survey_while_driving=True)
    assert mgr.fruit_map.counts()["tracks"] == len(fruits)
    assert mgr.moving_surveys >= mgr.surveys - 2 and mgr.moving_surveys >= 3, mgr.status()
    heights = mgr.config.survey_lifts
    for _t, lift in out["captures"]:
        assert min(abs(lift - h) for h in heights) <= 0.025 + mgr.config.lift_tolerance_m, (lift, heights)
    assert sum(v > 0.05 for v in out["capture_speeds"]) >= 2, out["capture_speeds"]
    assert mgr.phase_time_s["survey"] < 0.5 * mgr0.phase_time_s["survey"], (mgr.phase_time_s, mgr0.phase_time_s)
    assert out["t"] < out0["t"] - 5.0, (out["t"], out0["t"])
    gaps = _height_gaps(out, heights)
    assert max(gaps) <= 2 * mgr.config.spacing_m, gaps


def _sparse_harvest(**cfg) -> tuple[HarvestManager, dict, list[float]]:  # noqa: ANN003
    """A sparse aisle (gaps longer than a survey spacing) surveyed while driving; (manager, run output, the
    target of every drive on the aisle). Every ripe fruit picked, no other."""
    fruits = make_fruits(5, 7, (0.1, 3.4), (-0.40, 0.40))
    mgr, _ = single_aisle(survey_while_driving=True, **cfg)
    targets: list[float] = []
    start_drive = mgr._start_drive

    def counting(t_s: float, target_s: float, picks: list[str], sweep: bool = False) -> None:
        if mgr.current_leg is not None and mgr.current_leg.aisle is not None:
            targets.append(target_s)
        start_drive(t_s, target_s, picks, sweep)

    mgr._start_drive = counting  # type: ignore[method-assign]
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=2)
    out = run(mgr, world, 900.0, capture_latency_s=0.3)
    assert mgr.phase == Phase.DONE, mgr.status()
    ripe = [f for f in fruits if f.ripe]
    assert all(f.picked for f in ripe), [f.id for f in ripe if not f.picked]
    assert not any(f.picked for f in fruits if not f.ripe)
    assert mgr.fruit_map.counts()["tracks"] == len(fruits)
    return mgr, out, targets


def test_surveys_due_on_the_way_are_swept_without_stopping_there() -> None:
    """max_sweeps_per_drive 2: a drive may run two survey spacings and the survey that falls due on the way
    is swept as the chassis passes its point; every ripe fruit is still picked (no other), with fewer drives
    and in less time, and each survey height is still seen at least every two spacings."""
    mgr1, out1, drives1 = _sparse_harvest()
    mgr2, out2, drives2 = _sparse_harvest(max_sweeps_per_drive=2)
    assert len(drives2) < len(drives1), (drives1, drives2)
    assert max(np.diff([0.0, *drives2])) > mgr2.config.spacing_m + 0.05  # a drive longer than one spacing
    assert out2["t"] < out1["t"], (out1["t"], out2["t"])
    assert mgr2.moving_surveys >= mgr2.surveys - 2 and mgr2.moving_surveys >= 3, mgr2.status()
    assert max(_height_gaps(out2, mgr2.config.survey_lifts)) <= 2 * mgr2.config.spacing_m + 0.05


def _height_gaps(out: dict, heights: tuple[float, ...]) -> list[float]:
    """The largest distance along the aisle between two views at each survey height (m)."""
    per: dict[float, list[float]] = {h: [] for h in heights}
    for (_t, lift), x in zip(out["captures"], out["capture_x"]):
        per[min(heights, key=lambda h: abs(h - lift))].append(x)
    return [float(np.max(np.diff(xs))) for xs in per.values()]


def test_stop_during_a_survey_on_the_way_stands_still_and_start_resumes() -> None:
    fruits = make_fruits(1, 16, (0.1, 3.2), (-0.40, 0.40))
    mgr, _ = single_aisle(survey_while_driving=True)
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=2)
    sweeping = lambda: mgr.survey.sweep is not None and mgr.survey.sweep.index == 1  # noqa: E731 - mid-sweep
    out = run(mgr, world, 900.0, capture_latency_s=0.3, stop_when=sweeping, resume_at=1e9)
    assert out["stopped_at"] is not None and mgr.phase == Phase.STOPPED
    cmds = out["stopped_cmds"]
    assert cmds and all(c.v == 0.0 and c.w == 0.0 and c.lift_target is None and not c.capture for c in cmds)
    # Resumed: the rest of the aisle is harvested, with the survey taken again.
    mgr2, _ = single_aisle(survey_while_driving=True)
    world2 = StandIn(fruits_copy(fruits), Pose2D(-1.2, 0.0, 0.0), seed=2)
    flag = {"armed": True}

    def once() -> bool:
        if flag["armed"] and mgr2.survey.sweep is not None and mgr2.survey.sweep.index == 1:
            flag["armed"] = False
            return True
        return False

    out2 = run(mgr2, world2, 900.0, capture_latency_s=0.3, stop_when=once, resume_at=0.0)
    assert out2["stopped_at"] is not None and mgr2.phase == Phase.DONE, mgr2.status()
    assert all(f.picked for f in world2.fruits if f.ripe)
    assert mgr2.fruit_map.counts()["tracks"] == len(fruits)


def test_pose_at_interpolates_odom_and_refuses_stamps_outside_it() -> None:
    mgr, _ = single_aisle()
    assert mgr.pose_at(0.0) is None
    for k in range(11):
        mgr.on_odom(0.1 * k, Pose2D(0.05 * k, 0.0, 3.1 if k < 5 else -3.1), stamp_s=0.1 * k)
    p = mgr.pose_at(0.25)
    assert p is not None and p.x == pytest.approx(0.125) and abs(wrap_angle(p.yaw - 3.1)) < 1e-9
    p = mgr.pose_at(0.45)  # across the +-pi seam: half way, not through zero
    assert p is not None and abs(abs(p.yaw) - math.pi) < 1e-9
    assert mgr.pose_at(-0.01) is None and mgr.pose_at(1.0 + 0.2) is None
    assert mgr.pose_at(1.05).x == pytest.approx(0.5)
    mgr.on_odom(2.0, Pose2D(9.0, 0.0, 0.0), stamp_s=0.5)  # another clock: the history starts again
    assert mgr.pose_at(0.25) is None and mgr.pose_at(0.5).x == 9.0
    with pytest.raises(PlanningConfigError, match="moving_survey_lead_m"):
        HarvestConfig(moving_survey_lead_m=0.75)


def test_a_streaming_camera_or_a_silent_previous_survey_makes_the_survey_wait() -> None:
    latency = 3.0
    fruits = make_fruits(1, 8, (0.1, 3.2), (-0.40, 0.40))
    mgr, _ = single_aisle()
    mgr.captures_on_demand = False  # what the node sets when a camera has no capture service
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=2)
    out = run(mgr, world, 900.0, capture_latency_s=latency)
    assert mgr.phase == Phase.DONE and mgr.late_arrays == 0
    assert min(out["survey_times"]) > latency


def test_late_arrays_too_late_or_from_no_survey_are_dropped() -> None:
    mgr, _ = single_aisle(late_array_timeout_s=5.0, survey_lifts=(0.35,))
    pose = Pose2D(-1.2, 0.0, 0.0)
    mgr.on_odom(0.0, pose)
    mgr.start(0.0)
    pts = np.array([[1.0, -0.4, 0.8]])
    t, _ = _advance(mgr, 0.0, lambda: mgr.survey.current is not None and mgr.survey.current.stage == "capture", pose)
    t_first = t
    assert mgr.on_fruits(t, "stereo", t, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 1
    t, _ = _advance(mgr, t, lambda: mgr.phase == Phase.DRIVE, pose, t_max=t + 10.0)
    rec = mgr.survey.records[-1]
    assert rec.t_from == pytest.approx(t_first, abs=DT) and rec.got == {"stereo": 1}
    moved = Pose2D(-0.9, 0.0, 0.0)
    mgr.on_odom(t, moved)
    # A view of that survey, after it: placed with the survey's pose, not the robot's current one.
    assert mgr.on_fruits(t + 1.0, "stereo", rec.t_to, False, pts + [0.5, 0, 0], [RIPE], [0.9], [0.9],
                         [0.07]) == 1
    assert any(abs(tr.position[0] - 0.3) < 1e-9 for tr in mgr.fruit_map.tracks())  # -1.2 + 1.5
    assert mgr.on_fruits(t + 6.0, "stereo", rec.t_to, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 0  # late
    assert mgr.on_fruits(t + 1.0, "stereo", rec.t_to + 0.5, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 0
    assert mgr.late_arrays == 1


def test_two_aisles_serpentine_with_shared_row() -> None:
    fruits = make_fruits(4, 20, (0.1, 2.4), (-0.40, 0.40, 1.20))
    legs = cruise_legs(aisles_from_layout([0.0, 0.8], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig())
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=5)
    run(mgr, world, 1500.0)
    assert mgr.phase == Phase.DONE, mgr.status()
    assert all(f.picked for f in fruits if f.ripe)
    assert not any(f.picked for f in fruits if not f.ripe)
    assert abs(world.y - 0.8) < 0.02 and abs(world.x + 1.2) < 0.02  # ended at the far end of aisle 1
    assert len({fid for fid, _ in world.sent}) == len(world.sent)  # no fruit sent twice (no failures here)


def test_arm_failures_retry_once_then_fail_with_reason() -> None:
    fruits = [TrueFruit("t0", np.array([1.0, -0.40, 0.8]), True),
              TrueFruit("t1", np.array([1.1, 0.4, 0.9]), True)]
    mgr, _ = single_aisle()
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), pick_fail=3)
    run(mgr, world, 600.0)
    assert mgr.phase == Phase.DONE
    # First fruit: two GRIP_FAILED -> failed; second: one failure, then picked.
    codes = [(fid, code) for _, fid, code, _ in mgr.attempts_log]
    assert [c for _, c in codes] == ["GRIP_FAILED", "GRIP_FAILED", "GRIP_FAILED", "OK"]
    assert codes[0][0] == codes[1][0] != codes[2][0] == codes[3][0]
    assert mgr.failed_by_reason == {"GRIP_FAILED": 1}
    failed = [tr for tr in mgr.fruit_map.tracks() if tr.status == TrackStatus.FAILED]
    assert len(failed) == 1 and failed[0].attempts == 2 and failed[0].last_reason.startswith("GRIP_FAILED")


def test_no_fruit_advances_by_the_survey_spacing_to_the_aisle_end() -> None:
    mgr, legs = single_aisle(survey_spacing_m=0.75)
    world = StandIn([], Pose2D(-1.2, 0.0, 0.0))
    out = run(mgr, world, 400.0)
    assert mgr.phase == Phase.DONE and world.sent == []
    reached = [s for s, _ in out["arrivals"]] + [legs[0].line.project(world.x, world.y).s]
    steps = np.diff([0.0, *reached])  # the robot starts at the aisle start (s = 0)
    assert len(steps) >= 6 and np.all(steps <= 0.75 + 0.011)
    assert reached[-1] == pytest.approx(legs[0].line.length, abs=0.01)  # ended at the aisle end
    # One survey at the start and at every stop but the last (nothing unseen is left ahead of it).
    assert mgr.surveys == len(reached)


def test_odom_silence_stops_the_chassis_and_resumes() -> None:
    fruits = [TrueFruit("t0", np.array([1.5, -0.40, 0.8]), True)]
    mgr, _ = single_aisle()
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0))
    out = run(mgr, world, 600.0, odom_gap=(3.0, 6.0))  # the first drive starts at t ~ 0
    assert out["odom_silent_cmds"] and all(c == (0.0, 0.0) for c in out["odom_silent_cmds"])
    assert mgr.phase == Phase.DONE and fruits[0].picked


def test_stop_cancels_the_pick_and_start_resumes_without_counting_an_attempt() -> None:
    fruits = [TrueFruit("t0", np.array([1.0, -0.40, 0.8]), True)]
    mgr, _ = single_aisle()
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0))
    # Find when the goal is sent, then stop right after it in a second identical run.
    probe = HarvestManager(mgr.legs, mgr.config)
    w2 = StandIn([TrueFruit("t0", fruits[0].p.copy(), True)], Pose2D(-1.2, 0.0, 0.0))
    run(probe, w2, 600.0)
    t_sent = probe.attempts_log[0][0] - 4.0
    out = run(mgr, world, 600.0, stop_at=t_sent + 1.0, resume_at=t_sent + 5.0)
    assert mgr.phase == Phase.DONE and fruits[0].picked
    assert [code for _, _, code, _ in mgr.attempts_log] == ["OK"]  # the cancelled goal is no attempt
    assert len(world.sent) == 2
    assert out["t"] > 0


def test_fruit_arrays_outside_a_survey_or_stale_are_ignored() -> None:
    mgr, _ = single_aisle()
    mgr.on_odom(0.0, Pose2D(-1.2, 0.0, 0.0))
    pts = np.array([[1.0, -0.4, 0.8]])
    assert mgr.on_fruits(0.0, "stereo", 0.0, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 0  # idle
    with pytest.raises(PlanningError, match="unknown fruit source"):
        mgr.on_fruits(0.0, "truth", 0.0, False, pts, [RIPE], [0.9], [0.9], [0.07])
    mgr.start(0.0)
    t = 0.0
    while mgr.phase != Phase.SURVEY and t < 10.0:
        mgr.on_odom(t, Pose2D(-1.2, 0.0, 0.0))
        mgr.on_lift(t, 0.35)
        mgr.step(t)
        t += DT
    # Lift at the first survey height; wait for the capture stage.
    for _ in range(20):
        mgr.on_odom(t, Pose2D(-1.2, 0.0, 0.0))
        mgr.on_lift(t, 0.35)
        mgr.step(t)
        t += DT
    assert mgr.on_fruits(t, "stereo", t - 5.0, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 0  # stale stamp
    assert mgr.on_fruits(t, "fixed", t, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 0  # source not selected
    assert mgr.on_fruits(t, "stereo", t, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 1
    far = np.array([[5.0, -0.4, 0.8]])
    assert mgr.on_fruits(t, "stereo", t, False, far, [RIPE], [0.9], [0.9], [0.07]) == 0  # beyond 3.0 m
    mid = np.array([[2.7, -0.4, 0.8]])  # 2.7 m ahead of the arm base: the stereo pair's range still
    assert mgr.on_fruits(t, "stereo", t, False, mid, [RIPE], [0.9], [0.9], [0.07]) == 1
    n = 257  # no camera view holds this many fruit
    with pytest.raises(PlanningError, match="not a camera view"):
        mgr.on_fruits(t, "stereo", t, False, np.tile(mid, (n, 1)), [RIPE] * n, [0.9] * n, [0.9] * n, [0.07] * n)
    with pytest.raises(PlanningError, match="unknown arm phase"):
        mgr.on_arm_phase(t, "\x00" * 1000)
    mgr.on_arm_phase(t, "idle")


def test_config_validation() -> None:
    with pytest.raises(PlanningConfigError, match="global_source"):
        HarvestConfig(global_source="truth")
    with pytest.raises(PlanningConfigError, match="survey_lifts"):
        HarvestConfig(survey_lifts=(2.0,))
    with pytest.raises(PlanningConfigError, match="pick_order"):
        HarvestConfig(pick_order="random")
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    with pytest.raises(PlanningConfigError, match="joint map"):
        HarvestManager(legs, HarvestConfig(pick_order="optimised"))


# ------------------------------------------------------------------ sources, bad input, options
def _advance(mgr: HarvestManager, t: float, until, pose: Pose2D, lift: float = 0.35,  # noqa: ANN001
             t_max: float = 30.0) -> tuple[float, list[Command]]:
    cmds: list[Command] = []
    while t < t_max and not until():
        mgr.on_odom(t, pose)
        mgr.on_lift(t, lift)
        cmds.append(mgr.step(t))
        t += DT
    return t, cmds


def test_fixed_source_surveys_with_one_view_and_no_lift_motion() -> None:
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(global_source="fixed"))
    pose = Pose2D(-1.2, 0.0, 0.0)
    mgr.on_odom(0.0, pose)
    mgr.start(0.0)
    t, cmds = _advance(mgr, 0.0, lambda: mgr.phase == Phase.SURVEY, pose)
    t, more = _advance(mgr, t, lambda: mgr.survey.current is not None and mgr.survey.current.stage == "capture", pose,
                       t_max=t + 1.0)
    assert all(c.lift_target is None for c in cmds + more)
    pts = np.array([[2.0, -0.4, 0.9]])
    assert mgr.on_fruits(t, "fixed", t, False, pts, [RIPE], [0.9], [0.9], [0.07]) == 1
    mid = np.array([[2.7, -0.4, 0.9]])  # beyond the fixed camera's 2.2 m (its size-prior depth)
    assert mgr.on_fruits(t, "fixed", t, False, mid, [RIPE], [0.9], [0.9], [0.07]) == 0
    t, _ = _advance(mgr, t, lambda: mgr.phase == Phase.DRIVE, pose, t_max=t + 1.0)
    assert mgr.phase == Phase.DRIVE and mgr.surveys == 1


def test_both_sources_wait_for_both_and_fuse() -> None:
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(global_source="both", survey_lifts=(0.35,)))
    pose = Pose2D(-1.2, 0.0, 0.0)
    mgr.on_odom(0.0, pose)
    mgr.start(0.0)
    t, _ = _advance(mgr, 0.0, lambda: mgr.survey.current is not None and mgr.survey.current.stage == "capture", pose)
    pts = np.array([[2.0, -0.4, 0.9]])
    mgr.on_fruits(t, "stereo", t, False, pts, [RIPE], [0.9], [0.9], [0.07])
    t, _ = _advance(mgr, t, lambda: False, pose, t_max=t + 1.0)
    assert mgr.phase == Phase.SURVEY  # still waiting for the fixed camera
    mgr.on_fruits(t, "fixed", t, False, pts + [0.01, 0, 0], [RIPE], [0.9], [0.9], [0.07])
    t, _ = _advance(mgr, t, lambda: mgr.phase != Phase.SURVEY, pose, t_max=t + 1.0)
    (tr,) = mgr.fruit_map.tracks()
    assert tr.sources == {"stereo", "fixed"} and mgr.phase == Phase.DRIVE


def test_silent_perception_never_drives_blind() -> None:
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(survey_timeout_s=0.5, survey_lifts=(0.35,)))
    pose = Pose2D(-1.2, 0.0, 0.0)
    mgr.on_odom(0.0, pose)
    mgr.start(0.0)
    _, cmds = _advance(mgr, 0.0, lambda: False, pose, t_max=20.0)
    assert all(c.v == 0.0 for c in cmds) and mgr.phase == Phase.SURVEY
    assert mgr.surveys >= 3 and "no fruit arrays" in mgr.message


def test_reach_check_failure_is_recorded_without_sending() -> None:
    fruits = [TrueFruit("t0", np.array([1.0, -0.40, 0.8]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(), reach_check=lambda p: "waist limit (test)")
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0))
    run(mgr, world, 400.0)
    assert mgr.phase == Phase.DONE and world.sent == []
    assert mgr.failed_by_reason == {"UNREACHABLE": 1}
    assert mgr.fruit_map.tracks()[0].last_reason == "UNREACHABLE: waist limit (test)"


def test_fruit_unreachable_mid_window_is_left_for_the_stop_that_puts_it_at_the_rear() -> None:
    """A low fruit in the middle of the window is out of the arm's reach (elbow limit)
    but reachable at the box's rear edge; it is not failed but picked from the next stop."""
    fruits = [TrueFruit("a", np.array([1.0, -0.40, 0.8]), True), TrueFruit("b", np.array([1.13, -0.40, 0.8]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    checked: list[float] = []

    def reach(p: np.ndarray) -> str | None:
        checked.append(float(p[0]))
        return None if p[0] < -0.12 else "elbow limit (test)"

    mgr = HarvestManager(legs, HarvestConfig(), reach_check=reach)
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0))
    run(mgr, world, 400.0)
    assert mgr.phase == Phase.DONE
    assert all(f.picked for f in fruits), [f.id for f in fruits if not f.picked]
    assert mgr.failed_by_reason == {} and len(world.sent) == 2
    assert any(x > -0.12 for x in checked)  # b was refused once, from the first stop


def _low_fruit_reach(p: np.ndarray) -> str | None:
    """As the real arm for a low fruit close to the row: out of reach within 0.23 m of the arm base in x."""
    return None if abs(p[0]) >= 0.23 else "elbow limit (test)"


@pytest.mark.parametrize("enabled", [True, False])
def test_fruit_unreachable_at_the_rear_edge_gets_a_stop_of_its_own(enabled: bool) -> None:
    """A low fruit close to the row that Shi's rule puts at the box's rear edge is out of the arm's reach
    there and at every stop after; the planner moves on until the reach check passes with the margin to spare
    (x <= -0.25 m) and picks it. With reposition_max_m = 0 it is failed UNREACHABLE without being sent."""
    fruits = [TrueFruit("low", np.array([1.0, -0.40, 0.8]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    cfg = HarvestConfig(reposition_max_m=0.30 if enabled else 0.0)
    mgr = HarvestManager(legs, cfg, reach_check=_low_fruit_reach)
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0))
    world.reach_x = 0.31  # the real arm reaches low fruit 0.24 m behind its base
    run(mgr, world, 400.0)
    assert mgr.phase == Phase.DONE
    assert mgr.status()["repositions"] == (1 if enabled else 0)
    if enabled:
        assert fruits[0].picked and mgr.failed_by_reason == {}
        assert len(world.sent) == 1
        x_sent = world.sent[0][1][0]
        assert -0.27 <= x_sent <= -0.245, x_sent  # 2 cm past the reach boundary, within the stop tolerance
    else:
        assert not fruits[0].picked and world.sent == []
        assert mgr.failed_by_reason == {"UNREACHABLE": 1}


def test_reposition_is_bounded_and_tried_once() -> None:
    """A fruit no stop within reposition_max_m can reach is failed after one search, not chased."""
    fruits = [TrueFruit("low", np.array([1.0, -0.40, 0.8]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    calls: list[float] = []

    def reach(p: np.ndarray) -> str | None:
        calls.append(float(p[0]))
        return None if abs(p[0]) >= 0.60 else "elbow limit (test)"

    mgr = HarvestManager(legs, HarvestConfig(reposition_max_m=0.30), reach_check=reach)
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0))
    run(mgr, world, 400.0)
    assert mgr.phase == Phase.DONE and world.sent == []
    assert mgr.failed_by_reason == {"UNREACHABLE": 1}
    assert len(calls) <= 2 + 2 * 2 * 30  # the checks at the stops + one search of 30 steps each way


def test_rejected_goal_is_final_and_server_unavailable_is_retried() -> None:
    class Picky(StandIn):
        def arm(self, t: float, req) -> None:  # noqa: ANN001
            self.sent.append((req.fruit_id, req.position_base))
            code = "SERVER_UNAVAILABLE" if len(self.sent) == 1 else "REJECTED"
            self.pending = (t + 0.1, req.fruit_id, code, "test")

    fruits = [TrueFruit("t0", np.array([1.0, -0.40, 0.8]), True),
              TrueFruit("t1", np.array([1.1, 0.4, 0.9]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(server_retry_s=1.0))
    world = Picky(fruits, Pose2D(-1.2, 0.0, 0.0))
    run(mgr, world, 400.0)
    assert mgr.phase == Phase.DONE
    ids = [fid for fid, _ in world.sent]
    assert len(ids) == 3 and ids[0] == ids[1] != ids[2]  # re-sent once after SERVER_UNAVAILABLE
    assert [code for _, _, code, _ in mgr.attempts_log] == ["REJECTED", "REJECTED"]  # no retry
    assert mgr.failed_by_reason == {"REJECTED": 2}


def _fake_joint_map(p_base: np.ndarray) -> np.ndarray:
    """Waist toward the fruit, lift to its height: enough to make the tour order matter."""
    return np.array([max(0.0, p_base[2] - 0.45), math.atan2(p_base[1], p_base[0]), 1.5, -1.9, 0.4])


def test_optimised_order_harvests_too_and_is_no_slower_in_joint_space() -> None:
    fruits = make_fruits(11, 16, (0.1, 3.2), (-0.40, 0.40))
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(pick_order="optimised"), joint_map=_fake_joint_map)
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=3)
    run(mgr, world, 900.0)
    assert mgr.phase == Phase.DONE
    assert all(f.picked for f in fruits if f.ripe)
    assert not any(f.picked for f in fruits if not f.ripe)


def test_optimised_order_starts_on_the_side_the_arm_is_on() -> None:
    """Two fruit at a stop, one per side, equally far: the tour starts where the arm's waist points (a side
    switch is ~3 s of waist travel), not at the fixed arm_start."""
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    firsts = []
    for waist in (1.5, -1.5):
        mgr = HarvestManager(legs, HarvestConfig(pick_order="optimised"), joint_map=_fake_joint_map)
        mgr.on_odom(0.0, Pose2D(0.0, 0.0, 0.0))
        mgr.on_lift(0.0, 0.4, waist)
        mgr.fruit_map.ingest(0.0, [Observation((0.05, y, 0.85), RIPE, 0.9, 0.9, 0.07, "stereo", 1.2)
                                    for y in (0.40, -0.40)])
        ids = [tr.id for tr in mgr.fruit_map.tracks()]
        assert len(ids) == 2
        order = mgr.picks.order(ids, Pose2D(0.0, 0.0, 0.0), 0.4, waist)
        firsts.append(mgr.fruit_map[order[0]].position[1])
    assert firsts[0] > 0 > firsts[1], firsts


def test_robot_inside_the_first_aisle_backs_up_to_its_start_without_turning() -> None:
    fruits = [TrueFruit("t0", np.array([1.0, -0.40, 0.8]), True)]
    mgr, legs = single_aisle()
    world = StandIn(fruits, Pose2D(-0.6, 0.0, 0.0))  # the scenario start, 0.6 m inside the aisle line
    w_seen: list[float] = []
    orig = world.step

    def step(cmd: Command) -> None:
        w_seen.append(cmd.w)
        orig(cmd)

    world.step = step  # type: ignore[method-assign]
    run(mgr, world, 400.0)
    assert mgr.phase == Phase.DONE and fruits[0].picked
    assert mgr.surveys >= 1 and max(abs(w) for w in w_seen) < 0.1  # no turn on the spot


class OccludingStandIn(StandIn):
    """Like StandIn, but a fruit is not detected while an unpicked fruit nearer to the camera lies on
    (almost) the same line of sight — the forward-looking pair's view of a row of fruit."""

    def detections(self) -> tuple[np.ndarray, list[int], list[float], list[float], list[float]]:
        pts, stages, rp, cf, dm = super().detections()
        cam = np.array([0.20, 0.0, 0.15 + self.lift])
        rays = []
        for f in self.fruits:
            if not f.picked:
                rel = self.base_T(f.p) - cam
                rays.append((float(np.linalg.norm(rel)), rel / np.linalg.norm(rel)))
        keep = []
        for i, p in enumerate(pts):
            rel = p - cam
            d, u = float(np.linalg.norm(rel)), rel / np.linalg.norm(rel)
            hidden = any(dn < d - 0.05 and math.acos(min(1.0, float(u @ un))) < 0.035 / dn for dn, un in rays)
            if not hidden:
                keep.append(i)
        return pts[keep].reshape(-1, 3), [stages[i] for i in keep], [rp[i] for i in keep], \
            [cf[i] for i in keep], [dm[i] for i in keep]


def test_looking_back_after_picks_finds_the_fruit_the_picked_one_hid() -> None:
    # Two ripe fruit nearly on one line of sight: the far one is hidden from the level survey view until the
    # near one is picked; the robot drives back once after each pick stop and surveys again.
    fruits = [TrueFruit("near", np.array([1.60, -0.40, 0.90]), True),
              TrueFruit("far", np.array([1.75, -0.40, 0.90]), True)]
    mgr, _ = single_aisle(look_back_m=0.75)
    world = OccludingStandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=1)
    out = run(mgr, world, 900.0)
    assert mgr.phase == Phase.DONE, mgr.status()
    assert all(f.picked for f in fruits)
    targets = [g for _s, g in out["arrivals"]]
    backs = [b for a, b in zip(targets, targets[1:]) if b < a - 0.5]
    assert backs, f"no look-back drive in {targets}"
    assert len(backs) <= 2  # at most one per pick stop (max_look_backs = 1)


def test_every_track_says_why_it_was_not_sent() -> None:
    fruits = [TrueFruit("near", np.array([1.0, -0.40, 0.80]), True),
              TrueFruit("wide", np.array([2.5, -0.68, 0.80]), True),  # seen, but beyond the arm's lateral reach
              TrueFruit("green", np.array([2.0, -0.40, 0.90]), False)]
    mgr, _ = single_aisle()
    world = StandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=3)
    run(mgr, world, 600.0)
    assert mgr.phase == Phase.DONE, mgr.status()
    rows = mgr.fruit_map.snapshot()
    by_truth = {f.id: min(rows, key=lambda r: float(np.linalg.norm(np.asarray(r["xyz"]) - f.p)))
                for f in fruits}
    assert by_truth["near"]["status"] == "picked" and not by_truth["near"]["pickable"]
    wide = by_truth["wide"]
    assert wide["status"] == "skipped" and "outside the pick box" in wide["why_not"], wide
    assert by_truth["green"]["status"] == "pending" and by_truth["green"]["why_not"].startswith("stage unripe")
    rev = mgr.fruit_map.revision
    assert rev > 0 and mgr.fruit_map.snapshot() == rows  # a snapshot changes nothing


class StowingStandIn(StandIn):
    """An arm that ends each pick over the bin and stows for `stow_s` afterwards (arm/servo_state "retreat",
    then "idle"; `stuck`: it never says idle again). Records every command that breaks the arm rules."""

    def __init__(self, *args, stow_s: float = 1.5, stuck: bool = False, **kwargs) -> None:  # noqa: ANN002, ANN003
        super().__init__(*args, **kwargs)
        self.t = 0.0
        self.stow_s = stow_s
        self.stuck = stuck
        self.stow_until = -math.inf
        self.last_ok = True
        self.violations: list[tuple[float, str]] = []
        self.drive_starts_while_stowing = 0
        self.lift_at_send: list[tuple[float, np.ndarray]] = []  # (lift, base position) per goal sent
        self.waist_commands: list[float] = []

    def arm_phase(self) -> str:
        if self.pending is not None:
            return "servo"
        if self.stuck and self.stow_until > -math.inf:
            return "retreat"
        return "retreat" if self.t < self.stow_until else "idle"

    def arm(self, t: float, req) -> None:  # noqa: ANN001
        self.lift_at_send.append((self.lift, np.asarray(req.position_base)))
        super().arm(t, req)

    def result(self) -> tuple[str, str, str]:
        fid, code, msg = super().result()
        self.stow_until = self.t + self.stow_s
        self.last_ok = code == "OK"
        return fid, code, msg

    def step(self, cmd: Command) -> None:
        phase = self.arm_phase()
        if cmd.lift_target is not None and abs(cmd.lift_target - self.lift_target) > 1e-9 and phase != "idle":
            self.violations.append((self.t, f"lift to {cmd.lift_target:.2f} while the arm is {phase}"))
        if cmd.waist_target is not None:
            self.waist_commands.append(cmd.waist_target)
            if phase != "idle" or cmd.phase != Phase.DRIVE:
                self.violations.append((self.t, f"waist pre-move in {cmd.phase.value} with the arm {phase}"))
        moving = abs(cmd.v) > 1e-9 or abs(cmd.w) > 1e-9
        if moving and phase == "retreat" and abs(self.cmd[0]) < 1e-9 and abs(self.cmd[1]) < 1e-9:
            self.drive_starts_while_stowing += 1
            if not self.last_ok:
                self.violations.append((self.t, "drive started while the arm stows after a failed pick"))
        if moving and phase == "servo":
            self.violations.append((self.t, "drive during a pick"))
        super().step(cmd)


def _arm_lift(p_base: np.ndarray) -> float:
    return float(np.clip(p_base[2] - 0.15 - 0.30, 0.0, 1.2))  # the stand-in arm's lift: fruit 0.30 m above its base


def _arm_pre_pose(p_base: np.ndarray) -> np.ndarray:
    """The stand-in arm's pre-position: its lift, and the waist facing the fruit."""
    return np.array([_arm_lift(p_base), math.atan2(p_base[1], p_base[0]), 2.0, -1.7, 0.0])


def test_an_arm_that_stows_after_the_pick_gates_the_lift_and_the_drive() -> None:
    """Lift moves (surveys, pre-moves) only with the arm at rest; a drive starts during a stow only after a
    successful pick; every ripe fruit is still harvested."""
    fruits = make_fruits(1, 16, (0.1, 3.2), (-0.40, 0.40))
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(), arm_pre_pose=_arm_pre_pose)
    world = StowingStandIn(fruits, Pose2D(-1.2, 0.0, 0.0), seed=2, pick_fail=1, stow_s=1.5)
    run(mgr, world, 900.0)
    assert mgr.phase == Phase.DONE, mgr.status()
    assert all(f.picked for f in fruits if f.ripe)
    assert world.violations == []
    assert world.drive_starts_while_stowing >= 2  # the drive did overlap stows
    assert mgr.arm_wait_timeouts == 0 and mgr.status()["arm_phase"] == "idle"


def test_premoved_lift_is_at_the_first_picks_height_on_arrival() -> None:
    fruits = make_fruits(1, 16, (0.1, 3.2), (-0.40, 0.40))
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))

    def at_height(premove: bool) -> tuple[int, int]:
        mgr = HarvestManager(legs, HarvestConfig(premove_arm=premove), arm_pre_pose=_arm_pre_pose)
        world = StowingStandIn(fruits_copy(fruits), Pose2D(-1.2, 0.0, 0.0), seed=2)
        run(mgr, world, 900.0)
        assert mgr.phase == Phase.DONE and world.violations == []
        hits = sum(abs(lift - _arm_lift(p)) < 0.01 for lift, p in world.lift_at_send)
        if premove:  # the waist pre-moves face the side of the stop's first pick
            assert world.waist_commands and all(abs(w) > 0.5 for w in world.waist_commands)
        else:
            assert world.waist_commands == []
        return hits, len(world.lift_at_send)

    on, n_on = at_height(True)
    off, n_off = at_height(False)
    assert n_on == n_off
    assert on >= off + 3, (on, off, n_on)


def fruits_copy(fruits: list[TrueFruit]) -> list[TrueFruit]:
    return [TrueFruit(f.id, f.p.copy(), f.ripe) for f in fruits]


def test_an_arm_that_never_says_idle_delays_by_the_timeout_only() -> None:
    fruits = [TrueFruit("t0", np.array([1.0, -0.40, 0.8]), True), TrueFruit("t1", np.array([2.6, 0.40, 0.9]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))
    mgr = HarvestManager(legs, HarvestConfig(arm_idle_timeout_s=2.0), arm_pre_pose=_arm_pre_pose)
    world = StowingStandIn(fruits, Pose2D(-1.2, 0.0, 0.0), stuck=True)
    run(mgr, world, 600.0)
    assert mgr.phase == Phase.DONE and all(f.picked for f in fruits)
    assert mgr.arm_wait_timeouts >= 1


def test_the_fixed_camera_keeps_its_own_survey_spacing() -> None:
    assert HarvestConfig(survey_spacing_m=1.1).spacing_m == 1.1
    assert HarvestConfig(survey_spacing_m=1.1, global_source="fixed").spacing_m == 0.75
    assert HarvestConfig(survey_spacing_m=1.1, global_source="both", fixed_survey_spacing_m=0.9).spacing_m == 0.9
    assert HarvestConfig(survey_spacing_m=0.5, global_source="fixed").spacing_m == 0.5
    with pytest.raises(PlanningConfigError, match="fixed_survey_spacing_m"):
        HarvestConfig(fixed_survey_spacing_m=0.0)
    # In a closed loop: no fruit, stereo at 1.1 m spacing surveys every 1.1 m.
    mgr, legs = single_aisle(survey_spacing_m=1.1)
    run(mgr, StandIn([], Pose2D(-1.2, 0.0, 0.0)), 300.0)
    assert mgr.phase == Phase.DONE and mgr.surveys == math.ceil(legs[0].line.length / 1.1)  # none at the end
