"""Fruit bookkeeping across surveys (duplicates, fusion, ripeness votes, attempts)."""

from __future__ import annotations

import numpy as np
import pytest
from picker_core.planning.errors import PlanningConfigError, PlanningError
from picker_core.planning.fruit_map import (
    RIPE,
    TURNING,
    UNRIPE,
    FruitMap,
    FusionConfig,
    Observation,
    TrackStatus,
)


def ob(x: float, y: float = -0.4, z: float = 0.8, *, stage: int = RIPE, conf: float = 0.9,
       source: str = "stereo", rng: float = 1.0) -> Observation:
    return Observation((x, y, z), stage, 0.9 if stage == RIPE else 0.1, conf, 0.07, source, rng)


def test_same_fruit_seen_from_several_stops_is_one_track() -> None:
    m = FruitMap()
    noise = np.random.default_rng(0)
    truth = np.array([2.0, -0.42, 0.9])
    for k, rng in enumerate([1.8, 1.4, 1.0]):  # approaching: three surveys
        p = truth + noise.normal(0.0, [0.01 * rng**2, 0.003, 0.003])
        rep = m.ingest(float(k), [Observation(tuple(p), RIPE, 0.9, 0.9, 0.07, "stereo", rng)])
        assert len(rep.created) == (1 if k == 0 else 0)
    assert len(m) == 1
    tr = m.tracks()[0]
    assert tr.n_obs == 3 and tr.id == "fruit_0001"
    assert np.linalg.norm(tr.position - truth) < 0.02


def test_fusion_weights_close_views_more() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(2.04, rng=2.0)])  # far view, 4 cm off along the depth axis
    m.ingest(1.0, [ob(2.00, rng=1.0)])  # close view
    (tr,) = m.tracks()
    # Weights 1/(0.01*r^2)^2: the 1 m view counts 16x the 2 m one.
    assert tr.position[0] == pytest.approx((2.04 / 16 + 2.00) / (1 / 16 + 1), abs=1e-9)


def test_neighbouring_fruit_stay_separate() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(2.0), ob(2.0, z=0.87)])  # a truss: 7 cm apart vertically
    m.ingest(1.0, [ob(2.005, z=0.872), ob(2.003, z=0.801)])
    assert len(m) == 2
    assert sorted(tr.n_obs for tr in m.tracks()) == [2, 2]


def test_one_frame_never_associates_two_detections_with_one_track() -> None:
    m = FruitMap()
    rep = m.ingest(0.0, [ob(2.0), ob(2.07)])  # a truss along the row: 7 cm apart, inside a far view's gate
    assert len(rep.created) == 2 and len(m) == 2
    rep = m.ingest(1.0, [ob(2.001), ob(2.069)])
    assert len(rep.updated) == 2 and len(m) == 2


def test_two_detections_closer_than_a_fruit_are_one_fruit() -> None:
    # A leaf across a fruit split its blob in two: centres 2 cm apart cannot be two fruit (6-8 cm wide).
    m = FruitMap()
    m.ingest(0.0, [ob(2.0), ob(2.02)])
    assert m.counts()["tracks"] == 1 and m.counts()[TrackStatus.MERGED.value] == 1
    (keep,) = [tr for tr in m.tracks() if tr.status == TrackStatus.PENDING]
    assert keep.n_obs == 2 and keep.position[0] == pytest.approx(2.01)


