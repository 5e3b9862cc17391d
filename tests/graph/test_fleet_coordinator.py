"""The fleet_coordinator node as a real process: hand-out per request, a killed robot's and a stuck robot's
remaining work handed to the others, and the chassis_planner taking its aisles from it.

Robots are stand-ins (procs/fleet_standin.py: claims, drives its lines at a set speed, reports progress)
except in the planner test, where a real chassis_planner in /robot1 drives the kinematic stand-ins of
test_chassis_planner_node against the coordinator while a stand-in robot2 works the other aisle and dies.
"""

from __future__ import annotations

import json
import math
import signal
import sys
from pathlib import Path

import pytest
from rosgraph import NodeProcess, wait_for

PROCS = Path(__file__).resolve().parent / "procs"


class FleetWatch:
    """/fleet/events, /fleet/leases and /fleet/progress as the test sees them."""

    def __init__(self, node) -> None:  # noqa: ANN001
        from picker_common import qos
        from picker_interfaces.msg import AisleLeases, AisleProgress, FleetEvent

        self.events: list[dict] = []
        self.leases: dict[str, object] = {}
        self.got_leases = False
        self.progress: list[tuple[str, str, float]] = []
        node.create_subscription(FleetEvent, "/fleet/events", self._on_event, qos.EVENT_LOG)
        node.create_subscription(AisleLeases, "/fleet/leases", self._on_leases, qos.LATCHED)
        node.create_subscription(AisleProgress, "/fleet/progress",
                                 lambda m: self.progress.append((m.robot, m.lease, m.work_s)), qos.STATE)

    def _on_leases(self, m) -> None:  # noqa: ANN001
        self.got_leases = True
        self.leases.update({le.lease: le for le in m.leases})

    def _on_event(self, m) -> None:  # noqa: ANN001
        self.events.append({"kind": m.kind, "robot": m.robot, "lease": m.lease, "aisle": m.aisle,
                            **json.loads(m.detail)})

    def of(self, kind: str, robot: str | None = None) -> list[dict]:
        return [e for e in self.events if e["kind"] == kind and (robot is None or e["robot"] == robot)]


def standin(procs: list, env: dict, tmp_path: Path, robot: str, x: float, y: float, *extra: str) -> NodeProcess:
    p = NodeProcess([sys.executable, str(PROCS / "fleet_standin.py"), "--robot", robot, "--x", str(x), "--y", str(y),
                     *extra], env, tmp_path / f"standin_{robot}.log")
    procs.append(p)
    return p


def coordinator(launch, centres: str, x_range: str, liveness: float, stuck: float = 300.0):  # noqa: ANN001, ANN201
    return launch("picker_fleet", "fleet_coordinator", "-p", f"aisle_centres_y:={centres}",
                  "-p", f"aisle_x_range:={x_range}", "-p", f"liveness_timeout_s:={liveness}",
                  "-p", f"stuck_timeout_s:={stuck}", "-p", "check_rate_hz:=10.0")


@pytest.mark.timeout(120)
def test_hand_out_and_hand_over_of_a_killed_and_a_stuck_robot(node, launch, procs, env, tmp_path) -> None:
    watch = FleetWatch(node)
    co = coordinator(launch, "[0.0, 0.8, 1.6]", "[-1.1, 3.1]", liveness=3.0, stuck=2.5)
    wait_for(lambda: watch.got_leases, 30.0, node,
             "the coordinator's latched leases")
    r1 = standin(procs, env, tmp_path, "robot1", -0.6, 0.0, "--speed", "0.5")
    r2 = standin(procs, env, tmp_path, "robot2", -0.6, 0.8, "--speed", "1.5")
    r3 = standin(procs, env, tmp_path, "robot3", -0.6, 1.6, "--stuck")
    wait_for(lambda: len(watch.of("handout")) >= 3, 30.0, node, "three hand-outs")
    first = {e["robot"]: e for e in watch.of("handout")[:3]}
    assert {r: e["aisle"] for r, e in first.items()} == {"robot1": 0, "robot2": 1, "robot3": 2}
    assert all(e["direction"] == 1 and not e["handover"] for e in first.values())
    # Kill robot1 (its whole process, no goodbye) once it is 2 m along its aisle line.
    lease1 = first["robot1"]["lease"]
    wait_for(lambda: any(r == "robot1" and le == lease1 and s >= 2.0 for r, le, s in watch.progress), 30.0, node,
             "robot1 2 m into its aisle")
    r1.proc.send_signal(signal.SIGKILL)
    reached = max(s for r, le, s in watch.progress if r == "robot1" and le == lease1 and math.isfinite(s))
    wait_for(lambda: bool(watch.of("finished")), 60.0, node, "every aisle harvested")
    dead = watch.of("dead", "robot1")
    assert len(dead) == 1 and dead[0]["silent_s"] > 3.0
    rev1 = next(e for e in watch.of("revoked", "robot1"))
    assert rev1["why"] == "dead" and rev1["lease"] == lease1
    # The remainder starts 0.5 m behind the furthest point reported (line from x = -1.1).
    assert rev1["x_from"] == pytest.approx(-1.1 + rev1["reached_s"] - 0.5, abs=1e-3)
    assert reached <= rev1["reached_s"] <= reached + 0.3  # reports sent between the test's look and the kill
    assert 0.0 < rev1["x_from"] < 2.0 and rev1["x_to"] == pytest.approx(2.0)
    stuck = watch.of("stuck", "robot3")
    assert len(stuck) == 1 and stuck[0]["no_progress_s"] > 2.5
    assert next(e for e in watch.of("revoked", "robot3"))["x_from"] == pytest.approx(0.0)
    assert watch.of("refused", "robot3")
    # robot2 did its aisle and both remainders, each a hand-over; nothing is left.
    handovers = [e for e in watch.of("handout") if e["handover"]]
    assert sorted(e["aisle"] for e in handovers) == [0, 2] and {e["robot"] for e in handovers} == {"robot2"}
    assert watch.of("finished")[0]["aisles_harvested"] == [0, 1, 2]
    wait_for(lambda: r2.proc.poll() is not None and r3.proc.poll() is not None, 20.0, node, "stand-ins done")
    assert r2.proc.returncode == 0, r2.output()
    assert r3.proc.returncode == 3, r3.output()  # REFUSED
    states = {le: m.state for le, m in watch.leases.items()}
    assert sorted(states.values()) == ["done", "done", "done", "revoked", "revoked"], states
    assert co.alive(), co.output()


