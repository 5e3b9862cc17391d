"""The fleet report: a fleet robot's namespaced bag reads as a single robot's, and the fleet figures
(fruit per robot and aisle, double picks, reach against every aisle, throughput, idle time, hand-overs)
from per-robot run data and the coordinator's events with known answers."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from bag_fixtures import synthetic_run  # noqa: E402
from picker_core.planning.fleet_layout import FleetLayout, FleetLayoutParams  # noqa: E402
from picker_eval.analysis import analyse, read_run  # noqa: E402
from picker_eval.analysis.run_data import FruitTruth, RunData  # noqa: E402
from picker_eval.fleet_report import FleetInput, RobotRun, fleet_figures  # noqa: E402


def test_a_fleet_robots_bag_reads_as_a_single_robots(tmp_path: Path) -> None:
    plain, ns = tmp_path / "plain", tmp_path / "robot1"
    synthetic_run(plain)
    synthetic_run(ns, namespace="robot1")
    a = analyse(read_run(plain))
    b = analyse(read_run(ns, namespace="robot1"))
    assert b["harvest"] == a["harvest"]
    assert b["present"] == a["present"] and all(a["present"][k] for k in ("truth", "odom", "tf", "stereo"))
    assert b["ranging"]["stereo"]["error_cm"] == pytest.approx(a["ranging"]["stereo"]["error_cm"])
    assert b["cycle_times"] == a["cycle_times"]
    # Without the namespace nothing of the robot's topics is found.
    assert analyse(read_run(ns))["harvest"]["fruits_total"] == 0


def truth(fid: str, y: float, stage: int = 2, x: float = 1.0, z: float = 0.8) -> FruitTruth:
    return FruitTruth(fid, np.array([x, y, z]), stage, 1, 0.07)


CENTRES = (0.0, 0.8)


def run_data(fruits: list[FruitTruth], events: list[tuple[float, str, str]], t_start: float, t_done: float,
             wait_s: float) -> RunData:
    d = RunData()
    d.truth_first = {f.id: f for f in fruits}
    d.events = [(t, k, fid, "") for t, k, fid in events]
    d.statuses = [(t_start - 1.0, {"phase": "idle"}), (t_start, {"phase": "wait"}), (t_start + 1.0, {"phase": "drive"}),
                  (t_done, {"phase": "done", "phase_time_s": {"wait": wait_s}})]
    return d


def test_fleet_figures_from_two_robots_and_the_coordinators_events() -> None:
    # Rows at -0.4 (aisle 0), 0.4 (aisle 0's: the lowest aisle owns both its rows), 1.2 (aisle 1).
    world = [truth("a", -0.42), truth("b", 0.38), truth("c", 0.41), truth("d", 1.22), truth("e", 1.18),
             truth("u", 1.2, stage=0), truth("high", 1.2, z=2.5), truth("far", 2.5)]
    r1 = run_data(world, [(10, "fruit_detached", "a"), (12, "fruit_in_bin", "a"), (20, "fruit_detached", "b"),
                          (22, "fruit_in_bin", "b"), (30, "fruit_taken_elsewhere", "d")], 5.0, 40.0, 0.0)
    r2 = run_data(world, [(15, "fruit_detached", "d"), (16, "fruit_in_bin", "d"), (18, "fruit_detached", "u"),
                          (19, "fruit_in_bin", "u"), (25, "fruit_detached", "b"), (26, "fruit_dropped", "b")],
                  3.0, 103.0, 12.0)
    events = [
        {"t": 100.0, "kind": "handout", "robot": "robot1", "lease": "L1-a0", "aisle": 0, "x_from": 0.0, "x_to": 6.0,
         "direction": 1, "handover": False, "robot_t": 5.0},
        {"t": 100.5, "kind": "handout", "robot": "robot2", "lease": "L2-a1", "aisle": 1, "x_from": 0.0, "x_to": 6.0,
         "direction": 1, "handover": False, "robot_t": 3.0},
        {"t": 130.0, "kind": "dead", "robot": "robot1", "lease": "L1-a0", "aisle": -1},
        {"t": 130.0, "kind": "revoked", "robot": "robot1", "lease": "L1-a0", "aisle": 0, "why": "dead",
         "x_from": 2.0, "x_to": 6.0},
        {"t": 150.0, "kind": "done", "robot": "robot2", "lease": "L2-a1", "aisle": 1},
        {"t": 150.0, "kind": "handout", "robot": "robot2", "lease": "L3-a0", "aisle": 0, "x_from": 2.0, "x_to": 6.0,
         "direction": -1, "handover": True, "robot_t": 50.0},
        {"t": 190.0, "kind": "done", "robot": "robot2", "lease": "L3-a0", "aisle": 0},
        {"t": 190.0, "kind": "finished", "aisles_harvested": [0, 1]},
    ]
    lay = FleetLayout(FleetLayoutParams(aisle_centres_y=CENTRES, aisle_x_range=(-1.1, 7.1)))
    doc = fleet_figures(FleetInput([RobotRun("robot1", r1, {"why": "killed"}), RobotRun("robot2", r2)], events, lay))
    # Ripe and in reach of an aisle line: a, b, c, d, e (not the unripe u, the 2.5 m high one, the far one).
    assert doc["fruits_ripe_reachable"] == 5
    assert doc["harvested"] == 4 and doc["harvested_ripe_reachable"] == 3  # a, b by robot1; d (and u) by robot2
    assert doc["success_rate"] == pytest.approx(3 / 5)
    assert doc["double_picks"] == 1 and doc["double_pick_ids"] == ["b"]  # left its plant in both worlds
    assert doc["unripe_picked"] == 1 and doc["unripe_picked_ids"] == ["u"]
    assert doc["per_robot"]["robot1"]["picked"] == 2 and doc["per_robot"]["robot2"]["picked"] == 2
    assert doc["per_robot"]["robot1"]["dead"] and not doc["per_robot"]["robot2"]["dead"]
    # Work on each robot's own clock; the longest is the makespan; idle = waiting + after its own end.
    assert doc["per_robot"]["robot1"]["work_s"] == pytest.approx(35.0)
    assert doc["makespan_sim_s"] == pytest.approx(100.0)
    assert doc["per_robot"]["robot1"]["idle_s"] == pytest.approx(65.0)
    assert doc["per_robot"]["robot2"]["idle_s"] == pytest.approx(12.0)
    assert doc["fruit_per_hour"] == pytest.approx(4 / (100.0 / 3600.0))
    assert doc["reassignments"] == 1 and doc["revoked"] == 1
    assert doc["aisles_harvested"] == 2 and doc["aisles_total"] == 2
    a0, a1 = doc["per_aisle"]["0"], doc["per_aisle"]["1"]
    assert a0["ripe_reachable"] == 3 and a1["ripe_reachable"] == 2
    assert a0["by_robot"] == {"robot1": 2} and a1["by_robot"] == {"robot2": 2}
    assert [(le["robot"], le["handover"], le["end"]) for le in a0["leases"]] == [
        ("robot1", False, "revoked (dead)"), ("robot2", True, "done")]
    assert a0["leases"][0]["left"] == [2.0, 6.0] and a0["leases"][1]["t_handout_s"] == pytest.approx(50.0)