def test_duplicate_tracks_are_merged_and_a_picked_one_absorbs_its_twin() -> None:
    m = FruitMap()
    far = m._create(ob(2.03, rng=2.8), 0.0)  # tracks of one fruit that ended up 3 cm apart
    near = m._create(ob(2.0, rng=1.0), 1.0)
    m._merge_duplicates()
    assert m[far].status == TrackStatus.MERGED and m[far].merged_into == near  # the heavier one keeps it
    assert m[near].n_obs == 2 and m[near].position[0] < 2.001
    m.record_attempt(near, True, "OK")
    twin = m._create(ob(2.01), 3.0)  # a late duplicate of the picked fruit
    m._merge_duplicates()
    assert m[twin].status == TrackStatus.MERGED and m[twin].merged_into == near
    assert not m.pickable(m[twin])
    with pytest.raises(PlanningError, match="not pending"):  # its keeper is picked already
        m.record_attempt(twin, False, "LOST_TARGET")
    apart = FruitMap()
    apart._create(ob(2.0), 0.0)
    apart._create(ob(2.065), 0.0)  # 6.5 cm: two fruit
    apart._merge_duplicates()
    assert apart.counts()["tracks"] == 2


def test_the_far_rule_measures_distance_ahead_not_height() -> None:
    m = FruitMap(FusionConfig(far_min_observations=2))
    # A high fruit 1.4 m above the arm base, 1.74 m ahead: 2.25 m in 3-D but not far (the rule counts x).
    high = m.ingest(0.0, [Observation((1.74, 0.37, 1.58), RIPE, 0.9, 0.9, 0.07, "stereo", 2.25, 1.74)]).created[0]
    assert m.pickable(m[high])
    far = m.ingest(0.0, [Observation((2.8, 0.37, 0.3), RIPE, 0.9, 0.9, 0.07, "stereo", 2.8, 2.8)]).created[0]
    assert not m.pickable(m[far])


def test_a_fruit_seen_only_from_far_gets_one_attempt_or_needs_two_views() -> None:
    m = FruitMap()  # default: one far view is enough, but only one attempt while it is seen only from far
    once = m.ingest(0.0, [ob(2.0, rng=2.8)]).created[0]
    assert m.pickable(m[once])
    assert m.record_attempt(once, False, "LOST_TARGET: nothing there") == TrackStatus.FAILED
    twice = m.ingest(0.0, [ob(3.0, rng=2.8)]).created[0]
    m.ingest(1.0, [ob(3.0, rng=1.2)])  # seen from near as well: the usual two attempts
    assert m.record_attempt(twice, False, "LOST_TARGET: x") == TrackStatus.PENDING and m.pickable(m[twice])
    m = FruitMap(FusionConfig(far_min_observations=2))
    far = m.ingest(0.0, [ob(2.0, rng=2.8)]).created[0]
    near = m.ingest(0.0, [ob(3.0, rng=1.5)]).created[0]
    assert not m.pickable(m[far]) and m.pickable(m[near])  # one view from 2.8 m: maybe a phantom
    m.ingest(1.0, [ob(2.01, rng=2.7)])
    assert m.pickable(m[far])
    fixed = m.ingest(2.0, [ob(4.0, rng=2.4, source="fixed")]).created[0]
    assert not m.pickable(m[fixed])  # the rule holds for every source
    m = FruitMap()  # the fixed camera too: one far view (one per survey) is enough, for one attempt
    fixed = m.ingest(2.0, [ob(4.0, rng=2.4, source="fixed")]).created[0]
    assert m.pickable(m[fixed])
    assert m.record_attempt(fixed, False, "LOST_TARGET: nothing there") == TrackStatus.FAILED


def test_fixed_camera_tracks_are_not_merged() -> None:
    m = FruitMap()
    a = m._create(ob(2.0, source="fixed"), 0.0)
    b = m._create(ob(2.03, source="fixed"), 0.0)  # size-prior depth: 3 cm is within its error
    m._merge_duplicates()
    assert m[a].status == m[b].status == TrackStatus.PENDING


def test_tracks_of_unknown_size_are_never_merged() -> None:
    m = FruitMap()
    a = m._create(Observation((2.0, -0.4, 0.8), RIPE, 0.9, 0.9, float("nan"), "stereo", 1.0), 0.0)
    b = m._create(Observation((2.01, -0.4, 0.8), RIPE, 0.9, 0.9, float("nan"), "stereo", 1.0), 0.0)
    m._merge_duplicates()
    assert m[a].status == m[b].status == TrackStatus.PENDING


