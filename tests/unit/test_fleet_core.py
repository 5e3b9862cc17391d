"""The fleet coordinator's pure core: layout (work bands, routes that cross no plant row), hand-out per
request, liveness and progress watching, and the hand-over of a dead or stuck robot's remaining work."""

from __future__ import annotations

import math

import pytest
from picker_core.planning.errors import PlanningConfigError
from picker_core.planning.fleet import CoordinatorConfig, FleetCoordinator, GrantStatus
from picker_core.planning.fleet_layout import FleetLayout, FleetLayoutParams, Segment, work_legs

CENTRES = (0.0, 0.8, 1.6, 2.4)
X_RANGE = (-1.1, 7.1)  # planted 0..6 m with the 1.1 m survey lead


def layout(**kw) -> FleetLayout:  # noqa: ANN003
    return FleetLayout(FleetLayoutParams(aisle_centres_y=kw.pop("centres", CENTRES), aisle_x_range=X_RANGE, **kw))


def coordinator(**kw) -> FleetCoordinator:  # noqa: ANN003
    return FleetCoordinator(layout(), CoordinatorConfig(**kw))


def test_every_fruit_of_a_shared_row_belongs_to_exactly_one_aisle_and_its_band_says_so() -> None:
    lay = layout()
    rows = [-0.4, 0.4, 1.2, 2.0, 2.8]
    for row in rows:
        for dy in (-0.07, -0.02, 0.0, 0.03, 0.07):  # across the canopy
            y = row + dy
            owner = lay.owner(y)
            takers = []
            for k, c in enumerate(CENTRES):
                lateral_in_reach = 0.25 <= abs(y - c) <= 0.55
                for d in (1, -1):
                    lo, hi = lay.band(k, d)
                    lateral = (y - c) * d  # left of the driving direction is +
                    if lateral_in_reach and lo <= lateral <= hi:
                        takers.append((k, d))
            # One aisle takes it, whichever way it is driven, and it is the owner.
            assert {k for k, _ in takers} == {owner}, (y, takers)
            assert len(takers) == 2
    # The lowest aisle picks both its rows, every other one the row on its +y side only.
    assert lay.band(0, 1) == (-math.inf, math.inf)
    assert lay.band(2, 1) == (0.0, math.inf) and lay.band(2, -1) == (-math.inf, 0.0)
    assert layout(shared_rows=False).band(2, 1) == (-math.inf, math.inf)


def test_routes_stay_on_aisle_lines_and_headlands() -> None:
    lay = layout()
    lo, hi = lay.headlands
    planted = lay.planted
    cases = [((6.0 + 1.1, 0.0), (7.1, 1.6)), ((3.0, 0.8), (-1.1, 2.4)), ((-0.6, 0.0), (-1.1, 0.0)),
             ((5.5, 2.4), (7.1, 0.0)), ((2.0, 0.0), (2.5, 0.0))]
    for frm, to in cases:
        pts = lay.route(frm, to)
        assert pts[0] == pytest.approx(frm) and pts[-1] == pytest.approx(to)
        for a, b in zip(pts, pts[1:]):
            if abs(a[1] - b[1]) > 1e-9:  # a move across aisles: only in a headland, straight along x = const
                assert a[0] == pytest.approx(b[0])
                assert a[0] <= planted[0] or a[0] >= planted[1], (frm, to, pts)
            else:
                assert any(abs(a[1] - c) < 0.11 for c in CENTRES), (frm, to, pts)
    # The nearer headland is used: from mid-aisle near the +x end, out at +x.
    assert lay.route((5.5, 2.4), (7.1, 0.0))[1] == pytest.approx((hi, 2.4))
    assert lay.route((0.5, 0.8), (-1.1, 2.4))[1] == pytest.approx((lo, 0.8))


