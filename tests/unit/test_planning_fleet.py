"""Open-ended harvest managers (fleet robots) in a closed loop with the pure coordinator and the kinematic
stand-ins of test_planning_harvest: aisles handed out per request, shared rows split by the work bands,
a robot that stops reporting has its aisle finished by the other."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from picker_core.planning.cruise import Pose2D
from picker_core.planning.errors import PlanningError
from picker_core.planning.fleet import CoordinatorConfig, FleetCoordinator, FleetEvent
from picker_core.planning.fleet_layout import FleetLayout, FleetLayoutParams, work_legs
from picker_core.planning.fleet_member import FleetMember
from picker_core.planning.harvest import HarvestConfig, HarvestManager, Phase
from test_planning_harvest import DT, StandIn, TrueFruit, make_fruits

CENTRES = (0.0, 0.8, 1.6)
X_RANGE = (-1.1, 3.0)  # planted 0 .. 1.9 m
ROWS = (-0.4, 0.4, 1.2, 2.0)


class Robot:
    """One fleet robot: its manager, the node's fleet-client decisions, its world (stand-in)."""

    def __init__(self, name: str, fruits: list[TrueFruit], start: Pose2D, seed: int) -> None:
        self.name = name
        self.mgr = HarvestManager([], HarvestConfig(), open_ended=True)
        self.member = FleetMember(self.mgr, retry_s=1.0)
        self.world = StandIn(fruits, start, seed=seed)
        self.alive = True
        self.picked_ids: list[str] = []


def fleet_loop(robots: list[Robot], co: FleetCoordinator, t_max: float,
               kill: tuple[str, int] | None = None) -> list[FleetEvent]:
    """Every robot in lock-step with the coordinator (claims answered at once, as a service would); returns
    the coordinator's events."""
    t = 0.0
    events: list[FleetEvent] = []
    for r in robots:
        r.mgr.on_odom(t, r.world.pose())
        assert r.mgr.start(t)[0]
    while t < t_max and not all(r.mgr.phase == Phase.DONE or not r.alive for r in robots):
        for r in robots:
            if not r.alive:
                continue
            m, w = r.mgr, r.world
            m.on_odom(t, w.pose())
            m.on_lift(t, w.lift)
            if int(round(t / DT)) % 4 == 0:
                m.on_fruits(t, "stereo", t, False, *w.detections())
            if w.pending is not None and t >= w.pending[0]:
                fid, code, msg = w.result()
                if code == "OK":
                    r.picked_ids.append(msg.split()[-1])
                m.on_pick_result(t, fid, code, msg)
            if r.member.due(t):
                g = co.claim(t, r.name, w.x, w.y, finished=r.member.asked(t), robot_t=t)
                le = g.lease
                if le is None:
                    r.member.on_answer(t, g.status, "", [], (0, 0), (0, 0), -1, (0.0, 0.0), g.message)
                else:
                    wk = le.work
                    r.member.on_answer(t, g.status, le.id, wk.route, wk.start, wk.end, le.aisle, wk.band, g.message)
            cmd = m.step(t)
            p = r.member.progress()
            if p is not None and int(round(t / DT)) % 10 == 0:
                co.progress(t, r.name, p.lease, p.work_s, p.picked, p.attempts, p.phase, t)
            if cmd.cancel_pick and w.pending is not None:
                w.pending = (t + 0.1, w.pending[1], "CANCELED", "canceled")
            if cmd.pick is not None:
                assert w.pending is None
                w.arm(t, cmd.pick)
            w.step(cmd)
            if kill is not None and r.name == kill[0] and len(r.picked_ids) >= kill[1]:
                r.alive = False  # its graph dies: no more reports, no more picks
                kill = None
        co.check(t)
        for e in co.drain_events():
            events.append(e)
            if e.kind == "revoked":
                for r in robots:
                    if r.alive and r.name == e.robot:
                        r.member.on_revoked(t, e.lease)
        t += DT
    return events


def shared_row_fruits() -> list[TrueFruit]:
    return make_fruits(4, 36, (0.1, 1.8), ROWS)


def coordinator(**cfg) -> FleetCoordinator:  # noqa: ANN003
    return FleetCoordinator(FleetLayout(FleetLayoutParams(aisle_centres_y=CENTRES, aisle_x_range=X_RANGE)),
                            CoordinatorConfig(**cfg))


