"""Shi's stop-point rule, pick orders and lift heights on hand-made fruit sets."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from picker_core.planning.errors import PlanningConfigError, PlanningError
from picker_core.planning.stop_rule import (
    Candidate,
    PickBox,
    choose_lift,
    lift_interval,
    optimised_order,
    order_cost,
    plan_next_stop,
    tour_cost_matrix,
    window_at,
)

BOX = PickBox()  # x [-0.20, 0.20], |y| [0.30, 0.50], z [0.15, 0.45]
R, L = -0.40, 0.40  # right / left row (arm base y)


def c(fid: str, x: float, y: float = R, z: float = 0.5) -> Candidate:
    return Candidate(fid, x, y, z)


def test_shi_rule_on_both_sides() -> None:
    cands = [c("r1", 1.00), c("r2", 1.20), c("r3", 1.45),
             c("l1", 1.10, L), c("l2", 1.38, L), c("l3", 1.50, L)]
    plan = plan_next_stop(cands, BOX)
    assert plan is not None
    assert plan.stop_x == pytest.approx(1.20)  # start + 0.20
    assert plan.window == pytest.approx((1.00, 1.40))  # start .. start + 0.40
    assert (plan.a, plan.b, plan.d, plan.c) == ("r1", "r2", "l1", "l2")
    assert plan.right == ("r1", "r2") and plan.left == ("l1", "l2")
    assert plan.shi_order == ("r1", "r2", "l1", "l2")  # right A..B, then left D..C


def test_start_is_the_nearer_of_a_and_d() -> None:
    cands = [c("r1", 1.30), c("l1", 0.95, L), c("l2", 1.30, L), c("r2", 1.40)]
    plan = plan_next_stop(cands, BOX)
    assert plan is not None
    assert plan.window[0] == pytest.approx(0.95)
    assert plan.stop_x == pytest.approx(1.15)
    assert plan.right == ("r1",)  # r2 at 1.40 > 0.95 + 0.40
    assert plan.left == ("l1", "l2")


def test_empty_right_side() -> None:
    plan = plan_next_stop([c("l1", 0.8, L), c("l2", 1.0, L)], BOX)
    assert plan is not None
    assert plan.a is None and plan.b is None and plan.right == ()
    assert (plan.d, plan.c) == ("l1", "l2")
    assert plan.stop_x == pytest.approx(1.0)


def test_empty_left_side() -> None:
    plan = plan_next_stop([c("r1", 0.9)], BOX)
    assert plan is not None
    assert plan.left == () and plan.c is None and plan.d is None
    assert plan.a == plan.b == "r1"


def test_no_candidates_gives_no_plan() -> None:
    assert plan_next_stop([], BOX) is None


def test_fruit_exactly_on_window_edges() -> None:
    # x_A = 0.7; window end = 0.7 + 0.4 = 1.1 (binary round-off makes 0.7 + 0.4 != 1.1 exactly).
    cands = [c("a", 0.7), c("edge", 1.1), c("just_out", 1.1 + 1e-4), c("edge_left", 1.1, L)]
    plan = plan_next_stop(cands, BOX)
    assert plan is not None
    assert plan.right == ("a", "edge")
    assert plan.left == ("edge_left",)
    # The rear edge is inclusive too: a fruit exactly at the box's x_min when standing at stop_x.
    w = window_at(cands, 0.9, BOX)
    assert w.right == ("a", "edge") and w.window == pytest.approx((0.7, 1.1))


def test_same_x_on_both_sides_and_ties_are_deterministic() -> None:
    cands = [c("r_b", 1.0), c("r_a", 1.0), c("l", 1.0, L)]
    plan = plan_next_stop(cands, BOX)
    assert plan is not None
    assert plan.right == ("r_a", "r_b")  # ties broken by id
    assert plan.left == ("l",)


def test_mirroring_sides_mirrors_the_plan() -> None:
    cands = [c("p", 1.0), c("q", 1.25), c("s", 1.05, L)]
    mirrored = [Candidate(k.id, k.x, -k.y, k.z) for k in cands]
    a, b = plan_next_stop(cands, BOX), plan_next_stop(mirrored, BOX)
    assert a is not None and b is not None
    assert a.right == b.left and a.left == b.right and a.stop_x == b.stop_x


def test_rule_uses_box_geometry() -> None:
    box = PickBox(x_min=-0.1, x_max=0.3)
    plan = plan_next_stop([c("a", 1.0), c("b", 1.39), c("o", 1.41)], box)
    assert plan is not None
    assert plan.stop_x == pytest.approx(1.1) and plan.window == pytest.approx((1.0, 1.4))
    assert plan.right == ("a", "b")


def test_bad_candidates_are_rejected() -> None:
    with pytest.raises(PlanningError, match="twice"):
        plan_next_stop([c("a", 1.0), c("a", 1.2)], BOX)
    with pytest.raises(PlanningError, match="non-finite"):
        plan_next_stop([c("a", float("nan"))], BOX)
    with pytest.raises(PlanningConfigError):
        PickBox(x_min=0.1)


# ------------------------------------------------------------------ lift
# Heights above the arm base at lift 0 (arm base at 0.15 m): fruit z - 0.15.
@pytest.mark.parametrize(
    ("fruit_z", "expected"),
    [
        (0.30, 0.0),  # below the box centre at the lowest lift: lift 0 (fruit 0.15 above the arm base)
        (0.75, 0.30),  # box centre: 0.75 - 0.15 - 0.30
        (1.60, 1.15),
        (1.70, 1.20),  # clipped at the top of the lift, fruit 0.35 above the arm base
    ],
)
def test_choose_lift_centres_the_fruit_in_the_box(fruit_z: float, expected: float) -> None:
    lift = choose_lift(fruit_z - 0.15, BOX, (0.0, 1.2))
    assert lift == pytest.approx(expected)
    above = fruit_z - 0.15 - lift
    assert BOX.z_min - 1e-9 <= above <= BOX.z_max + 1e-9


def test_lift_interval_and_unreachable_heights() -> None:
    assert lift_interval(1.0 - 0.15, BOX, (0.0, 1.2)) == pytest.approx((0.40, 0.70))
    assert lift_interval(1.85 - 0.15, BOX, (0.0, 1.2)) is None  # needs lift 1.25
    assert lift_interval(0.2 - 0.15, BOX, (0.0, 1.2)) is None  # below the box at lift 0


def test_choose_lift_keeps_a_nearby_current_lift() -> None:
    h = 1.0 - 0.15  # centre lift 0.55
    assert choose_lift(h, BOX, (0.0, 1.2), current_lift=0.58) == pytest.approx(0.58)
    assert choose_lift(h, BOX, (0.0, 1.2), current_lift=0.68) == pytest.approx(0.55)  # outside the band


# ------------------------------------------------------------------ pick order
SPEED = np.array([0.5, 1.5, 1.2, 1.5, 2.0])


def _brute_force(configs: list[np.ndarray], start: np.ndarray, via: np.ndarray | None) -> float:
    sc, cm = tour_cost_matrix(configs, start, SPEED, via)
    return min(order_cost(list(p), sc, cm) for p in itertools.permutations(range(len(configs))))


@pytest.mark.parametrize("use_via", [False, True])
def test_optimised_order_is_the_shortest_joint_space_tour(use_via: bool) -> None:
    rng = np.random.default_rng(7)
    via = np.array([np.nan, 3.0, 1.6, -1.8, 0.0]) if use_via else None
    for _ in range(5):
        configs = [rng.uniform([0.0, -2.0, 0.9, -2.2, -1.0], [1.2, 2.0, 2.2, -1.1, 1.0]) for _ in range(6)]
        start = np.array([0.4, 0.0, 2.2, -2.2, 0.0])
        order = optimised_order(configs, start, SPEED, via)
        assert sorted(order) == list(range(6))
        sc, cm = tour_cost_matrix(configs, start, SPEED, via)
        assert order_cost(order, sc, cm) == pytest.approx(_brute_force(configs, start, via))


def test_optimised_order_beats_or_ties_shi_order_across_sides() -> None:
    # Waist +-90 deg for the two sides: the Shi order crosses once; zig-zag input must not cost more.
    configs = [np.array([0.3, s * 1.57, 1.5, -1.9, 0.4]) for s in (-1, 1, -1, 1)]
    start = np.array([0.3, 0.0, 2.2, -2.2, 0.0])
    sc, cm = tour_cost_matrix(configs, start, SPEED)
    shi = [0, 2, 1, 3]  # right side first, then left
    best = optimised_order(configs, start, SPEED)
    assert order_cost(best, sc, cm) <= order_cost(shi, sc, cm) + 1e-12
    assert order_cost(best, sc, cm) < order_cost([0, 1, 2, 3], sc, cm)


def test_large_windows_use_the_capped_heuristic() -> None:
    rng = np.random.default_rng(3)
    configs = [rng.uniform(-1, 1, 5) for _ in range(12)]
    start = np.zeros(5)
    order = optimised_order(configs, start, SPEED)
    assert sorted(order) == list(range(12))
    sc, cm = tour_cost_matrix(configs, start, SPEED)
    assert order_cost(order, sc, cm) <= order_cost(list(range(12)), sc, cm)
    assert optimised_order([], start, SPEED) == []
    with pytest.raises(PlanningConfigError):
        optimised_order(configs, start, np.zeros(5))