def test_work_lines_carry_the_survey_lead_and_are_clipped_to_the_headlands() -> None:
    lay = layout()
    w = lay.work(Segment(1, 2.0, 6.0), -1, 7.1, 0.0)
    assert w.start == pytest.approx((7.1, 0.8)) and w.end == pytest.approx((0.9, 0.8))
    assert w.x_at(1.0) == pytest.approx(6.1)
    legs = work_legs(w.route, w.start, w.end, 1, w.band)
    assert [leg.aisle for leg in legs] == [None, 1]  # along the headland, then the aisle
    assert legs[-1].band == w.band == (-math.inf, 0.0)
    with pytest.raises(PlanningConfigError):
        work_legs(w.route, w.start, w.end, 1, (0.0, 0.0))
    with pytest.raises(PlanningConfigError):
        FleetLayout(FleetLayoutParams(aisle_centres_y=(), aisle_x_range=X_RANGE))
    with pytest.raises(PlanningConfigError):
        FleetLayout(FleetLayoutParams(aisle_centres_y=(0.0,), aisle_x_range=(0.0, 2.0)))


def test_hand_out_per_request_nearest_first_and_asking_again_returns_the_same_lease() -> None:
    co = coordinator()
    starts = {"robot1": (-0.6, 0.0), "robot2": (-0.6, 0.8)}
    g1 = co.claim(0.0, "robot1", *starts["robot1"], robot_t=0.0)
    g2 = co.claim(0.1, "robot2", *starts["robot2"], robot_t=0.0)
    assert g1.status == g2.status == GrantStatus.GRANTED
    assert g1.lease is not None and g2.lease is not None
    assert (g1.lease.aisle, g2.lease.aisle) == (0, 1)
    assert g1.lease.work.direction == 1 and g1.lease.work.segment == Segment(0, 0.0, 6.0)
    again = co.claim(0.2, "robot1", *starts["robot1"])
    assert again.lease is g1.lease  # a lost answer costs nothing
    # robot1 finishes aisle 0 at the +x headland: the nearest free aisle is 2, entered from +x.
    g3 = co.claim(10.0, "robot1", 7.1, 0.0, finished=g1.lease.id)
    assert g3.lease is not None and g3.lease.aisle == 2 and g3.lease.work.direction == -1
    g4 = co.claim(11.0, "robot2", 7.1, 0.8, finished=g2.lease.id)
    assert g4.lease is not None and g4.lease.aisle == 3
    # Nothing left but active work: wait; all done: finished, once.
    assert co.claim(12.0, "robot3", -0.6, 1.6).status == GrantStatus.WAIT
    co.claim(20.0, "robot1", -1.1, 1.6, finished=g3.lease.id)
    assert co.claim(20.5, "robot1", -1.1, 1.6).status == GrantStatus.WAIT
    assert co.claim(21.0, "robot2", -1.1, 2.4, finished=g4.lease.id).status == GrantStatus.FINISHED
    assert co.complete and co.aisles_harvested() == [0, 1, 2, 3]
    kinds = [e.kind for e in co.drain_events()]
    assert kinds.count("handout") == 4 and kinds.count("done") == 4 and kinds.count("finished") == 1
    with pytest.raises(PlanningConfigError):
        co.claim(22.0, "", 0.0, 0.0)


