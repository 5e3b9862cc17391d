"""Offline run analysis (picker_eval.analysis) and the report tool (scripts/evaluate.sh) on a synthetic
bag whose answers are known by construction (tests/unit/bag_fixtures.py)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bag_fixtures import SyntheticFacts, synthetic_run  # noqa: E402
from picker_eval import evaluate  # noqa: E402
from picker_eval.analysis import analyse, read_run  # noqa: E402


@pytest.fixture(scope="module")
def run_bag(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, SyntheticFacts]:
    bag = tmp_path_factory.mktemp("runs") / "synthetic"
    return bag, synthetic_run(bag)


@pytest.fixture(scope="module")
def metrics(run_bag: tuple[Path, SyntheticFacts]) -> dict:
    return analyse(read_run(run_bag[0]))


def test_harvest_summary(metrics: dict, run_bag: tuple[Path, SyntheticFacts]) -> None:
    facts = run_bag[1]
    h = metrics["harvest"]
    assert h["fruits_ripe_reachable"] == facts.ripe_reachable  # the 2.5 m high ripe fruit is out of reach
    assert h["picked"] == facts.picked and h["unripe_picked"] == facts.unripe_picked
    assert h["success_rate"] == pytest.approx(facts.picked / facts.ripe_reachable)
    assert h["attempted"] == 4
    # Reasons: the planner's (from Pick results) win; ours are derived from events and phases.
    assert h["failed_by_reason"] == {"dropped": 1, "grip_failed": 1}
    assert h["failed_by_reason_observed"] == {"dropped": 1, "released on the plant (not detached)": 1}
    assert h["driving_share"] == pytest.approx(0.3)


def test_missed_fruit_get_the_reason_of_their_planner_track(metrics: dict) -> None:
    m = metrics["missed"]
    assert m["available"]
    rows = {r["id"]: r for r in m["fruit"]}
    assert set(rows) == {"t2", "t3"}  # the ripe reachable fruit not in the bin
    assert rows["t2"]["track"] == "fruit_0003" and rows["t2"]["category"] == "failed DROPPED"
    assert rows["t2"]["track_error_m"] == pytest.approx(0.08)  # a fixed-camera track: 10 cm gate
    assert rows["t3"]["category"] == "not detected" and rows["t3"]["nearest_track_m"] == pytest.approx(0.08)
    assert m["by_reason"] == {"failed DROPPED": 1, "not detected": 1}


def test_per_fruit_timeline(metrics: dict) -> None:
    f = metrics["fruits"]
    assert (
        f["t0"]["outcome"] == "picked" and f["t2"]["outcome"] == "failed" and f["t2"]["reason"] == "dropped"
    )
    assert [p["phase"] for p in f["t0"]["phases"]] == [
        "rotation",
        "servo",
        "grasp",
        "detach",
        "store",
        "release",
    ]
    assert [p["phase"] for p in f["t3"]["phases"]][-1] == "detach"
    assert f["t0"]["final_state"] == "in_bin" and f["t3"]["final_state"] == "attached"
    assert [e["kind"] for e in f["t1"]["events"]] == ["fruit_grasped", "fruit_detached", "fruit_in_bin"]
    assert f["t0"]["start_s"] == pytest.approx(2.0)


def test_cycle_times(metrics: dict, run_bag: tuple[Path, SyntheticFacts]) -> None:
    c = metrics["cycle_times"]
    assert c["cycles_s"] == pytest.approx(list(run_bag[1].cycles_s), abs=1e-6)
    assert c["mean_s"] == pytest.approx(sum(run_bag[1].cycles_s) / 2)
    # Arm time per pick: its first to last action phase (3.8 s of phases, sampled at 30 Hz), not up to the
    # fruit's later `fruit_unloaded` event.
    arm = c["arm_time_per_pick_s"]
    assert arm["n"] == 2 and arm["max"] == pytest.approx(3.8 - 1 / 30, abs=1e-6)


def test_ranging_against_truth_goes_through_tf(metrics: dict, run_bag: tuple[Path, SyntheticFacts]) -> None:
    """Estimates are in base_link while the robot moves; the known offsets come out only if /tf is used."""
    r = metrics["ranging"]
    assert r["stereo"]["matched"] == r["stereo"]["estimates"] == 21
    assert r["stereo"]["error_cm"]["median"] == pytest.approx(run_bag[1].stereo_offset_cm, abs=0.05)
    assert r["fixed"]["error_cm"]["max"] == pytest.approx(run_bag[1].fixed_offset_cm, abs=0.05)


def test_ripeness_confusion(metrics: dict) -> None:
    c = metrics["ripeness_confusion"]
    # Stereo calls the turning fruit ripe in all 3 frames; fixed is right everywhere.
    assert c["stereo"]["matrix"] == [[3, 0, 0], [0, 0, 3], [0, 0, 15]]
    assert c["stereo"]["ripe_recall"] == 1.0 and c["stereo"]["ripe_precision"] == pytest.approx(15 / 18)
    assert c["fixed"]["accuracy"] == 1.0


def test_absent_topics_are_reported(metrics: dict) -> None:
    assert metrics["present"]["truth"] and not metrics["present"]["feedback"]


def test_evaluate_writes_report_and_keeps_it_on_bad_input(
    run_bag: tuple[Path, SyntheticFacts], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = run_bag[0]
    assert evaluate.main([str(bag), "--quiet"]) == 0
    report = bag / "report"
    m = json.loads((report / "metrics.json").read_text())
    assert set(m["plots"]) >= {"timeline.png", "servo.png", "ranging.png", "confusion.png", "map.png"}
    for name in m["plots"]:
        assert (report / name).stat().st_size > 5000
    html = (report / "report.html").read_text()
    assert '<img src="timeline.png"' in html and "t2" in html
    # A truncated copy: one line, exit 2, and its (old) report is left as it was.
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(bag, broken)
    mcap = broken / "synthetic.mcap"
    mcap.write_bytes(mcap.read_bytes()[:3000])
    before = (broken / "report" / "metrics.json").read_bytes()
    capsys.readouterr()
    assert evaluate.main([str(broken), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("evaluate: ") and "\n" not in err and "broken" in err
    assert (broken / "report" / "metrics.json").read_bytes() == before
    assert evaluate.main([str(tmp_path / "missing")]) == 2


def test_attempts_named_by_the_planner_own_the_fruit_they_grasped() -> None:
    """The planner names attempts by its track ids, the simulator its fruit by truth ids: an attempt owns
    the fruit first grasped inside its servo window, and one fruit never counts for two attempts."""
    from picker_eval.analysis.metrics import _attempt_owners

    phases = {
        "fruit_0001": [["servo", 10.0, 12.0], ["store", 12.0, 15.0]],
        "fruit_0002": [["servo", 20.0, 25.0]],  # grasps nothing of its own
        "fruit_0003": [["servo", 30.0, 34.0]],
    }
    events = [
        (11.5, "fruit_grasped", "hanger_1", ""),
        (14.0, "fruit_in_bin", "hanger_1", ""),
        (21.0, "fruit_grasped", "hanger_1", ""),  # already owned: a duplicate track of the same fruit
        (33.0, "fruit_grasped", "hanger_4", ""),
        (50.0, "fruit_grasped", "hanger_2", ""),  # outside every window
    ]
    owners = _attempt_owners(phases, events, {"hanger_1", "hanger_2", "hanger_4"})
    assert owners == {"fruit_0001": "hanger_1", "fruit_0003": "hanger_4"}