def test_two_robots_with_separate_worlds_pick_every_ripe_fruit_once() -> None:
    """Each robot has its own copy of the world (as each its own simulator) and nothing tells one what the
    other picked: the work bands alone keep them off each other's side of the shared rows."""
    fruits = shared_row_fruits()
    robots = [Robot("robot1", copy.deepcopy(fruits), Pose2D(-0.6, 0.0, 0.0), 1),
              Robot("robot2", copy.deepcopy(fruits), Pose2D(-0.6, 0.8, 0.0), 2)]
    co = coordinator()
    fleet_loop(robots, co, 2500.0)
    assert all(r.mgr.phase == Phase.DONE for r in robots), [r.mgr.status()["message"] for r in robots]
    picked = robots[0].picked_ids + robots[1].picked_ids
    ripe = {f.id for f in fruits if f.ripe}
    shared = {f.id for f in fruits if f.ripe and (abs(f.p[1] - 0.4) < 0.1 or abs(f.p[1] - 1.2) < 0.1)}
    assert len(ripe & shared) >= 6  # the test is about the shared rows
    assert sorted(picked) == sorted(set(picked)), "a fruit was picked twice"
    assert set(picked) == ripe
    assert co.complete and co.aisles_harvested() == [0, 1, 2]
    waits = [r.mgr.status()["phase_time_s"].get("wait", 0.0) for r in robots]
    assert all(w >= 0.0 for w in waits) and "wait" in robots[0].mgr.status()["phase_time_s"]


def test_a_dead_robots_aisle_is_finished_by_the_other() -> None:
    """robot1 dies after its 3rd pick; its world's picks are gone from robot2's world too (one world)."""
    fruits = shared_row_fruits()
    robots = [Robot("robot1", fruits, Pose2D(-0.6, 0.0, 0.0), 1), Robot("robot2", fruits, Pose2D(-0.6, 0.8, 0.0), 2)]
    co = coordinator(liveness_timeout_s=5.0)
    ev = fleet_loop(robots, co, 3000.0, kill=("robot1", 3))
    assert not robots[0].alive and robots[1].mgr.phase == Phase.DONE
    rev = [e for e in ev if e.kind == "revoked"]
    assert len(rev) == 1 and rev[0].robot == "robot1" and rev[0].aisle == 0
    handovers = [e for e in ev if e.kind == "handout" and e.detail["handover"]]
    assert len(handovers) == 1 and handovers[0].robot == "robot2"
    picked = robots[0].picked_ids + robots[1].picked_ids
    assert len(robots[0].picked_ids) == 3 and sorted(picked) == sorted(set(picked))
    assert set(picked) == {f.id for f in fruits if f.ripe}
    assert co.aisles_harvested() == [0, 1, 2]


def test_abandon_drops_revoked_work_and_waits_and_finish_ends() -> None:
    r = Robot("robot1", [], Pose2D(-0.6, 0.0, 0.0), 1)
    lay = FleetLayout(FleetLayoutParams(aisle_centres_y=CENTRES, aisle_x_range=X_RANGE))
    m = r.mgr
    m.on_odom(0.0, r.world.pose())
    assert m.start(0.0)[0]
    m.step(0.0)
    assert m.phase == Phase.WAIT  # no work yet
    wk = lay.work(lay.whole(1), 1, -0.6, 0.0)
    first = m.add_work(0.05, work_legs(wk.route, wk.start, wk.end, 1, wk.band))
    assert first == 0 and m.phase == Phase.DRIVE
    t = 0.05
    for _ in range(40):
        t += DT
        m.on_odom(t, r.world.pose())
        r.world.step(m.step(t))
    m.abandon(t, first, "lease revoked")
    assert m.phase == Phase.WAIT and m.legs == [] and m.message == "lease revoked"
    assert m.step(t + DT).v == 0.0
    m.finish(t + DT, "retired")
    assert m.phase == Phase.DONE and m.message == "retired"
    with pytest.raises(PlanningError):
        HarvestManager([], HarvestConfig()).add_work(0.0, [])
    with pytest.raises(PlanningError):
        m.add_work(0.0, [])
    assert np.isfinite(m.status()["phase_time_s"]["wait"])