def test_a_silent_robot_is_dead_and_what_it_had_not_passed_goes_to_the_next_claim_first() -> None:
    co = coordinator(liveness_timeout_s=5.0, handover_overlap_m=0.5)
    g1 = co.claim(0.0, "robot1", -0.6, 0.0, robot_t=0.0)
    g2 = co.claim(0.0, "robot2", -0.6, 0.8, robot_t=0.0)
    assert g1.lease is not None and g2.lease is not None
    for k in range(1, 40):  # robot1 works 0.1 m per report up to s = 3.9 m of its line (x = 2.8 m)
        co.progress(k * 0.5, "robot1", g1.lease.id, 0.1 * k, k // 10, k // 8, "pick", robot_t=k * 0.5)
        co.progress(k * 0.5, "robot2", g2.lease.id, 0.1 * k, 0, 0, "drive", robot_t=k * 0.5)
        co.check(k * 0.5)
    assert [e.kind for e in co.drain_events()] == ["handout", "handout"]  # no one dead while reporting
    t_last = 39 * 0.5
    for k in range(1, 20):  # robot1 is silent, robot2 carries on
        t = t_last + k * 0.5
        co.progress(t, "robot2", g2.lease.id, 4.0 + 0.1 * k, 0, 0, "drive", robot_t=t)
        co.check(t)
    ev = co.drain_events()
    dead = [e for e in ev if e.kind == "dead"]
    assert len(dead) == 1 and dead[0].robot == "robot1" and dead[0].t > t_last + 5.0
    revoked = [e for e in ev if e.kind == "revoked"]
    assert revoked[0].lease == g1.lease.id and revoked[0].detail["why"] == "dead"
    assert g1.lease.state == "revoked"
    # Reached s = 3.9 m of a line starting at x = -1.1: x = 2.8, minus the 0.5 m overlap.
    assert revoked[0].detail["x_from"] == pytest.approx(2.3) and revoked[0].detail["x_to"] == pytest.approx(6.0)
    # robot2 finishes aisle 1 at +x: the remainder comes before the untouched aisles 2 and 3.
    g3 = co.claim(40.0, "robot2", 7.1, 0.8, finished=g2.lease.id)
    assert g3.lease is not None and g3.lease.handover and g3.lease.aisle == 0
    assert g3.lease.work.segment == Segment(0, pytest.approx(2.3), 6.0)
    assert g3.lease.work.direction == -1  # entered from the +x headland where robot2 stands
    assert g3.lease.work.end[0] == pytest.approx(2.3 - 1.1)
    # A late report about the revoked lease changes nothing; robot1 is alive again and may work.
    co.progress(41.0, "robot1", g1.lease.id, 5.0, 9, 9, "pick", robot_t=41.0)
    assert g1.lease.reached_s == pytest.approx(3.9)
    assert any(e.kind == "returned" for e in co.drain_events())
    g4 = co.claim(41.5, "robot1", 2.8, 0.0)
    assert g4.status == GrantStatus.GRANTED and g4.lease is not None and g4.lease.aisle in (2, 3)
    assert 0 not in co.aisles_harvested()


def test_a_robot_without_progress_is_stuck_retired_and_refused() -> None:
    co = coordinator(stuck_timeout_s=30.0, liveness_timeout_s=1000.0)
    g = co.claim(0.0, "robot1", -0.6, 0.0, robot_t=100.0)
    assert g.lease is not None
    for k in range(100):  # heartbeats on the robot's clock, never a change of place, picks or phase
        co.progress(float(k), "robot1", g.lease.id, 2.0, 3, 4, "survey", robot_t=100.0 + k)
        co.check(float(k))
    ev = co.drain_events()
    stuck = [e for e in ev if e.kind == "stuck"]
    assert len(stuck) == 1 and stuck[0].detail["no_progress_s"] == pytest.approx(31.0)
    assert co.claim(101.0, "robot1", 0.9, 0.0).status == GrantStatus.REFUSED
    # Its remainder (not passed: from s = 2.0 m, x = 0.9 m, minus the overlap) waits for another robot.
    g2 = co.claim(101.0, "robot2", -0.6, 0.8)
    assert g2.lease is not None and g2.lease.handover and g2.lease.work.segment.x_from == pytest.approx(0.4)


def test_a_robot_that_died_on_its_way_leaves_the_whole_segment_and_one_past_the_end_leaves_nothing() -> None:
    co = coordinator(liveness_timeout_s=2.0)
    g1 = co.claim(0.0, "robot1", -0.6, 0.0)
    g2 = co.claim(0.0, "robot2", -0.6, 0.8)
    assert g1.lease is not None and g2.lease is not None
    co.progress(1.0, "robot1", g1.lease.id, math.nan, 0, 0, "drive")  # still on the approach
    co.progress(1.0, "robot2", g2.lease.id, 8.2, 20, 21, "drive")  # at the end of its line
    co.check(10.0)
    assert [p.segment for p in co.pending[:1]] == [Segment(0, 0.0, 6.0)]
    assert g2.lease.left_nothing and 1 in co.aisles_harvested()


def test_config_rejects_bad_timeouts() -> None:
    with pytest.raises(PlanningConfigError):
        CoordinatorConfig(liveness_timeout_s=0.0)
    with pytest.raises(PlanningConfigError):
        coordinator().claim(0.0, "robot1", math.nan, 0.0)
