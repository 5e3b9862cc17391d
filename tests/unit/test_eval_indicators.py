"""Bac et al. 2014 indicators (picker_eval.analysis.indicators) on a synthetic RunData whose answers are known
by construction, and on the committed sample bag."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from picker_eval.analysis import analyse, read_run
from picker_eval.analysis.indicators import bac_indicators, fruit_outcomes
from picker_eval.analysis.metrics import fruit_timelines
from picker_eval.analysis.reach import ReachModel
from picker_eval.analysis.run_data import FruitTruth, RunData

SAMPLES = Path(__file__).resolve().parents[2] / "bags" / "samples"

# id: (position in map, stage, final state); path along y = 0.
FRUIT = {
    "a": ((1.0, -0.40, 0.80), 2, 4),  # picked
    "b": ((1.5, -0.40, 0.90), 2, 5),  # grasped, detached, dropped
    "c": ((2.0, -0.40, 0.90), 2, 1),  # attempted, lost (never grasped)
    "d": ((2.5, 0.40, 1.00), 2, 1),  # localised, never attempted
    "e": ((3.0, 0.40, 0.90), 2, 1),  # never localised
    "f": ((3.5, 0.40, 2.60), 2, 1),  # above the lift's reach
    "g": ((1.2, -0.40, 0.90), 0, 5),  # unripe, knocked off by a neighbour's pick
}


def _servo(fid: str, t0: float, phases: list[str]) -> list[tuple]:
    return [(t0 + 0.5 * k, fid, ph, "shi_p", (0.0, 0.0), 1.0, float("nan"), float("nan"))
            for k, ph in enumerate(phases)]


def synthetic() -> RunData:
    d = RunData()
    first = {k: FruitTruth(k, np.array(p, dtype=float), st, 1, 0.07) for k, (p, st, _s) in FRUIT.items()}
    d.truth_first = first
    d.truth_last = {k: FruitTruth(k, f.position, f.stage, FRUIT[k][2], 0.07) for k, f in first.items()}
    d.path_xy = [(-1.0, 0.0), (5.0, 0.0)]
    d.odom = [(float(t), 0.1 * t, 0.0, 0.0) for t in range(0, 101)]  # 100 s of run
    d.servo = (_servo("trk_a", 10.0, ["rotation", "servo", "grasp", "detach", "store", "release"])
               + _servo("trk_b", 20.0, ["rotation", "servo", "grasp", "detach", "store"])
               + _servo("trk_c", 30.0, ["rotation", "servo"]))
    d.events = [(11.0, "fruit_grasped", "a", ""), (11.5, "fruit_detached", "a", ""),
                (12.5, "fruit_in_bin", "a", ""),
                (21.0, "fruit_grasped", "b", ""), (21.5, "fruit_detached", "b", ""),
                (22.2, "fruit_dropped", "b", ""), (22.4, "fruit_dropped", "g", "")]
    d.tracks = {"frame": "map", "tracks": [
        {"id": "trk_a", "xyz": [1.0, -0.40, 0.81], "status": "picked", "sources": ["stereo"]},
        {"id": "trk_b", "xyz": [1.5, -0.41, 0.90], "status": "failed", "sources": ["stereo"]},
        {"id": "trk_c", "xyz": [2.07, -0.40, 0.90], "status": "failed", "sources": ["fixed"]},  # 7 cm: fixed gate
        {"id": "trk_d", "xyz": [2.5, 0.40, 1.02], "status": "pending", "sources": ["stereo"]},
        {"id": "trk_x", "xyz": [3.0, 0.40, 1.00], "status": "pending", "sources": ["stereo"]},  # 10 cm off e
    ]}
    return d


@pytest.fixture(scope="module")
def reach() -> ReachModel:
    return ReachModel.load()


def test_outcomes_per_fruit(reach: ReachModel) -> None:
    d = synthetic()
    out = fruit_outcomes(d, fruit_timelines(d), reach)
    assert {k for k, o in out.items() if o.in_reach} == {"a", "b", "c", "d", "e"}
    assert out["f"].in_reach is False and out["f"].reach_reason == "outside the lift range"
    assert {k for k, o in out.items() if o.attempted} == {"a", "b", "c"}
    assert {k for k, o in out.items() if o.localised} == {"a", "b", "c", "d"}
    assert {k for k, o in out.items() if o.detached} == {"a", "b", "g"}
    assert (out["b"].damage, out["g"].damage, out["a"].damage) == ("dropped", "knocked off", "")


def test_indicators_over_both_denominators(reach: ReachModel) -> None:
    d = synthetic()
    tl = fruit_timelines(d)
    ind = bac_indicators(d, fruit_outcomes(d, tl, reach), tl)
    r, a = ind["in_reach"], ind["attempted"]
    assert (r["n"], a["n"]) == (5, 3)
    assert [r[k]["k"] for k in ("localisation", "detachment", "harvest", "damage")] == [4, 2, 1, 1]
    assert [a[k]["k"] for k in ("localisation", "detachment", "harvest", "damage")] == [3, 2, 1, 1]
    assert r["detachment_of_localised"]["k"] == 2 and r["detachment_of_localised"]["n"] == 4
    assert ind["all_ripe"]["harvest"] == {"k": 1, "n": 6, "rate": pytest.approx(1 / 6),
                                          "ci95": pytest.approx([0.0302, 0.5635], abs=1e-3)}
    lo, hi = r["harvest"]["ci95"]
    assert lo < 0.2 < hi and r["harvest"]["rate"] == pytest.approx(0.2)
    assert ind["collateral_damage"] == 1
    assert ind["fruit_per_hour"] == pytest.approx(3600.0 / 100.0)
    assert ind["cycle_time"]["attempts"] == 3 and ind["cycle_time"]["per_harvested_s"] == pytest.approx(100.0)
    assert ind["cycle_time"]["arm_per_attempt_s"] == pytest.approx((2.5 + 2.0 + 0.5) / 3)


def test_analyse_reports_the_headline_keys(reach: ReachModel) -> None:
    h = analyse(synthetic(), reach)["harvest"]
    assert h["fruits_ripe_reachable"] == 5 and h["success_rate"] == pytest.approx(0.2)
    assert h["success_over_attempted"] == pytest.approx(1 / 3) and h["success_over_ripe"] == pytest.approx(1 / 6)
    assert h["localisation_rate"] == pytest.approx(0.8) and h["damage_rate"] == pytest.approx(0.2)
    assert h["out_of_reach_by_reason"] == {"outside the lift range": 1}
    assert len(h["success_ci95"]) == 2


def test_one_track_localises_one_fruit(reach: ReachModel) -> None:
    """Two touching fruit seen as one track: only the nearer one counts as localised."""
    d = synthetic()
    d.truth_first["d2"] = FruitTruth("d2", np.array([2.5, 0.40, 1.06]), 2, 1, 0.07)  # 4 cm above trk_d's fruit
    d.truth_last["d2"] = d.truth_first["d2"]
    out = fruit_outcomes(d, fruit_timelines(d), reach)
    assert out["d"].localised and not out["d2"].localised


def test_a_picked_fruit_is_in_reach_even_where_the_kinematics_say_no(reach: ReachModel) -> None:
    d = synthetic()
    d.truth_last["f"] = FruitTruth("f", d.truth_first["f"].position, 2, 4, 0.07)  # f ended in the bin
    out = fruit_outcomes(d, fruit_timelines(d), reach)
    assert out["f"].in_reach and out["f"].reach_reason == "picked"


def test_sample_bag_without_a_path_judges_reach_from_the_odom_track() -> None:
    """bags/samples/load_small: synthetic load (truth, estimates, events) and a short odom track."""
    data = read_run(SAMPLES / "load_small")
    m = analyse(data)
    assert data.truth_first and not data.path_xy
    outcomes = m["fruit_outcomes"]
    assert set(outcomes) == set(data.truth_first)
    ind = m["indicators"]
    ripe = [o for o in outcomes.values() if o["stage"] == 2]
    assert ind["all_ripe"]["n"] == len(ripe)
    # Every indicator is k of n with n the denominator's size and an interval around the rate.
    for group in ("attempted", "in_reach"):
        g = ind[group]
        for key in ("localisation", "detachment", "harvest", "damage"):
            assert g[key]["n"] == g["n"] and 0 <= g[key]["k"] <= g["n"]
            if g["n"]:
                lo, hi = g[key]["ci95"]
                assert lo <= g[key]["rate"] <= hi
