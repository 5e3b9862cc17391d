"""The planner's liveness toward the arm: goals lost with the arm end as ARM_LOST (no attempt) and are tried
again once the arm is back; a fruit held when its goal was lost counts as picked when the arm's start-up
recovery stored it; the server refusing a goal is no attempt; nothing moves while the arm is lost.

Closed loop with the kinematic stand-in of test_planning_harvest, whose arm here reports like arm_servo: every
control step a phase and the fruit of the goal it runs, and faults at one goal (a new arm process, a stall).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.planning.cruise import Pose2D, aisles_from_layout, cruise_legs
from picker_core.planning.fruit_map import TrackStatus
from picker_core.planning.harvest import HarvestConfig, HarvestManager, Phase
from test_planning_harvest import DT, StandIn, TrueFruit

PHASES = ((1.0, "pre_position"), (2.0, "servo"), (3.0, "detach"), (4.0, "store"))  # s after the goal


class ReportingArm(StandIn):
    """Picks take 4 s (phases above, then the result); `fault` hits the goal number `at` (1-based):
    "restart_store" / "restart_servo": the process dies 3.5 s / 1.5 s into the goal, is silent `down_s`, then a
    new one reports (a held fruit is stored by its recovery: recover_store, then idle);
    "stall": silent for `down_s` 1.5 s into the goal, then the result as usual (late);
    "refuse": the server refuses `refusals` goals first; "cancel": the server ends the goal CANCELED."""

    def __init__(self, fruits: list[TrueFruit], start: Pose2D, fault: str = "", at: int = 1, down_s: float = 3.0,
                 refusals: int = 0) -> None:
        super().__init__(fruits, start, seed=3)
        self.fault, self.at, self.down_s, self.refusals = fault, at, down_s, refusals
        self.goals = 0
        self.t_goal = -math.inf
        self.goal: tuple[str, str] | None = None  # (fruit id, goal id) running
        self.t_crash = math.inf
        self.held = False
        self.stored_by_recovery = 0
        self.t = 0.0

    def send(self, t: float, req, goal_id: str) -> str:  # noqa: ANN001 - returns the server's answer
        if self.refusals > 0:
            self.refusals -= 1
            return "REFUSED"
        self.goals += 1
        self.arm(t, req)
        self.t_goal, self.goal = t, (req.fruit_id, goal_id)
        if self.goals == self.at and self.fault in ("restart_store", "restart_servo", "stall"):
            self.t_crash = t + (3.5 if self.fault == "restart_store" else 1.5)
        if self.goals == self.at and self.fault == "cancel":
            assert self.pending is not None
            self.pending = (t + 1.0, req.fruit_id, "CANCELED", "goal ended by the server")
        return "ACCEPTED"

    def report(self, t: float) -> tuple[str, str] | None:
        """arm/servo_state now (None: silent); applies a crash when it comes."""
        if t >= self.t_crash:
            if self.fault.startswith("restart") and self.pending is not None:
                self.held = self._grasped is not None and self.fault == "restart_store"
                self.pending, self.goal = None, None  # the result never comes
            if t < self.t_crash + self.down_s:
                return None
            if self.fault == "stall":
                self.t_crash = math.inf
            elif self.held and t < self.t_crash + self.down_s + 2.0:
                return "recover_store", ""
            elif self.held:
                self.held = False
                assert self._grasped is not None
                self._grasped.picked = True  # in the bin
                self._grasped = None
                self.stored_by_recovery += 1
                self.t_crash = math.inf
            else:
                self.t_crash = math.inf
        if self.pending is None or self.goal is None:
            return "idle", ""
        phase = next((p for t_end, p in PHASES if t - self.t_goal < t_end), "release")
        return phase, self.goal[0]


def harvest(arm: ReportingArm, mgr: HarvestManager, t_max: float = 600.0) -> list[tuple[float, str]]:
    """The closed loop; returns (t, what) for every chassis or lift move while the arm was lost or silent."""
    t = 0.0
    moves: list[tuple[float, str]] = []
    mgr.on_odom(t, arm.pose())
    assert mgr.start(t)[0]
    next_frame = 0.0
    n_goal = 0
    while t < t_max and mgr.phase != Phase.DONE:
        arm.t = t
        rep = arm.report(t)
        if rep is not None:
            mgr.on_arm_phase(t, *rep)
        mgr.on_odom(t, arm.pose())
        mgr.on_lift(t, arm.lift)
        if t >= next_frame:
            next_frame = t + 0.2
            mgr.on_fruits(t, "stereo", t, False, *arm.detections())
        if arm.pending is not None and t >= arm.pending[0] and arm.report(t) is not None:
            assert arm.goal is not None
            goal_id = arm.goal[1]
            fid, code, msg = arm.result()
            mgr.on_pick_result(t, fid, code, msg, goal_id)
        cmd = mgr.step(t)
        lost = mgr.picks.wait_arm_since is not None or rep is None
        if lost and (abs(cmd.v) > 1e-9 or abs(cmd.w) > 1e-9):
            moves.append((t, "chassis"))
        if lost and cmd.lift_target is not None and abs(cmd.lift_target - arm.lift_target) > 1e-6:
            moves.append((t, "lift"))
        if cmd.pick is not None:
            n_goal += 1
            goal_id = f"goal{n_goal}"
            mgr.goal_sent(cmd.pick.fruit_id, goal_id)
            assert arm.pending is None, "two goals at once"
            answer = arm.send(t, cmd.pick, goal_id)
            if answer == "ACCEPTED":
                mgr.goal_accepted(t, cmd.pick.fruit_id)
            else:
                mgr.on_pick_result(t, cmd.pick.fruit_id, answer, "busy (test)", goal_id)
        arm.step(cmd)
        t += DT
    return moves


def setup(fault: str, **kw) -> tuple[ReportingArm, HarvestManager, list[TrueFruit]]:  # noqa: ANN003
    fruits = [TrueFruit("t0", np.array([0.8, -0.40, 0.8]), True), TrueFruit("t1", np.array([0.9, -0.42, 1.0]), True),
              TrueFruit("t2", np.array([1.6, 0.40, 0.9]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 2.6))
    mgr = HarvestManager(legs, HarvestConfig(server_retry_s=1.0))
    return ReportingArm(fruits, Pose2D(-1.2, 0.0, 0.0), fault, **kw), mgr, fruits


def codes(mgr: HarvestManager) -> list[str]:
    return [code for _, _, code, _ in mgr.attempts_log]


def test_no_fault_harvests_all_without_losses() -> None:
    arm, mgr, fruits = setup("")
    assert harvest(arm, mgr) == []
    assert mgr.phase == Phase.DONE and all(f.picked for f in fruits) and codes(mgr) == ["OK"] * 3


def test_arm_restarting_mid_servo_loses_the_goal_and_the_fruit_is_picked_once_the_arm_is_back() -> None:
    arm, mgr, fruits = setup("restart_servo", at=2)
    moves = harvest(arm, mgr)
    assert moves == [], moves
    assert mgr.phase == Phase.DONE and all(f.picked for f in fruits)
    assert codes(mgr) == ["OK", "ARM_LOST", "OK", "OK"]
    lost_fid = mgr.attempts_log[1][1]
    assert mgr.fruit_map[lost_fid].attempts == 1  # the loss was no attempt
    assert mgr.status()["liveness"]["arm_losses"] == 1


def test_arm_restarting_with_the_fruit_held_counts_it_stored_by_the_recovery_and_never_resends_it() -> None:
    arm, mgr, fruits = setup("restart_store", at=1)
    moves = harvest(arm, mgr)
    assert moves == [], moves
    assert arm.stored_by_recovery == 1 and all(f.picked for f in fruits) and mgr.phase == Phase.DONE
    first = mgr.attempts_log[0][1]
    assert [fid for fid, _ in arm.sent].count(first) == 1  # not sent again
    assert mgr.fruit_map[first].status == TrackStatus.PICKED
    assert "recovery" in mgr.fruit_map[first].last_reason and codes(mgr) == ["OK", "OK", "OK"]


def test_a_stall_longer_than_the_silence_timeout_loses_the_goal_but_its_late_ok_counts() -> None:
    arm, mgr, fruits = setup("stall", at=1, down_s=20.0)
    harvest(arm, mgr)
    assert mgr.phase == Phase.DONE and all(f.picked for f in fruits)
    first = mgr.attempts_log[0][1]
    assert codes(mgr)[:2] == ["ARM_LOST", "OK"] and mgr.attempts_log[1][1] == first
    assert [fid for fid, _ in arm.sent].count(first) == 1  # the late result came before a retry


def test_a_short_stall_is_ridden_through() -> None:
    arm, mgr, fruits = setup("stall", at=1, down_s=4.0)
    harvest(arm, mgr)
    assert mgr.phase == Phase.DONE and codes(mgr) == ["OK"] * 3


@pytest.mark.parametrize("refusals", [3, 25])
def test_refused_goals_are_no_attempt_and_bounded(refusals: int) -> None:
    arm, mgr, fruits = setup("refuse", refusals=refusals)
    harvest(arm, mgr, 900.0)
    assert mgr.phase == Phase.DONE
    if refusals <= mgr.config.max_refusals:
        assert all(f.picked for f in fruits) and codes(mgr) == ["OK"] * 3
    else:
        assert codes(mgr)[0] == "REJECTED" and mgr.failed_by_reason == {"REJECTED": 1}


def test_a_cancel_nobody_asked_for_is_arm_lost_and_retried() -> None:
    arm, mgr, fruits = setup("cancel", at=1)
    harvest(arm, mgr)
    assert mgr.phase == Phase.DONE and all(f.picked for f in fruits)
    assert codes(mgr) == ["ARM_LOST", "OK", "OK", "OK"]


def test_an_arm_lost_twice_with_one_fruit_fails_it_as_arm_lost() -> None:
    class TwiceLost(ReportingArm):
        def send(self, t: float, req, goal_id: str) -> str:  # noqa: ANN001
            answer = super().send(t, req, goal_id)
            if self.goals <= 2:
                self.t_crash = t + 1.5  # every first two goals: the arm restarts mid-servo
            return answer

    fruits = [TrueFruit("t0", np.array([0.8, -0.40, 0.8]), True)]
    legs = cruise_legs(aisles_from_layout([0.0], -1.2, 2.6))
    mgr = HarvestManager(legs, HarvestConfig(max_arm_losses=2))
    arm = TwiceLost(fruits, Pose2D(-1.2, 0.0, 0.0), "restart_servo")
    harvest(arm, mgr)
    assert mgr.phase == Phase.DONE and codes(mgr) == ["ARM_LOST", "ARM_LOST"]
    assert mgr.failed_by_reason == {"ARM_LOST": 1}
