"""`scripts/bench.sh harvest --seeds N`: pooling of several seeded runs (pure, no graph)."""

from __future__ import annotations

import pytest
from picker_eval.bench.common import BenchError
from picker_eval.bench.harvest import main, pooled


def _run(seed: int, reach: int, in_bin: int, cycle: float | None, **kw: object) -> dict[str, object]:
    return {"seed": seed, "fruits_ripe_reachable": reach, "picked_ripe_reachable": in_bin, "picked": in_bin,
            "success_rate": in_bin / reach if reach else None, "mean_cycle_s": cycle, "unripe_picked": 0,
            "failed_by_reason": {}, "completed": True, **kw}


def test_pooled_success_is_fruit_over_fruit_not_the_mean_of_rates() -> None:
    runs = [_run(0, 17, 17, 10.0), _run(1, 20, 18, 11.0, failed_by_reason={"UNREACHABLE": 1}),
            _run(2, 3, 0, None, failed_by_reason={"UNREACHABLE": 2, "LOST_TARGET": 1})]
    p = pooled(runs)
    assert p["success_rate"] == pytest.approx(35 / 40)  # the mean of the rates would be 0.63
    assert p["mean_cycle_s"] == pytest.approx((17 * 10.0 + 18 * 11.0) / 35)
    assert p["failed_by_reason"] == {"UNREACHABLE": 3, "LOST_TARGET": 1}
    assert p["success_rate_per_run"] == {"min": 0.0, "median": pytest.approx(0.9), "max": 1.0}
    assert p["mean_cycle_s_per_run"] == {"min": 10.0, "median": 10.5, "max": 11.0}
    assert p["seeds"] == [0, 1, 2] and p["runs"] == 3 and p["completed"] is True


def test_pooled_bound_weights_each_run_by_its_fruit_and_sums_collateral() -> None:
    runs = [_run(0, 17, 17, 6.0, kinematic_bound_s=4.0, kinematic_bound_fruit=17, collateral_fruit=1,
                 phase_breakdown_s={"servo": 1.0, "drive": 2.0}),
            _run(1, 20, 10, 8.0, kinematic_bound_s=3.0, kinematic_bound_fruit=10, collateral_fruit=0,
                 phase_breakdown_s={"servo": 2.0}),
            _run(2, 3, 0, None)]  # no fruit: no bound, no weight
    p = pooled(runs)
    bound = (17 * 4.0 + 10 * 3.0) / 27
    assert p["kinematic_bound_s"] == pytest.approx(bound)
    assert p["cycle_over_bound"] == pytest.approx(((17 * 6.0 + 10 * 8.0) / 27) / bound)
    assert p["collateral_fruit"] == 1
    assert p["phase_breakdown_s"] == pytest.approx({"servo": (17 * 1.0 + 10 * 2.0) / 27, "drive": 17 * 2.0 / 27})
    assert pooled([_run(0, 3, 0, None)])["cycle_over_bound"] is None


def test_pooled_marks_an_incomplete_run_and_refuses_nothing() -> None:
    p = pooled([_run(0, 17, 17, 10.0), _run(1, 20, 5, 12.0, completed=False)])
    assert p["completed"] is False
    with pytest.raises(BenchError, match="no runs"):
        pooled([])


