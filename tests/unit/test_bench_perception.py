"""`scripts/bench.sh perception`: its scoring rules, the frozen baseline, and the JSON keys of a short real run."""

from __future__ import annotations

import numpy as np
import pytest
from picker_eval.bench import perception
from picker_eval.bench.perception_pipelines import BASELINE_COMMIT, Source, node_defaults, node_parameters
from picker_eval.bench.perception_views import FruitView, survey_stops

ISSUE_KEYS = ("stereo_pair_ms_median", "stereo_pair_ms_p90", "fixed_frame_ms_median", "speedup_vs_baseline",
              "canopy_range_mean_cm", "canopy_range_p90_cm", "canopy_ripe_recall", "canopy_precision_3cm",
              "canopy_stage_accuracy")


def view(visible: float = 1.0, in_image: bool = True, pieces: int = 1, touches: bool = False) -> FruitView:
    return FruitView(np.zeros(3), int(round(1000 * visible)), 1000.0, in_image, pieces, touches)


def test_published_fruit_are_matched_scored_and_given_the_first_cause_that_applies() -> None:
    truth = np.array([[0.0, 0.0, 1.0], [0.3, 0.0, 1.0], [0.6, 0.0, 1.0], [0.0, 0.3, 1.5]])
    stages = np.array([2, 2, 0, 2])
    views = [[view(), view()], [view(0.6), view(touches=True)], [view(pieces=2), view(0.5)],
             [view(in_image=False), view()]]
    published = np.array([[0.0, 0.0, 1.01],      # 1 cm off fruit 0: precise
                          [0.3, 0.0, 1.05],      # 5 cm off fruit 1: matched, not precise
                          [0.6, 0.0, 1.0],       # fruit 2 with the wrong stage
                          [2.0, 2.0, 2.0]])      # nothing near: a phantom
    est, rec = perception.score_view(published, np.array([2, 2, 2, 2]), truth, stages, views,
                                     np.array([1.0, 1.0, 1.0, 1.0]), np.array([1.0, 1.0, 1.0, 3.5]), 3.0)
    assert [e["matched"] for e in est] == [True, True, True, False]
    assert [e["precise"] for e in est] == [True, False, True, False]
    assert [e["stage_ok"] for e in est] == [True, True, False, False]
    assert [e["cause"] for e in est] == ["clear", "on_other_fruit", "fragments", "no_fruit"]
    assert [e["in_range"] for e in est] == [True, True, True, False]
    assert est[1]["error_cm"] == pytest.approx(5.0)
    # Ripe fruit inside both images are recall candidates (fruit 3 is cut by a border, fruit 2 is unripe).
    assert [(r["cause"], r["hit"]) for r in rec] == [("clear", True), ("on_other_fruit", False)]
    q = perception.quality(est, rec, "canopy")
    assert q["canopy_precision_3cm"] == 0.5 and q["canopy_in_planner_range"]["canopy_precision_3cm"] == 0.6667
    assert q["canopy_stage_accuracy"] == pytest.approx(2 / 3, abs=1e-4)
    assert q["canopy_ripe_recall"] == 0.5  # both candidates are >= half visible
    assert q["canopy_ripe_recall_by_visibility"]["0.9"] == {"n": 1, "recall": 1.0}
    causes = perception.cause_table(est, rec)
    assert causes["on_other_fruit"]["n"] == 1 and causes["on_other_fruit"]["over_3cm"] == 1
    assert causes["no_fruit"]["n"] == 1
    assert sum(causes[c]["error_share"] for c in perception.CAUSES) == pytest.approx(1.0, abs=2e-3)


def test_survey_stops_follow_the_grower_map_at_the_survey_spacing() -> None:
    stops = survey_stops("greenhouse_tomato", 0.75)
    xs = [x for x, _, _ in stops]
    assert xs[0] == pytest.approx(-1.1) and np.allclose(np.diff(xs), 0.75)
    assert xs[-1] <= 7.1 < xs[-1] + 0.75 and all(y == 0.0 and yaw == 0.0 for _, y, yaw in stops)


def test_node_parameters_are_the_node_defaults_then_its_files() -> None:
    src = "X = with_defaults(StereoMatchParams, min_diameter_m=0.045, max_diameter_m=0.11)\n"
    assert node_defaults(src) == {"min_diameter_m": 0.045, "max_diameter_m": 0.11}
    base = node_parameters(Source(BASELINE_COMMIT), "stereo_ripeness", "citrus_tree")
    assert base["min_diameter_m"] == 0.055 and base["band_stages"] == [2, 0]  # the citrus file wins
    assert node_parameters(Source(BASELINE_COMMIT), "fixed_depth", "greenhouse_tomato")["split_single_outline"]


def test_a_short_run_reports_every_key_the_issue_names_for_both_pipelines() -> None:
    res = perception.evaluate([3], ("greenhouse_tomato",), max_stops=1)
    assert res["views"] == {"stereo_pairs": 3, "fixed_frames": 1}
    for key in ISSUE_KEYS:
        assert key in res, key
    assert res["stereo_pair_ms_median"] > 0 and res["baseline"]["stereo_pair_ms_median"] > 0
    assert res["speedup_vs_baseline"] == pytest.approx(
        res["baseline"]["stereo_pair_ms_median"] / res["stereo_pair_ms_median"], rel=0.01)
    for r in (res, res["baseline"]):
        assert r["canopy_published"] > 0 and 0.0 <= r["canopy_precision_3cm"] <= 1.0
        assert r["fixed_published"] >= 0 and set(r["canopy_error_by_cause"]) == {*perception.CAUSES, "no_fruit"}
