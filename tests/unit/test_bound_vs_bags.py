"""The kinematic bound against recorded harvests (bags/samples/harvest_timing, cut from a greenhouse
harvest by scripts/make_harvest_sample_bag.sh): no pick's bound exceeds that pick's measured time, the run's
bound does not exceed its span, and the per-phase breakdown adds up to the measured cycle."""

from __future__ import annotations

from pathlib import Path

import pytest
from picker_eval.analysis import analyse, read_run

SAMPLES = Path(__file__).resolve().parents[2] / "bags" / "samples"
BAGS = sorted(p for p in SAMPLES.glob("harvest_timing*") if (p / "metadata.yaml").is_file())


@pytest.fixture(scope="module", params=BAGS, ids=[p.name for p in BAGS])
def metrics(request: pytest.FixtureRequest) -> dict:
    return analyse(read_run(request.param))


def test_there_is_a_recorded_harvest() -> None:
    assert BAGS, f"no harvest_timing sample bag under {SAMPLES}"


def test_no_pick_is_faster_than_its_bound(metrics: dict) -> None:
    b = metrics["bound"]
    assert b["available"] and b["fruit"] == metrics["harvest"]["picked"]
    for p in b["picks"]:
        assert 0.0 < p["bound_s"] <= p["measured_s"], p
        assert p["bound_s"] == pytest.approx(sum(p["bound_phases_s"].values()))


def test_the_run_is_not_faster_than_its_bound(metrics: dict) -> None:
    h, b, timing = metrics["harvest"], metrics["bound"], metrics["timing"]
    assert b["kinematic_bound_s"] * b["fruit"] <= timing["span_s"]
    assert 1.0 < h["cycle_over_bound"] == pytest.approx(h["mean_cycle_s"] / h["kinematic_bound_s"])
    # The aisle was driven: its bound is the closed-form trapezoid of its length at the chassis limits.
    (aisle,) = b["aisles"]
    assert aisle["length_m"] > 1.0 and aisle["drive_bound_s"] == pytest.approx(aisle["length_m"] / 0.6 + 0.6 / 0.8)


def test_breakdown_adds_up_to_the_cycle(metrics: dict) -> None:
    t = metrics["timing"]
    assert t["available"] and t["fruit"] == len(metrics["cycle_times"]["cycles_s"])
    assert sum(t["per_fruit_s"].values()) == pytest.approx(metrics["harvest"]["mean_cycle_s"], abs=0.02)
    assert sum(t["groups_per_fruit_s"].values()) == pytest.approx(sum(t["per_fruit_s"].values()))
    assert t["groups_per_fruit_s"]["servo"] > 0 and t["groups_per_fruit_s"]["drive"] > 0