def test_outside_the_gate_is_a_new_fruit() -> None:
    m = FruitMap(FusionConfig(gate_m=(0.05, 0.035, 0.035)))
    m.ingest(0.0, [ob(2.0)])
    m.ingest(1.0, [ob(2.06)])
    assert len(m) == 2


def test_the_depth_gate_widens_for_far_views_only() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(2.0, rng=2.8)])  # seen first from 2.8 m: the x gate is 0.01 * 2.8^2 = 7.8 cm
    m.ingest(1.0, [ob(2.065, rng=1.0)])  # the close view 6.5 cm further: the same fruit
    assert len(m) == 1
    near = FruitMap()
    near.ingest(0.0, [ob(2.0, rng=1.0)])
    near.ingest(1.0, [ob(2.065, rng=1.0)])  # 6.5 cm apart seen from 1 m: two fruit (gate 5 cm)
    assert len(near) == 2
    lateral = FruitMap()
    lateral.ingest(0.0, [ob(2.0, rng=2.8)])
    lateral.ingest(1.0, [ob(2.0, y=-0.44, rng=2.8)])  # y and z gates do not widen
    assert len(lateral) == 2


def test_stereo_and_fixed_sources_fuse_into_one_track() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(2.0, source="stereo")])
    m.ingest(0.5, [ob(2.02, source="fixed", rng=1.5)])
    (tr,) = m.tracks()
    assert tr.sources == {"stereo", "fixed"}
    assert 2.0 < tr.position[0] < 2.005  # fixed is less certain (sigma 2 cm at 1 m, seen at 1.5 m)
    with pytest.raises(PlanningError, match="unknown fruit source"):
        m.ingest(1.0, [ob(3.0, source="hand")])


def test_unripe_and_turning_are_never_pickable_and_votes_need_a_majority() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(1.0, stage=UNRIPE), ob(2.0, stage=TURNING), ob(3.0, stage=RIPE)])
    by_x = {round(float(t.position[0])): t for t in m.tracks()}
    assert not m.pickable(by_x[1]) and not m.pickable(by_x[2]) and m.pickable(by_x[3])
    m.ingest(1.0, [ob(3.0, stage=UNRIPE, conf=0.9)])  # 50/50: not a strict majority
    assert by_x[3].stage != RIPE and not m.pickable(by_x[3])
    m.ingest(2.0, [ob(3.0, stage=RIPE, conf=0.5)])
    assert by_x[3].stage == RIPE and m.pickable(by_x[3])


def test_low_confidence_and_nan_detections_are_ignored() -> None:
    m = FruitMap(FusionConfig(min_confidence=0.2))
    rep = m.ingest(0.0, [ob(1.0, conf=0.1), ob(float("nan")), ob(2.0)])
    assert rep.ignored == 2 and len(m) == 1


def test_at_most_two_attempts_then_failed() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(1.0)])
    tid = m.tracks()[0].id
    assert m.record_attempt(tid, False, "GRIP_FAILED: slipped") == TrackStatus.PENDING
    assert m.pickable(m[tid])
    assert m.record_attempt(tid, False, "LOST_TARGET: gone") == TrackStatus.FAILED
    assert not m.pickable(m[tid]) and m[tid].attempts == 2
    assert m[tid].last_reason == "LOST_TARGET: gone"
    with pytest.raises(PlanningError, match="not pending"):
        m.record_attempt(tid, True, "OK")


