"""Campaign tables: pooled cell figures with their intervals, fruit-level paired differences, the plot."""

from __future__ import annotations

from pathlib import Path

import pytest
from picker_core.stats import bootstrap_mean, paired_difference, wilson
from picker_eval.campaign import tables
from picker_eval.campaign.plot import plot
from picker_eval.campaign.spec import build


def _spec(**kw: object):  # noqa: ANN202
    doc: dict[str, object] = {"name": "t", "base": {"scenario": "lab_box"}, "seed": 1, "seeds": 3,
                              "matrix": {"controller": ["shi_p", "mehta_tsmc"]}}
    doc.update(kw)
    return build(doc)


def _run(cell: str, seed: int, in_bin: list[str], reach: list[str], cycles: list[float],
         status: str = "ok") -> dict[str, object]:
    figs = {"picked_ripe_reachable": len(in_bin), "fruits_ripe_reachable": len(reach),
            "success_rate": len(in_bin) / len(reach), "picked": len(cycles),
            "mean_cycle_s": sum(cycles) / len(cycles), "unripe_picked": 0}
    return {"run_id": f"{cell}/s{seed}", "kind": "harvest", "cell": cell, "seed": seed, "status": status,
            "reason": None if status == "ok" else "exit 1 (timed out)", "figures": figs, "cycles_s": cycles,
            "fruit": {"ripe_reachable": reach, "in_bin": in_bin}}


A, B = "controller-shi_p", "controller-mehta_tsmc"
RECORDS = [
    _run(A, 1, ["f1", "f2", "f3"], ["f1", "f2", "f3", "f4"], [10.0, 8.0, 9.0]),
    _run(A, 2, ["f1", "f2"], ["f1", "f2", "f3"], [11.0, 7.0]),
    _run(A, 3, ["f1"], ["f1", "f2"], [30.0], status="failed"),
    _run(B, 1, ["f1", "f2", "f3", "f4"], ["f1", "f2", "f3", "f4"], [6.0, 6.5, 7.0, 6.0]),
    _run(B, 2, ["f1", "f3"], ["f1", "f2", "f3", "f5"], [6.0, 7.0]),
    _run(B, 3, ["f1", "f2"], ["f1", "f2"], [5.0, 5.0]),
]


def test_cell_rows_pool_the_completed_runs_with_wilson_and_bootstrap_intervals() -> None:
    s = tables.summarise(_spec(), RECORDS)
    a, b = s["cells"]
    assert (a["key"], a["runs"], a["runs_completed"], a["runs_failed"]) == (A, 3, 2, 1)
    assert (a["picked_ripe_reachable"], a["fruits_ripe_reachable"]) == (5, 7)  # the failed run is left out
    w = wilson(5, 7)
    assert a["success_rate"] == pytest.approx(5 / 7, abs=1e-4)
    assert a["success_ci95"] == pytest.approx([w.low, w.high], abs=1e-4)
    boot = bootstrap_mean([10.0, 8.0, 9.0, 11.0, 7.0])
    assert a["mean_cycle_s"] == pytest.approx(9.0) and a["mean_cycle_ci95"] == pytest.approx([boot.low, boot.high],
                                                                                              abs=1e-4)
    assert a["failed"] == [{"seed": 3, "reason": "exit 1 (timed out)"}]
    assert b["runs_completed"] == 3 and b["fruits_ripe_reachable"] == 10 and b["picked_ripe_reachable"] == 8
    assert a["success_rate_per_run"] == {"min": 0.6667, "median": pytest.approx(0.7083, abs=1e-4), "max": 0.75}


def test_paired_difference_pairs_fruit_of_the_seeds_both_cells_completed() -> None:
    (p,) = tables.summarise(_spec(), RECORDS)["paired"]
    assert (p["a"], p["b"], p["setting"], p["values"]) == (A, B, "controller", ["shi_p", "mehta_tsmc"])
    assert p["seeds"] == [1, 2]  # seed 3 failed in a
    # Seed 1: f1-f4 (a misses f4). Seed 2: the union f1, f2, f3, f5 (a misses f3, b misses f2 and f5).
    pairs = [(True, True), (True, True), (True, True), (False, True),
             (True, True), (True, False), (False, True), (False, False)]
    d = paired_difference(pairs)
    assert (p["fruit_pairs"], p["only_a"], p["only_b"]) == (8, 1, 2)
    assert p["success_diff"] == pytest.approx(d.value, abs=1e-4)
    assert p["success_diff_ci95"] == pytest.approx([d.low, d.high], abs=1e-4)
    assert p["cycle_diff_s"] == pytest.approx(((9.0 - 6.375) + (9.0 - 6.5)) / 2)


def test_only_cells_with_one_world_preserving_difference_are_paired() -> None:
    spec = _spec(base={"scenario": "lab_box", "set": ["arrangement=1"]},
                 matrix={"scenario": ["lab_box", "lab_hanger"], "set": [[], ["realism.camera.read_noise_e=8"]]})
    pairs = {(p["a"], p["b"], p["setting"]) for p in tables.summarise(spec, [])["paired"]}
    # A realism dial keeps the world of the seed; another scenario is another world.
    assert pairs == {("scenario-lab_box_set-none", "scenario-lab_box_set-realism.camera.read_noise_e=8", "set"),
                     ("scenario-lab_hanger_set-none", "scenario-lab_hanger_set-realism.camera.read_noise_e=8", "set")}
    # Another scenario parameter (the hanger's arrangement) is another world too.
    other = _spec(base={"scenario": "lab_hanger"}, matrix={"set": ["arrangement=0", "arrangement=1"]})
    assert tables.summarise(other, [])["paired"] == []


def test_runs_without_per_fruit_lists_give_no_success_difference() -> None:
    recs = [dict(r, fruit=None) for r in RECORDS]
    (p,) = tables.summarise(_spec(), recs)["paired"]
    assert p["fruit_pairs"] is None and p["success_diff"] is None and p["success_diff_ci95"] is None
    assert p["cycle_diff_s"] is not None


def test_a_cell_without_completed_runs_has_no_figures_and_the_markdown_says_why() -> None:
    spec = _spec()
    recs = [r for r in RECORDS if r["cell"] == A]
    s = tables.summarise(spec, recs)
    b = s["cells"][1]
    assert b["runs_completed"] == 0 and b["success_rate"] is None and b["success_ci95"] is None
    assert b["mean_cycle_s"] is None and b["mean_cycle_ci95"] is None
    md = tables.markdown(spec, s)
    assert f"| {B} | mehta_tsmc | 0/3 | n/a (0/0) | n/a |" in md
    assert f"{A} seed 3: exit 1 (timed out)" in md


def test_plot_writes_a_png(tmp_path: Path) -> None:
    out = plot(tables.summarise(_spec(), RECORDS), tmp_path / "campaign.png", "t")
    assert out is not None and out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot({"cells": []}, tmp_path / "none.png", "t") is None
