"""Cruise path (aisles, turn-around legs) and the chassis drive controller (limits, accuracy)."""

from __future__ import annotations

import math

import pytest
from picker_core.planning.chassis import DriveConfig, DriveController
from picker_core.planning.cruise import (
    Polyline,
    Pose2D,
    aisles_from_layout,
    cruise_legs,
    path_poses,
    wrap_angle,
)
from picker_core.planning.errors import PlanningConfigError, PlanningError


# ------------------------------------------------------------------ cruise path
def test_polyline_projection_and_arc_length() -> None:
    line = Polyline([[0.0, 0.0], [2.0, 0.0], [2.0, 1.0]])
    assert line.length == pytest.approx(3.0)
    p = line.project(1.0, 0.3)
    assert (p.s, p.lateral, p.heading) == pytest.approx((1.0, 0.3, 0.0))
    p = line.project(1.7, 0.5)  # nearer the second segment (heading +90 deg): left of it is -x
    assert p.s == pytest.approx(2.5) and p.lateral == pytest.approx(0.3)
    assert line.project(-0.5, -0.1).s == pytest.approx(-0.5)  # extrapolated before the start
    assert line.point_at(2.5) == pytest.approx((2.0, 0.5))
    assert line.reversed().project(1.0, 0.3).lateral == pytest.approx(-0.3)


def test_bad_polylines() -> None:
    with pytest.raises(PlanningError, match=">= 2"):
        Polyline([[0.0, 0.0]])
    with pytest.raises(PlanningError, match="zero length"):
        Polyline([[0.0, 0.0], [0.0, 0.0]])
    with pytest.raises(PlanningError, match="empty"):
        aisles_from_layout([], -1.0, 5.0)
    with pytest.raises(PlanningError, match="x_start < x_end"):
        aisles_from_layout([0.0], 5.0, 1.0)


def test_serpentine_cruise_with_turn_arounds() -> None:
    aisles = aisles_from_layout([0.0, 0.8, 1.6], -1.0, 7.0)
    legs = cruise_legs(aisles, serpentine=True)
    assert [leg.aisle for leg in legs] == [0, None, 1, None, 2]
    assert legs[0].line.start == (-1.0, 0.0) and legs[0].line.end == (7.0, 0.0)
    assert legs[1].line.start == (7.0, 0.0) and legs[1].line.end == (7.0, 0.8)  # turn-around at x = 7
    assert legs[2].line.start == (7.0, 0.8) and legs[2].line.end == (-1.0, 0.8)  # driven along -x
    assert legs[3].line.end == (-1.0, 1.6)
    poses = path_poses(legs)
    assert poses[0] == Pose2D(-1.0, 0.0, 0.0)
    assert poses[-1].x == pytest.approx(7.0) and poses[-1].yaw == pytest.approx(0.0)
    one_way = cruise_legs(aisles, serpentine=False)
    assert one_way[2].line.start == (-1.0, 0.8)
    assert one_way[1].line.start == (7.0, 0.0) and one_way[1].line.end == (-1.0, 0.8)


def test_sides_in_map_on_the_way_back() -> None:
    legs = cruise_legs(aisles_from_layout([0.0, 0.8], -1.0, 7.0))
    # The shared row at map y = 0.4 is on the left of aisle 0 (driven +x) and of aisle 1 (driven -x);
    # the outer row of aisle 1 (y = 1.2) is on its right.
    assert legs[0].line.project(3.0, 0.4).lateral == pytest.approx(0.4)
    assert legs[2].line.project(3.0, 0.4).lateral == pytest.approx(0.4)
    assert legs[2].line.project(3.0, 1.2).lateral == pytest.approx(-0.4)


# ------------------------------------------------------------------ drive controller
class Unicycle:
    """Kinematic chassis following commands with one control period of latency."""

    def __init__(self, pose: Pose2D) -> None:
        self.x, self.y, self.yaw = pose.x, pose.y, pose.yaw
        self.cmd = (0.0, 0.0)

    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, self.yaw)

    def step(self, dt: float, new_cmd: tuple[float, float]) -> None:
        v, w = self.cmd
        self.x += v * math.cos(self.yaw) * dt
        self.y += v * math.sin(self.yaw) * dt
        self.yaw = wrap_angle(self.yaw + w * dt)
        self.cmd = new_cmd


def run_drive(ctrl: DriveController, robot: Unicycle, line: Polyline, s_target: float,
              dt: float = 0.05, t_max: float = 60.0) -> tuple[list[tuple[float, float]], float]:
    ctrl.set_goal(line, s_target)
    cmds: list[tuple[float, float]] = []
    t = 0.0
    while t < t_max:
        out = ctrl.step(t, robot.pose())
        cmds.append((out.v, out.w))
        if out.arrived:
            return cmds, t
        robot.step(dt, (out.v, out.w))
        t += dt
    raise AssertionError(f"did not arrive within {t_max} s")


@pytest.mark.parametrize("distance", [0.05, 0.43, 1.2, 3.0])
def test_drive_to_stop_within_one_centimetre_respecting_limits(distance: float) -> None:
    cfg = DriveConfig()
    ctrl = DriveController(cfg)
    robot = Unicycle(Pose2D(0.0, 0.0, 0.0))
    line = Polyline([[0.0, 0.0], [10.0, 0.0]])
    dt = 0.05
    cmds, t = run_drive(ctrl, robot, line, distance, dt)
    assert abs(robot.x - distance) <= 0.01
    v = [c[0] for c in cmds]
    assert max(abs(x) for x in v) <= cfg.max_speed + 1e-9
    acc = [abs(b - a) / dt for a, b in zip(v, v[1:])]
    assert max(acc) <= cfg.max_accel + 1e-9
    # Not absurdly slow: trapezoid time + a small creep allowance.
    ideal = distance / cfg.max_speed + cfg.max_speed / cfg.max_accel
    assert t <= ideal + 2.5