def test_seeds_out_of_range_is_one_line_and_exit_1(capsys: pytest.CaptureFixture[str], tmp_path) -> None:  # noqa: ANN001
    assert main(["--seeds", "0", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--seeds must be in [1, 100]" in err[0]


def _fruit(n: int, harvested: set[int], stage: int = 2, reach: bool = True) -> dict[str, dict[str, object]]:
    return {f"f{i}": {"stage": stage, "in_reach": reach, "harvested": i in harvested, "attempted": True,
                      "localised": True, "detached": i in harvested, "damaged": False} for i in range(n)}


def _indicator_run(seed: int, fruit: dict[str, dict[str, object]], run_s: float = 600.0,
                   cycle: float = 9.0) -> dict[str, object]:
    """A run summary as picker_eval.pooling.run_summary makes it, counts derived from its fruit."""
    ripe = [o for o in fruit.values() if o["stage"] == 2]
    reach = [o for o in ripe if o["in_reach"] is not False]
    k = sum(bool(o["harvested"]) for o in reach)

    def c(group: list, key: str) -> dict[str, int]:
        return {"k": sum(bool(o[key]) for o in group), "n": len(group)}

    return {"seed": seed, "fruit": fruit, "run_s": run_s, "picked": k, "mean_cycle_s": cycle,
            "success_rate": k / len(reach), "fruit_per_hour": 3600.0 * k / run_s, "completed": True,
            "indicators": {
                "in_reach": {"n": len(reach), "harvest": c(reach, "harvested"), "localisation": c(reach, "localised"),
                             "detachment": c(reach, "detached"), "damage": c(reach, "damaged")},
                "attempted": {"n": len(ripe), "harvest": c(ripe, "harvested")},
                "all_ripe": {"n": len(ripe), "harvest": c(ripe, "harvested")}}}


def test_pooled_rates_carry_wilson_and_seed_bootstrap_intervals() -> None:
    runs = [_indicator_run(10, _fruit(20, set(range(19)))), _indicator_run(11, _fruit(20, set(range(20)))),
            _indicator_run(12, _fruit(20, set(range(10))))]  # one bad seed
    p = pooled(runs)
    assert p["success_rate"] == pytest.approx(49 / 60) and p["fruits_ripe_reachable"] == 60
    lo, hi = p["success_ci95"]
    assert lo < 49 / 60 < hi and lo == pytest.approx(0.7004, abs=1e-3)  # Wilson of 49/60
    slo, shi = p["success_ci95_seeds"]
    assert slo < lo  # the bad seed widens the run-level interval beyond the fruit-level one
    assert p["localisation_rate"] == 1.0 and p["damage_rate"] == 0.0
    assert p["fruit_per_hour"] == pytest.approx(3600.0 * 49 / 1800.0)
    assert p["fruit_per_hour_per_run"]["min"] == pytest.approx(60.0)


def test_compare_pairs_fruit_by_id_on_common_seeds() -> None:
    from picker_eval.pooling import compare

    a = [_indicator_run(s, _fruit(20, set(range(15)))) for s in (0, 1, 2)]
    b = [_indicator_run(s, _fruit(20, set(range(19))), cycle=8.0) for s in (0, 1, 2, 3)]
    c = compare(a, b)
    d = c["success_rate"]
    assert c["seeds"] == [0, 1, 2] and d["fruit_pairs"] == 60
    assert d["difference"] == pytest.approx(12 / 60) and d["only_second"] == 12 and d["only_first"] == 0
    lo, hi = d["ci95"]
    assert 0.0 < lo < 0.2 < hi  # B is better, and the interval says so
    assert d["independent_ci95"][0] < lo  # pairing narrows the interval
    assert c["mean_cycle_s"]["value"] == pytest.approx(-1.0)
    # Fruit outside reach in both runs, and fruit in one run only, are not pairs.
    b[0]["fruit"]["extra"] = {"stage": 2, "in_reach": True, "harvested": True}
    a[1]["fruit"]["f0"]["in_reach"] = b[1]["fruit"]["f0"]["in_reach"] = False
    c2 = compare(a, b)["success_rate"]
    assert c2["fruit_pairs"] == 59 and c2["fruit_in_one_run_only"] == 1


def test_compare_without_common_seeds_is_an_error() -> None:
    from picker_eval.pooling import PoolingError, compare

    with pytest.raises(PoolingError, match="no seed in common"):
        compare([_indicator_run(0, _fruit(3, {0}))], [_indicator_run(1, _fruit(3, {0}))])


def test_compare_spec_and_arm_arguments() -> None:
    import argparse

    from picker_eval.bench.harvest import _arm_args, parse_compare

    assert parse_compare("controller=shi_p,mehta_tsmc") == ("controller", ["shi_p", "mehta_tsmc"])
    assert parse_compare("chassis_planner:pick_order=shi,optimised")[1] == ["shi", "optimised"]
    for bad in ("controller=shi_p", "controller=foo,shi_p", "color=a,b", "global=stereo,mono"):
        with pytest.raises(BenchError):
            parse_compare(bad)
    args = argparse.Namespace(controller=None, global_source=None, realism="lab", param=["gripper:x=1"])
    arm = _arm_args(args, "realism", "field")
    assert arm.realism == "field" and args.realism == "lab"
    arm = _arm_args(args, "chassis_planner:pick_order", "optimised")
    assert arm.param == ["gripper:x=1", "chassis_planner:pick_order=optimised"] and args.param == ["gripper:x=1"]


def test_rescore_refuses_a_file_without_runs_and_a_missing_bag(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    import json

    from picker_eval.bench.harvest import rescore

    monkeypatch.setenv("PICKER_ROOT", str(tmp_path))
    with pytest.raises(BenchError, match="no runs to re-score"):
        rescore({"scenario": "greenhouse_tomato"})
    with pytest.raises(BenchError, match="no bag"):
        rescore({"per_seed": [{"run": "gone", "seed": 1}]})
    f = tmp_path / "results" / "harvest_lab" / "harvest.json"
    f.parent.mkdir(parents=True)
    f.write_text(json.dumps({"per_seed": [{"run": "gone", "seed": 1}]}))
    assert main(["--rescore", str(f)]) == 1  # one line, exit 1, the file left as it was
    assert json.loads(f.read_text()) == {"per_seed": [{"run": "gone", "seed": 1}]}
