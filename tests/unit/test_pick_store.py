"""Store poses: every bin release slot is reachable on both sides, palm down, over the bin's inner floor
with room for a 7 cm fruit, and consecutive picks use different slots."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from picker_core.kinematics import UnreachableError, forward
from picker_core.servo.pick import (
    PickParams,
    detach_configuration,
    move_time_s,
    plan_for_target,
    store_configuration,
    store_slot_xy,
)
from picker_world.urdf import bin_interior_bounds
from servo_fixtures import GEOM

FRUIT_R = 0.035


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_every_slot_is_reachable_over_the_bin(side: float) -> None:
    params = PickParams()
    lo, hi = (np.array(b) for b in bin_interior_bounds(0.30))
    palms = []
    for slot in range(len(params.bin_slots_xy)):
        q = store_configuration(GEOM, side, params, 0.5, slot)
        assert np.all(q >= GEOM.lower_array) and np.all(q <= GEOM.upper_array)
        t = forward(GEOM, q)
        palm, approach = t[:3, 3], t[:3, 2]
        assert approach == pytest.approx([0.0, 0.0, -1.0], abs=1e-6)  # palm down
        assert palm[:2] == pytest.approx(store_slot_xy(side, params, slot), abs=1e-6)
        assert np.all(palm[:2] >= lo[:2] + FRUIT_R) and np.all(palm[:2] <= hi[:2] - FRUIT_R)
        assert palm[2] > hi[2] + FRUIT_R  # released above the walls
        assert np.sign(palm[1]) == side  # the fruit's side: no waist swing across the front
        palms.append(palm[:2])
    gaps = [np.linalg.norm(a - b) for i, a in enumerate(palms) for b in palms[i + 1:]]
    assert min(gaps) >= 2 * FRUIT_R  # fruit released in different slots do not land on each other


def test_slots_cycle() -> None:
    params = PickParams()
    n = len(params.bin_slots_xy)
    assert store_slot_xy(-1.0, params, 0) == store_slot_xy(-1.0, params, n)
    assert store_slot_xy(-1.0, params, 0) != store_slot_xy(-1.0, params, 1)


def test_low_fruit_near_the_waist_gets_the_short_pre_position() -> None:
    """Fruit 0.41 m high and 0.38 m to the side (a greenhouse case) need the lift at its bottom, and the
    elbow limit (-130 deg) then rules out the 0.13 and 0.10 m pre-positions; 0.08 m is reachable."""
    geom = GEOM
    target = np.array([-0.178, -0.376, 0.41])
    plan = plan_for_target(geom, target, 0.07, PickParams())
    assert plan.solutions[0].standoff == pytest.approx(0.08)
    assert plan.lift == pytest.approx(0.0, abs=0.03)
    with pytest.raises(UnreachableError):
        plan_for_target(geom, target, 0.07, PickParams(pre_standoff_min_m=0.10))
    # Fruit that the usual pre-positions reach keep them.
    assert plan_for_target(geom, np.array([0.0, -0.4, 0.8]), 0.07, PickParams()).solutions[0].standoff == 0.13


@pytest.mark.parametrize("fruit", [(0.05, -0.40, 0.45), (-0.10, 0.42, 0.55), (0.12, -0.38, 1.10)])
def test_the_store_pose_reached_soonest_from_the_detach_pose_is_still_over_the_slot(fruit: tuple) -> None:
    params = PickParams()
    plan = plan_for_target(GEOM, np.array(fruit), 0.07, params)
    q_contact = np.asarray(plan.solutions[-1].q, dtype=float)
    q_detach = detach_configuration(GEOM, q_contact, params)
    side = float(np.sign(fruit[1]))
    nearest_lift = store_configuration(GEOM, side, params, float(q_detach[0]), 0)
    soonest = store_configuration(GEOM, side, params, float(q_detach[0]), 0, q_from=q_detach)
    # The same release point, palm down above the walls, within the joint limits.
    lo, hi = (np.array(b) for b in bin_interior_bounds(0.30))
    t = forward(GEOM, soonest)
    assert t[:3, 2] == pytest.approx([0.0, 0.0, -1.0], abs=1e-6)
    assert t[:3, 3][:2] == pytest.approx(store_slot_xy(side, params, 0), abs=1e-6)
    assert t[2, 3] > hi[2] + FRUIT_R
    assert np.all(soonest >= GEOM.lower_array) and np.all(soonest <= GEOM.upper_array)
    # Never slower than the lift-nearest pose; the flag off gives that pose back.
    assert move_time_s(GEOM, q_detach, soonest) <= move_time_s(GEOM, q_detach, nearest_lift) + 1e-9
    off = replace(params, store_pose_least_time=False)
    np.testing.assert_allclose(store_configuration(GEOM, side, off, float(q_detach[0]), 0, q_from=q_detach),
                               nearest_lift)


def test_the_least_time_store_pose_saves_time_where_the_lift_nearest_one_bends_the_wrist_far() -> None:
    """A low fruit on the right (a greenhouse case): keeping the lift where it is makes the wrist turn ~2.3 rad
    to point the palm down; another lift and palm height reaches the slot sooner."""
    params = PickParams()
    q_detach = np.array([0.01, -1.70, 1.73, -2.27, 0.95])
    nearest_lift = store_configuration(GEOM, -1.0, params, float(q_detach[0]), 0)
    soonest = store_configuration(GEOM, -1.0, params, float(q_detach[0]), 0, q_from=q_detach)
    assert move_time_s(GEOM, q_detach, soonest) < move_time_s(GEOM, q_detach, nearest_lift) - 0.05