def test_rotates_in_place_first_then_follows_and_corrects_lateral_offset() -> None:
    cfg = DriveConfig()
    ctrl = DriveController(cfg)
    robot = Unicycle(Pose2D(0.0, 0.05, math.pi / 2))  # 90 deg off and 5 cm to the left
    line = Polyline([[0.0, 0.0], [5.0, 0.0]])
    cmds, _ = run_drive(ctrl, robot, line, 2.0)
    first_moving = next(i for i, c in enumerate(cmds) if abs(c[0]) > 1e-6)
    assert all(abs(c[1]) > 0 for c in cmds[1:first_moving])  # turned before translating
    assert max(abs(c[1]) for c in cmds) <= cfg.max_yaw_rate + 1e-9
    assert abs(robot.x - 2.0) <= 0.01
    assert abs(robot.y) < 0.01 and abs(robot.yaw) < 0.05


@pytest.mark.parametrize("limits", [(0.5, 0.5), (0.6, 0.8)])  # defaults; chassis_planner.yaml (robot.yaml's)
@pytest.mark.parametrize("odom_period_s", [0.02, 0.1, 0.25])
@pytest.mark.parametrize("distance", [0.05, 0.3, 0.75, 2.0])
def test_stops_without_overshoot_with_stale_odom(distance: float, odom_period_s: float,
                                                 limits: tuple[float, float]) -> None:
    """The graph's situation: odom arrives every 20 ms (100 ms on a loaded machine) and the controller
    runs at 20 Hz on whatever pose came last; the prediction from the odom age stops the robot without
    driving past the stop (past it = reversing = time lost; without the prediction, 0.25 s odom: 2-3 mm)."""
    cfg = DriveConfig(max_speed=limits[0], max_accel=limits[1])
    ctrl = DriveController(cfg)
    robot = Unicycle(Pose2D(0.0, 0.0, 0.0))
    ctrl.set_goal(Polyline([[0.0, 0.0], [10.0, 0.0]]), distance)
    sim_dt, ctrl_dt = 0.005, 0.05
    last_odom, t_odom = robot.pose(), 0.0
    next_ctrl, cmd = 0.0, (0.0, 0.0)
    max_x, t, arrived, cmds = 0.0, 0.0, False, []
    while t < 20.0 and not arrived:
        if t >= t_odom + odom_period_s - 1e-9:
            last_odom, t_odom = robot.pose(), t
        if t >= next_ctrl - 1e-9:
            out = ctrl.step(t, last_odom, t - t_odom)
            cmd, arrived, next_ctrl = (out.v, out.w), out.arrived, next_ctrl + ctrl_dt
            cmds.append(out.v)
        robot.step(sim_dt, cmd)  # applies the previous command for this step: one step of latency
        max_x = max(max_x, robot.x)
        t += sim_dt
    assert arrived, f"not arrived after {t:.1f} s"
    assert abs(robot.x - distance) <= 0.01
    assert max_x <= distance + 0.001, f"overshoot {1000 * (max_x - distance):.1f} mm"
    assert min(cmds) >= 0.0, "reversed"
    acc = [abs(b - a) / ctrl_dt for a, b in zip(cmds, cmds[1:])]
    assert max(acc) <= cfg.max_accel + 1e-9
    assert t <= distance / cfg.max_speed + cfg.max_speed / cfg.max_accel + 2.0


def test_braking_follows_the_profile_without_hitting_the_acceleration_limit() -> None:
    """With an ideal robot and a fine control step, braking from cruise speed never needs more than
    brake_fraction * max_accel: the limiter (max_accel) never binds, so the robot is always on the profile."""
    cfg = DriveConfig()
    ctrl = DriveController(cfg)
    robot = Unicycle(Pose2D(0.0, 0.0, 0.0))
    dt = 0.002
    cmds, _ = run_drive(ctrl, robot, Polyline([[0.0, 0.0], [10.0, 0.0]]), 2.0, dt)
    v = [c[0] for c in cmds]
    peak = v.index(max(v))
    braking = [x for x in v[peak:] if x > cfg.min_speed]  # not the last step from the creep floor to 0
    decel = [(a - b) / dt for a, b in zip(braking, braking[1:])]
    assert max(v) == pytest.approx(cfg.max_speed)
    assert max(decel) <= cfg.brake_fraction * cfg.max_accel * 1.02
    assert abs(robot.x - 2.0) <= 0.005


def test_overshoot_is_corrected_by_reversing_slowly() -> None:
    ctrl = DriveController()
    robot = Unicycle(Pose2D(1.03, 0.0, 0.0))
    cmds, _ = run_drive(ctrl, robot, Polyline([[0.0, 0.0], [5.0, 0.0]]), 1.0)
    assert min(c[0] for c in cmds) < 0.0
    assert abs(robot.x - 1.0) <= 0.01


def test_halt_ramps_down_and_bad_config() -> None:
    ctrl = DriveController()
    ctrl.set_goal(Polyline([[0.0, 0.0], [5.0, 0.0]]), 4.0)
    for k in range(40):
        ctrl.step(k * 0.05, Pose2D(0.0, 0.0, 0.0))
    ctrl.halt(2.0)
    out = ctrl.step(2.05, Pose2D(0.0, 0.0, 0.0))
    assert out.v == 0.0 and out.arrived
    with pytest.raises(PlanningConfigError):
        DriveConfig(min_speed=1.0)
    with pytest.raises(PlanningConfigError):
        DriveConfig(max_accel=0.0)
