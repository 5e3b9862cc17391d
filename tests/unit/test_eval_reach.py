"""True reach (picker_eval.analysis.reach): the robot's own kinematics from stops along the planner's path,
checked against the arm's reach check directly and against the planner's pick band."""

from __future__ import annotations

import numpy as np
import pytest
from picker_eval.analysis.reach import ReachModel, fruit_reach, segments, track_polyline

PATH = [(-1.1, 0.0), (7.1, 0.0)]  # the greenhouse aisle's centre line (scenario_map of a 6 m aisle)


@pytest.fixture(scope="module")
def model() -> ReachModel:
    return ReachModel.load()


def test_a_fruit_beside_the_aisle_is_in_reach_from_a_stop_next_to_it(model: ReachModel) -> None:
    r = fruit_reach(model, segments(PATH), np.array([2.0, -0.40, 0.90]))
    assert r.in_reach and r.reason == "" and r.stop_xy is not None
    # The stop tried first puts the fruit level with the arm base (x = 0 in base_link).
    assert r.stop_xy[0] == pytest.approx(2.0, abs=0.03) and r.stop_xy[1] == pytest.approx(0.0)


@pytest.mark.parametrize(("xyz", "why"), [
    ((2.0, -0.40, 2.50), "outside the lift range"),  # above the lift's top
    ((2.0, -0.75, 0.90), "outside the pick box's lateral range"),  # the next row
    ((9.0, 0.40, 0.90), "beyond the ends of the path"),  # 1.9 m past the aisle's end
])
def test_out_of_reach_with_the_reason(model: ReachModel, xyz: tuple[float, float, float], why: str) -> None:
    r = fruit_reach(model, segments(PATH), np.array(xyz))
    assert not r.in_reach and r.reason == why


def test_in_reach_means_the_arm_reach_check_passes_from_the_stop_and_out_means_no_stop_does(
    model: ReachModel,
) -> None:
    """Against the arm's own check, evaluated independently on a dense grid of stops."""
    rng = np.random.default_rng(3)
    segs = segments(PATH)
    seen = {True: 0, False: 0}
    for _ in range(60):
        p = np.array([rng.uniform(0, 6), rng.choice([-1, 1]) * rng.uniform(0.22, 0.60), rng.uniform(0.1, 2.0)])
        r = fruit_reach(model, segs, p)
        seen[r.in_reach] += 1
        if r.in_reach:
            assert r.stop_xy is not None
            base = np.array([p[0] - r.stop_xy[0], p[1] - r.stop_xy[1], p[2]])
            assert model.arm.reach_check(base) is None
            assert model.band_reason(base[1], p[2] - model.arm_base_xyz[2]) == ""
        elif r.reason.startswith("arm:"):
            for s in np.arange(p[0] - 0.5, p[0] + 0.5, 0.01):
                assert model.arm.reach_check(np.array([p[0] - s, p[1], p[2]])) is not None
    assert seen[True] >= 10 and seen[False] >= 10  # both outcomes exercised


def test_a_fruit_past_the_end_of_the_path_is_reached_from_the_end_stop(model: ReachModel) -> None:
    r = fruit_reach(model, segments(PATH), np.array([7.25, 0.40, 0.9]))
    assert r.in_reach and r.stop_xy == pytest.approx((7.1, 0.0))


def test_segments_merge_corner_duplicates_and_the_odom_track_thins() -> None:
    segs = segments([(0, 0), (2, 0), (2, 0), (2, 0.8), (2, 0.8), (0, 0.8)])
    assert [round(s.length, 3) for s in segs] == [2.0, 0.8, 2.0]
    assert segs[2].direction == pytest.approx([-1.0, 0.0])
    odom = [(0.01 * k, 0.001 * k, 0.0, 0.0) for k in range(1001)]  # 1 m at 1 mm steps
    pts = np.array(track_polyline(odom))
    assert tuple(pts[0]) == (0.0, 0.0) and tuple(pts[-1]) == pytest.approx((1.0, 0.0))
    assert np.all(np.diff(pts[:-1, 0]) >= 0.05 - 1e-9) and len(pts) in (20, 21)