def test_non_retryable_failure_fails_at_once_and_success_picks() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(1.0), ob(2.0)])
    a, b = (t.id for t in m.tracks())
    assert m.record_attempt(a, False, "UNREACHABLE: out of reach", retryable=False) == TrackStatus.FAILED
    assert m.record_attempt(b, True, "OK: picked") == TrackStatus.PICKED
    # A picked fruit seen again is absorbed by its track, never a new pickable fruit.
    m.ingest(1.0, [ob(2.001)])
    assert len(m) == 2 and not m.pickable(m[b])
    counts = m.counts()
    assert counts["picked"] == 1 and counts["failed"] == 1 and counts["tracks"] == 2


def test_skip_and_unknown_ids() -> None:
    m = FruitMap()
    m.ingest(0.0, [ob(1.0)])
    tid = m.tracks()[0].id
    m.skip(tid, "beyond the aisle end")
    assert m[tid].status == TrackStatus.SKIPPED and m[tid].last_reason == "beyond the aisle end"
    with pytest.raises(PlanningError, match="unknown fruit track"):
        m["fruit_9999"]


@pytest.mark.parametrize(
    "kwargs",
    [{"gate_m": (0.05, 0.0, 0.03)}, {"max_attempts": 0}, {"min_observations": 0},
     {"stereo_sigma_1m": -1.0}, {"fixed_sigma_1m": 0.0}, {"min_confidence": 1.5}, {"depth_gate_per_m2": -0.1},
     {"duplicate_fraction": 1.0}, {"far_min_observations": 0}, {"far_max_attempts": 0}],
)
def test_bad_fusion_config(kwargs: dict) -> None:
    with pytest.raises(PlanningConfigError):
        FusionConfig(**kwargs)


def test_blocker_names_the_missing_views_and_the_vote() -> None:
    m = FruitMap(FusionConfig(far_min_observations=2))
    far = m.ingest(0.0, [ob(2.0, rng=2.8)]).created[0]
    assert m.blocker(m[far]) == "1 of 2 views, seen only from 2.80 m ahead"
    green = m.ingest(0.0, [ob(3.0, stage=UNRIPE, rng=1.5)]).created[0]
    assert m.blocker(m[green]).startswith("stage unripe (ripe vote 0.00)")
    near = m.ingest(0.0, [ob(4.0, rng=1.5)]).created[0]
    assert m.blocker(m[near]) == "" and m.pickable(m[near])
    m.record_attempt(near, False, "GRIP_FAILED: slipped", retryable=False)
    assert m.blocker(m[near]) == "failed: GRIP_FAILED: slipped"


# --- observations along a camera ray (fixed camera: size-prior depth) ---------------------------------

CAM = np.array([0.0, -0.18, 0.95])  # fixed camera in map (robot at the origin)


def ray_ob(truth: np.ndarray, depth_error_m: float, cam: np.ndarray = CAM, rng: float = 2.3,
           source: str = "fixed") -> Observation:
    """A detection of `truth` on its exact viewing ray from `cam`, ranged depth_error_m too far."""
    u = (truth - cam) / np.linalg.norm(truth - cam)
    p = truth + depth_error_m * u
    return Observation(tuple(p), RIPE, 0.9, 0.9, 0.075, source, rng, origin=tuple(cam))


def test_a_view_ranged_off_along_its_ray_joins_the_track_of_its_fruit() -> None:
    truth = np.array([2.3, -0.6, 0.8])
    m = FruitMap()
    m.ingest(0.0, [Observation(tuple(truth), RIPE, 0.9, 0.9, 0.075, "stereo", 2.3)])
    rep = m.ingest(1.0, [ray_ob(truth, 0.20)])  # 20 cm too far: the old x gate (5.3 cm at 2.3 m) misses it
    assert rep.updated == ("fruit_0001",) and len(m) == 1
    (tr,) = m.tracks()
    assert tr.sources == {"stereo", "fixed"}
    # Along the ray the fixed view counts little (sigma 0.02 * 2.3^2 m vs the stereo's 0.01 * 2.3^2 m).
    assert np.linalg.norm(tr.position - truth) == pytest.approx(0.20 * 0.25 / 1.25, rel=1e-6)
    # The same view without its origin (isotropic model) starts a duplicate.
    m2 = FruitMap()
    m2.ingest(0.0, [Observation(tuple(truth), RIPE, 0.9, 0.9, 0.075, "stereo", 2.3)])
    o = ray_ob(truth, 0.20)
    m2.ingest(1.0, [Observation(o.position, RIPE, 0.9, 0.9, 0.075, "fixed", 2.3)])
    assert len(m2) == 2