@pytest.mark.timeout(330)
def test_chassis_planner_takes_its_aisles_from_the_coordinator(launch, procs, env, tmp_path, rclpy_context) -> None:
    import rclpy
    from std_srvs.srv import Trigger
    from test_chassis_planner_node import StandIns

    node = rclpy.create_node("fleet_planner_test", namespace="/robot1")
    try:
        world = StandIns(node)
        watch = FleetWatch(node)
        coordinator(launch, "[0.0, 0.8]", "[-1.1, 2.6]", liveness=3.0)
        wait_for(lambda: watch.got_leases, 30.0, node, "the coordinator's latched leases")
        planner = launch("picker_planning", "chassis_planner", "-r", "__ns:=/robot1", "-p", "fleet_ns:=/fleet",
                         "-p", "survey_lifts:=[0.35, 0.8]", "-p", "fleet_retry_s:=0.5")
        r2 = standin(procs, env, tmp_path, "robot2", -0.6, 0.8, "--speed", "0.25")
        start = node.create_client(Trigger, "planner/start")
        wait_for(start.service_is_ready, 30.0, node, "planner/start")
        ok = False
        for _ in range(40):  # the planner's own arm/pick client matches the stand-in server a moment later
            fut = start.call_async(Trigger.Request())
            wait_for(fut.done, 10.0, node, "planner/start response")
            if fut.result().success:
                ok = True
                break
            t_end = node.get_clock().now().nanoseconds + 250_000_000
            wait_for(lambda t=t_end: node.get_clock().now().nanoseconds > t, 2.0, node, "retry delay")
        assert ok, fut.result().message
        wait_for(lambda: len(watch.of("handout")) >= 2, 30.0, node, "both robots handed an aisle")
        first = {e["robot"]: e for e in watch.of("handout")}
        assert first["robot1"]["aisle"] == 0 and first["robot2"]["aisle"] == 1
        # robot2 dies 2 m along aisle 1; robot1 finishes aisle 0, then takes what robot2 left.
        lease2 = first["robot2"]["lease"]
        wait_for(lambda: any(r == "robot2" and le == lease2 and s >= 2.0 for r, le, s in watch.progress), 60.0,
                 node, "robot2 2 m into aisle 1")
        r2.proc.send_signal(signal.SIGKILL)
        wait_for(lambda: bool(watch.of("finished")), 280.0, node, "every aisle harvested")
        hand = [e for e in watch.of("handout") if e["handover"]]
        assert len(hand) == 1 and hand[0]["robot"] == "robot1" and hand[0]["aisle"] == 1
        assert hand[0]["direction"] == -1  # entered from the +x headland where aisle 0 ended
        assert 0.0 < hand[0]["x_from"] < 1.5 and hand[0]["x_to"] == pytest.approx(1.5)
        wait_for(lambda: world.status and world.status[-1]["phase"] == "done", 20.0, node, "robot1 done")
        st = world.status[-1]
        assert "every aisle is harvested" in st["message"]
        assert world.picked == {"f0", "f1"} and len(world.goals) == 2
        # It drove the remainder back to 1.1 m before the remainder's start, on aisle 1's centre line.
        assert world.y == pytest.approx(0.8, abs=0.02)
        assert world.x == pytest.approx(hand[0]["x_from"] - 1.1, abs=0.05)
        assert st["phase_time_s"]["wait"] >= 0.0
        rows = [(r, le) for r, le, _ in watch.progress if r == "robot1" and le]
        assert {le for _, le in rows} == {first["robot1"]["lease"], hand[0]["lease"]}
        assert len(world.paths) >= 3  # republished with each hand-out
        assert planner.alive(), planner.output()
    finally:
        node.destroy_node()
