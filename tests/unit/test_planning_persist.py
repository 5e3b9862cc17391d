"""A restarted planner resumes from its state file: the fruit map, the mission's place and the outstanding goal
survive, no fruit is picked twice or skipped (picker_core.planning.persist), in the closed loop of
test_planning_liveness (an arm that names its goal in every report)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from picker_core.planning import persist
from picker_core.planning.cruise import Pose2D, aisles_from_layout, cruise_legs
from picker_core.planning.errors import PlanningError
from picker_core.planning.fruit_map import TrackStatus
from picker_core.planning.harvest import HarvestConfig, HarvestManager, Phase
from test_planning_harvest import DT, TrueFruit, make_fruits
from test_planning_liveness import ReportingArm

LEGS = cruise_legs(aisles_from_layout([0.0], -1.2, 3.6))


def new_manager() -> HarvestManager:
    return HarvestManager(LEGS, HarvestConfig(server_retry_s=1.0))


def run_with_restarts(fruits: list[TrueFruit], restart_when, t_max: float = 900.0):  # noqa: ANN001, ANN201
    """Harvest; at each moment `restart_when(mgr, t)` says, the manager is replaced by a new one restored from
    a JSON round trip of its snapshot (the planner process restarted). Returns (manager, arm, restarts)."""
    arm = ReportingArm(fruits, Pose2D(-1.2, 0.0, 0.0))
    mgr = new_manager()
    t = 0.0
    mgr.on_odom(t, arm.pose())
    assert mgr.start(t)[0]
    next_frame, n_goal, restarts = 0.0, 0, []
    while t < t_max and mgr.phase != Phase.DONE:
        if restart_when(mgr, t):
            doc = json.loads(json.dumps(persist.snapshot(mgr)))
            mgr = new_manager()
            restarts.append((t, doc["phase"], persist.restore(mgr, doc, t)))
        rep = arm.report(t)
        if rep is not None:
            mgr.on_arm_phase(t, *rep)
        mgr.on_odom(t, arm.pose())
        mgr.on_lift(t, arm.lift)
        if t >= next_frame:
            next_frame = t + 0.2
            mgr.on_fruits(t, "stereo", t, False, *arm.detections())
        if arm.pending is not None and t >= arm.pending[0]:
            assert arm.goal is not None
            goal_id = arm.goal[1]
            mgr.on_pick_result(t, *arm.result(), goal_id)
        cmd = mgr.step(t)
        if cmd.pick is not None:
            n_goal += 1
            mgr.goal_sent(cmd.pick.fruit_id, f"goal{n_goal}")
            assert arm.pending is None, "two goals at once"
            arm.send(t, cmd.pick, f"goal{n_goal}")
            mgr.goal_accepted(t, cmd.pick.fruit_id)
        arm.step(cmd)
        t += DT
    return mgr, arm, restarts


def check_harvest(mgr: HarvestManager, arm: ReportingArm, fruits: list[TrueFruit]) -> None:
    assert mgr.phase == Phase.DONE
    ripe = [f for f in fruits if f.ripe]
    assert all(f.picked for f in ripe), [f.id for f in ripe if not f.picked]
    ok = [fid for _, fid, code, _ in mgr.attempts_log if code == "OK"]
    assert len(ok) == len(set(ok)) == len(ripe)  # none picked twice
    sent_after_ok = [fid for i, (fid, _) in enumerate(arm.sent) if fid in {f for f, _ in arm.sent[:i]} and
                     mgr.fruit_map[fid].status == TrackStatus.PICKED and mgr.fruit_map[fid].attempts == 1]
    assert sent_after_ok == []  # a picked fruit is never sent again


@pytest.mark.parametrize("phase", ["pick", "drive", "survey"])
def test_a_planner_restarted_in_each_phase_finishes_the_aisle_without_double_picks_or_skips(phase: str) -> None:
    fruits = make_fruits(4, 14, (0.1, 3.2), (-0.40, 0.40), ripe_fraction=0.8)
    done: list[str] = []

    def when(mgr: HarvestManager, t: float) -> bool:  # twice in that phase, at least 20 s apart
        if mgr.phase.value == phase and (not done or t - float(done[-1]) > 20.0) and len(done) < 2 and t > 15.0:
            done.append(str(t))
            return True
        return False

    mgr, arm, restarts = run_with_restarts(fruits, when)
    assert [r[1] for r in restarts] == [phase, phase], restarts
    check_harvest(mgr, arm, fruits)
    assert mgr.stops >= 2 and mgr.tally.stops == mgr.stops


def test_the_outstanding_goal_survives_the_restart_and_its_result_counts() -> None:
    fruits = make_fruits(4, 14, (0.1, 3.2), (-0.40, 0.40), ripe_fraction=0.8)
    state = {"done": False}

    def when(mgr: HarvestManager, t: float) -> bool:
        if not state["done"] and mgr.picks.pending is not None and mgr.picks.pending.goal_id:
            state["done"] = True
            return True
        return False

    mgr, arm, restarts = run_with_restarts(fruits, when)
    assert "outstanding" in restarts[0][2]
    check_harvest(mgr, arm, fruits)
    assert sorted(c for _, _, c, _ in mgr.attempts_log) == ["OK"] * sum(f.ripe for f in fruits)


def test_a_snapshot_of_another_path_or_version_is_refused() -> None:
    mgr = new_manager()
    doc = persist.snapshot(mgr)
    other = HarvestManager(cruise_legs(aisles_from_layout([0.0], -1.2, 5.0)), HarvestConfig())
    with pytest.raises(PlanningError, match="cruise path"):
        persist.restore(other, doc, 0.0)
    with pytest.raises(PlanningError, match="version"):
        persist.restore(new_manager(), {**doc, "version": 99}, 0.0)


def test_the_fruit_map_round_trips_exactly() -> None:
    fruits = make_fruits(4, 14, (0.1, 3.2), (-0.40, 0.40), ripe_fraction=0.8)
    mgr, _, _ = run_with_restarts(fruits, lambda m, t: False, t_max=40.0)
    doc = json.loads(json.dumps(persist.snapshot(mgr)))
    fresh = new_manager()
    persist.restore(fresh, doc, 40.0)
    a, b = mgr.fruit_map.snapshot(), fresh.fruit_map.snapshot()
    assert a == b and len(a) > 0
    for ta, tb in zip(mgr.fruit_map.tracks(), fresh.fruit_map.tracks()):
        np.testing.assert_array_equal(ta.position, tb.position)
        assert ta.stage_votes == tb.stage_votes and ta.weight == tb.weight
