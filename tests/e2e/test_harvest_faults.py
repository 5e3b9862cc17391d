"""Recovery paths of a supervised scripts/harvest.sh run, with real processes: arm_servo killed while it
stores a fruit (the fruit ends in the bin or is picked again, the harvest moves on) and the planner killed
mid-aisle (it resumes from its state file: no fruit picked twice, none it had found left unattempted).

One short greenhouse harvest (1.5 m of row, real time) carries both kills, one after the other; every wait
is bounded by the harvest's own timeout and this test's."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from picker_eval.analysis.run_data import STAGE_RIPE

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from rosgraph import ROOT, claim_domain, ros_env  # noqa: E402

WALL_LIMIT_S = 900.0


def _kill(run: str, node: str) -> int:
    pid = int((ROOT / "log" / run / f"{node}.pid").read_text().strip())
    os.killpg(pid, signal.SIGKILL)
    return pid


@pytest.fixture(scope="module")
def faulted() -> Iterator[dict[str, Any]]:
    from picker_common import qos
    from picker_eval.bench.faults import Live
    from picker_interfaces.msg import Event, PlannerStatus, ServoState

    domain = claim_domain(221, 232)
    saved_env = dict(os.environ)
    os.environ.update(ros_env(domain))  # Live's rclpy.init takes the domain from the environment
    env = {**ros_env(domain), "PICKER_KEEP_DOMAIN": "1"}
    run = f"e2e_faults_{os.getpid()}"
    live = Live()
    events: list[tuple[float, str, str]] = []
    servo: list[tuple[float, str, str]] = []
    statuses: list[tuple[float, dict[str, Any]]] = []
    live.node.create_subscription(Event, "sim/events", lambda e: events.append((live.sim_s, e.kind, e.fruit_id)),
                                  qos.STATE)
    live.node.create_subscription(ServoState, "arm/servo_state",
                                  lambda s: servo.append((live.sim_s, s.phase, s.fruit_id)), qos.STATE)
    orig = live._on_status

    def on_status(msg: Any) -> None:
        orig(msg)
        statuses.append((live.sim_s, live._status_doc(msg) or {}))

    live.node.create_subscription(PlannerStatus, "planner/status", on_status, qos.STATE)
    cmd = [str(ROOT / "scripts" / "harvest.sh"), "--scenario", "greenhouse_tomato", "--seed", "1",
           "--aisle-length", "1.5", "--rtf", "1", "--run", run, "--timeout", "600"]
    out = {"run": run, "kills": {}}
    log = open(ROOT / "log" / f"{run}.out", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen(cmd, cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT)
    t0 = time.monotonic()
    try:
        while proc.poll() is None and time.monotonic() - t0 < WALL_LIMIT_S:
            live.spin(0.01)
            kills = out["kills"]
            if "arm_servo" not in kills and servo and servo[-1][1] == "store":
                held = [fid for _, kind, fid in events if kind == "fruit_grasped"]
                kills["arm_servo"] = {"t_s": live.sim_s, "pid": _kill(run, "arm_servo"),
                                      "held": held[-1] if held else None}
                live.watch.injected(live.sim_s, "sigkill", "arm_servo")
            elif "arm_servo" in kills and "chassis_planner" not in kills and statuses:
                doc = statuses[-1][1]
                back = any(t > kills["arm_servo"]["t_s"] + 1.0 for t, _, _ in servo)
                if back and doc.get("picked", 0) >= 2 and doc.get("phase") in ("drive", "survey", "pick") \
                        and int(doc.get("pending_ripe") or 0) > 0:
                    kills["chassis_planner"] = {"t_s": live.sim_s, "pid": _kill(run, "chassis_planner"),
                                                "before": dict(doc)}
                    live.watch.injected(live.sim_s, "sigkill", "chassis_planner")
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=120)
    finally:
        log.close()
        live.close()
        # Later tests in this process (the graph tests' node) must find their own domain, not this one.
        os.environ.clear()
        os.environ.update(saved_env)
    out.update(code=proc.returncode, events=events, servo=servo, statuses=statuses, watch=live.watch,
               output=(ROOT / "log" / f"{run}.out").read_text(errors="replace"))
    metrics = ROOT / "bags" / run / "report" / "metrics.json"
    out["metrics"] = json.loads(metrics.read_text()) if metrics.is_file() else None
    yield out


def test_arm_servo_killed_while_storing_a_fruit(faulted: dict[str, Any]) -> None:
    why = faulted["output"][-3000:]
    kill = faulted["kills"].get("arm_servo")
    assert kill is not None and kill["held"], f"no store phase seen to kill arm_servo in\n{why}"
    assert faulted["code"] == 0, why
    t, fid = kill["t_s"], kill["held"]
    after = [(kind, f) for s, kind, f in faulted["events"] if s >= t and f == fid]
    assert ("fruit_in_bin", fid) in after or ("fruit_grasped", fid) in after, (fid, after)
    outcome = (faulted["metrics"]["fruit_outcomes"] or {}).get(fid, {})
    assert not (outcome.get("detached") and not outcome.get("harvested")), (fid, outcome)  # not lost
    moved = faulted["watch"].outcomes()[0]
    assert moved.target == "arm_servo" and moved.moving_again_s is not None, "the harvest never moved again"


def test_planner_killed_mid_aisle_resumes_without_repick_or_skip(faulted: dict[str, Any]) -> None:
    why = faulted["output"][-3000:]
    kill = faulted["kills"].get("chassis_planner")
    assert kill is not None, f"the planner was never killed mid-aisle in\n{why}"
    assert faulted["code"] == 0, why
    before = kill["before"]
    firsts = [d for s, d in faulted["statuses"] if s > kill["t_s"] + 0.5]
    assert firsts, "no planner status after the kill"
    first = firsts[0]
    assert first["picked"] >= before["picked"] and first["stops"] >= before["stops"], (before, first)
    assert faulted["watch"].double_picks == [], faulted["watch"].double_picks
    outcomes = (faulted["metrics"] or {}).get("fruit_outcomes") or {}
    found_not_tried = [fid for fid, o in outcomes.items()
                       if o.get("stage") == STAGE_RIPE and o.get("in_reach") and o.get("localised")
                       and not o.get("attempted")]
    assert found_not_tried == [], found_not_tried
