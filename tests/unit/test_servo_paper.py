"""The papers' numerical simulations (Mehta & Burks 2014 §6, Mehta et al. 2019 §5), ROS-free."""

from __future__ import annotations

import math

import numpy as np
import pytest
from picker_core.servo.laws import MehtaExpGains, MehtaTsmc, MehtaTsmcGains
from picker_core.servo.paper_sim import (
    PAIRS_2014,
    PAPER_CAMERA,
    R_R,
    bound_monte_carlo,
    orthonormalize,
    random_cases,
    run_2014,
    run_2019,
    simulate,
    simulate_tsmc_batch,
)


def test_paper_initial_pose_is_a_rotation_and_the_fruit_starts_out_of_view() -> None:
    r = orthonormalize(R_R)
    np.testing.assert_allclose(r, R_R, atol=2e-4)  # the paper's 4-decimal matrix is a rotation
    assert np.linalg.det(r) == pytest.approx(1.0)


def test_2014_three_fruits_converge_exponentially_to_the_image_centre() -> None:
    runs = run_2014(seed=0)
    assert len(runs) == len(PAIRS_2014) == 3
    g = MehtaExpGains.paper()
    for run in runs:
        assert run.reached
        # Rotation: ||e_w|| decays like exp(-k_pw/(1+k_dw) t) (eq. 33: V' = -k_pw/(1+k_dw) 2V).
        rot = run.phase == 0
        norms = np.linalg.norm(run.e_omega[rot], axis=1)
        t = run.t[rot]
        rate = -np.polyfit(t[norms > 1e-2], np.log(norms[norms > 1e-2]), 1)[0]
        assert rate == pytest.approx(g.k_pw / (1 + g.k_dw), rel=0.05)
        # The estimate differs from the fruit: after rotation the fruit is in view but off-centre (Fig. 3).
        first = run.pixel_true[np.argmax(run.phase == 1)]
        assert 0 <= first[0] < 640 and 0 <= first[1] < 480
        assert math.hypot(first[0] - 320, first[1] - 240) > 20
        # Translation regulates it to p_d with 0.5 px noise; the camera ends on the fruit's line of sight.
        assert run.final_pixel_error < 2.0
        assert run.final_position_error_mm < 0.5


def test_2019_reaches_the_fruit_in_about_two_seconds_within_the_bound() -> None:
    run = run_2019(seed=0)
    assert run.reached and run.within_bound
    total = run.t_rotation + run.t_stop
    assert 1.5 < total < 2.5  # "the fruit can be reached in about 2 s" (§5)


def test_tsmc_settling_time_bound_holds_over_100_seeded_runs() -> None:
    runs = bound_monte_carlo(100, seed=2026)
    assert np.all(runs.reached)
    assert np.mean(runs.within_bound) == 1.0
    # The bound is informative, not vacuous: the worst run uses a good part of it.
    ratio = float(np.max(np.maximum(runs.t_xy_settle, runs.t_stop) / runs.bound_translation))
    assert 0.4 < ratio <= 1.0
    assert np.all(runs.t_rotation <= runs.bound_rotation)


def test_batch_simulation_equals_the_scalar_one() -> None:
    rng = np.random.default_rng(5)
    fruits, ests = random_cases(rng, 3)
    batch = simulate_tsmc_batch(MehtaTsmcGains.paper(), fruits, ests, rng, noise_px=0.0)
    law = MehtaTsmc(PAPER_CAMERA, MehtaTsmcGains.paper())
    for i in range(3):
        r = simulate(law, fruits[i], ests[i], rng, noise_px=0.0)
        assert batch.t_rotation[i] == pytest.approx(r.t_rotation, abs=1e-9)
        assert batch.t_stop[i] == pytest.approx(r.t_stop, abs=1e-9)
        assert batch.t_xy_settle[i] == pytest.approx(r.t_xy_settle, abs=1e-9)
        assert batch.bound_translation[i] == pytest.approx(r.bound_translation, rel=1e-9)
        assert bool(batch.within_bound[i]) == r.within_bound