def test_a_stereo_view_joins_a_track_placed_by_a_ray_view_first() -> None:
    truth = np.array([2.3, -0.6, 0.8])
    m = FruitMap()
    m.ingest(0.0, [ray_ob(truth, 0.12)])  # the fixed camera sees it first, from farther, 12 cm too far
    rep = m.ingest(1.0, [Observation(tuple(truth + [0.004, 0.0, 0.0]), RIPE, 0.9, 0.9, 0.075, "stereo", 1.6)])
    assert rep.updated == ("fruit_0001",) and len(m) == 1
    (tr,) = m.tracks()
    assert np.linalg.norm(tr.position - truth) < 0.02  # the stereo view fixes the depth
    # A stereo view of a neighbour beside that ray starts its own track.
    rep = m.ingest(2.0, [Observation(tuple(truth + [0.0, 0.0, 0.08]), RIPE, 0.9, 0.9, 0.075, "stereo", 1.6)])
    assert len(rep.created) == 1


def test_a_neighbour_beside_the_ray_is_not_joined() -> None:
    truth = np.array([2.3, -0.6, 0.8])
    m = FruitMap()
    m.ingest(0.0, [Observation(tuple(truth + [0.0, 0.0, 0.075]), RIPE, 0.9, 0.9, 0.075, "stereo", 2.3)])
    rep = m.ingest(1.0, [ray_ob(truth, 0.0)])  # the fruit below it, exactly ranged
    assert len(rep.created) == 1 and len(m) == 2


def test_two_fixed_views_from_different_places_triangulate() -> None:
    truth = np.array([2.3, -0.6, 0.8])
    far, near = ray_ob(truth, 0.15), ray_ob(truth, -0.06, cam=CAM + [1.0, 0.0, 0.0], rng=1.4)  # 1 m closer
    m = FruitMap()
    m.ingest(0.0, [far])  # 15 cm too far along the ray (a partly hidden outline ranges far)
    m.ingest(1.0, [near])  # 6 cm too near, along another ray
    (tr,) = m.tracks()
    assert tr.n_obs == 2
    # Both rays pass through the fruit: the fused point lies closer to it than the weighted mean of the two
    # points (what an isotropic model gives); with rays 8 deg apart the gain is modest.
    iso = FruitMap(FusionConfig(gate_m=(0.3, 0.1, 0.1)))
    for k, o in enumerate((far, near)):
        iso.ingest(float(k), [Observation(o.position, RIPE, 0.9, 0.9, 0.075, "fixed", o.range_m)])
    (tr_iso,) = iso.tracks()
    err, err_iso = np.linalg.norm(tr.position - truth), np.linalg.norm(tr_iso.position - truth)
    assert err < 0.9 * err_iso, (err, err_iso)


def test_an_observation_on_its_own_origin_is_ignored() -> None:
    m = FruitMap()
    o = Observation((0.0, -0.18, 0.95), RIPE, 0.9, 0.9, 0.075, "fixed", 1.0, origin=(0.0, -0.18, 0.95))
    rep = m.ingest(0.0, [o])
    assert rep.ignored == 1 and len(m) == 0


def test_ray_parameters_are_validated() -> None:
    with pytest.raises(PlanningConfigError, match="bearing_sigma_rad"):
        FusionConfig(bearing_sigma_rad=0.0)
    with pytest.raises(PlanningConfigError, match="ray_gate_sigmas"):
        FusionConfig(ray_gate_sigmas=float("nan"))
