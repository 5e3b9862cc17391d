"""Drive one fleet harvest from the terminal (scripts/fleet.sh; not a node of the graph): wait for every
robot's graph and the coordinator, start every planner, show progress, kill a robot when asked, finish.

Progress comes from /fleet/events (the coordinator's log), /fleet/progress and each robot's planner/status
and diagnostics (achieved RTF). A robot one of whose node processes dies is killed whole (SIGKILL on every
process of its graph): for the fleet it is a dead robot, whose work the coordinator hands on. The run
completes when the coordinator reports every aisle harvested and every robot still alive is done.
Exit codes: 0 completed, 1 failed or timed out, 130 interrupted. --summary: a JSON document of the run.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import sys
import time
from pathlib import Path
from typing import Any

GRAPH_UP_S = 300.0  # N graphs starting at once on 2 cores


def _pids(logdir: Path) -> dict[str, int]:
    out = {}
    for f in sorted(logdir.glob("*.pid")):
        try:
            out[f.stem] = int(f.read_text().strip())
        except (OSError, ValueError):
            continue
    return out


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
        stat = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return False
    return stat[0] not in ("Z", "X")


def kill_graph(logdir: Path) -> list[str]:
    """SIGKILL every node process group of one robot (start_node.sh starts each in its own session)."""
    killed = []
    for name, pid in _pids(logdir).items():
        try:
            os.killpg(pid, signal.SIGKILL)
            killed.append(name)
        except OSError:
            pass
    return killed


class Fleet:
    def __init__(self, node: Any, robots: list[str]) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from picker_common import qos
        from picker_interfaces.action import Pick
        from picker_interfaces.msg import AisleProgress, FleetEvent
        from picker_interfaces.srv import ClaimAisle
        from rclpy.action import ActionClient
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        self.node = node
        self.robots = robots
        self.events: list[dict[str, Any]] = []
        self.status: dict[str, dict[str, Any]] = {r: {} for r in robots}
        self.progress: dict[str, dict[str, Any]] = {r: {} for r in robots}
        self.rtf: dict[str, float] = {r: math.nan for r in robots}
        self.sim_time: dict[str, float] = {r: math.nan for r in robots}
        self.claim = node.create_client(ClaimAisle, "/fleet/claim_aisle")
        self.start = {r: node.create_client(Trigger, f"/{r}/planner/start") for r in robots}
        self.arm = {r: ActionClient(node, Pick, f"/{r}/arm/pick") for r in robots}
        node.create_subscription(FleetEvent, "/fleet/events", self._on_event, qos.EVENT_LOG)
        node.create_subscription(AisleProgress, "/fleet/progress", self._on_progress, qos.STATE)
        for r in robots:
            node.create_subscription(String, f"/{r}/planner/status", lambda m, r=r: self._on_status(r, m), qos.STATE)
            node.create_subscription(DiagnosticArray, f"/{r}/diagnostics", lambda m, r=r: self._on_diag(r, m),
                                     qos.STATE)

    def _on_event(self, m: Any) -> None:
        try:
            detail = json.loads(m.detail)
        except ValueError:
            detail = {"text": m.detail}
        ev = {"t": m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec, "kind": m.kind, "robot": m.robot,
              "lease": m.lease, "aisle": m.aisle, **detail}
        self.events.append(ev)
        print(f"fleet: {m.kind} {m.robot} {m.lease} aisle {m.aisle} {m.detail}", flush=True)

    def _on_progress(self, m: Any) -> None:
        if m.robot in self.progress:
            self.progress[m.robot] = {"lease": m.lease, "aisle": m.aisle, "phase": m.phase, "picked": m.picked,
                                      "work_s": m.work_s}

    def _on_status(self, robot: str, m: Any) -> None:
        try:
            self.status[robot] = json.loads(m.data)
        except ValueError:
            pass

    def _on_diag(self, robot: str, m: Any) -> None:
        for st in m.status:
            for kv in st.values:
                try:
                    if kv.key == "rtf_achieved":
                        self.rtf[robot] = float(kv.value)
                    elif kv.key == "sim_time_s":
                        self.sim_time[robot] = float(kv.value)
                except ValueError:
                    pass

    def finished(self) -> bool:
        return any(e["kind"] == "finished" for e in self.events)

    def phase(self, robot: str) -> str:
        return str(self.status[robot].get("phase", ""))


def run(args: argparse.Namespace) -> int:
    import rclpy
    from std_srvs.srv import Trigger

    robots = [r for r in args.robots.split(",") if r]
    logdirs = {r: Path(args.logdir) / r for r in robots}
    kill_robot, kill_picks = (args.kill.split(":")[0], int(args.kill.split(":")[1])) if args.kill else ("", 0)
    rclpy.init()
    node = rclpy.create_node("fleet_run")
    fleet = Fleet(node, robots)
    dead: dict[str, dict[str, Any]] = {}  # robot -> why, when (wall s from the start), picks
    t0 = time.monotonic()
    t_start = math.nan
    code = 1

    def spin(dt: float = 0.1) -> None:
        rclpy.spin_once(node, timeout_sec=dt)

    def check_nodes() -> None:
        for r in robots:
            if r in dead:
                continue
            gone = [n for n, pid in _pids(logdirs[r]).items() if not _alive(pid)]
            if gone:
                kill_graph(logdirs[r])
                dead[r] = {"why": f"node {gone[0]} exited", "wall_s": time.monotonic() - t0,
                           "picked": fleet.progress[r].get("picked")}
                print(f"fleet_run: {r}: node {gone[0]} exited: its whole graph is stopped", file=sys.stderr)

    try:
        while not (fleet.claim.service_is_ready() and all(
                r in dead or (fleet.start[r].service_is_ready() and fleet.arm[r].server_is_ready()) for r in robots)):
            spin()
            check_nodes()
            if time.monotonic() - t0 > GRAPH_UP_S:
                raise RuntimeError(f"graphs not up after {GRAPH_UP_S:.0f} s")
            if len(dead) == len(robots):
                raise RuntimeError("every robot's graph died during start-up")
        print(f"fleet_run: {len(robots)} graph(s) and the coordinator up after {time.monotonic() - t0:.0f} s",
              flush=True)
        pending = [r for r in robots if r not in dead]
        for _attempt in range(60):  # a planner's own arm/pick client may match a moment after ours
            futs = {r: fleet.start[r].call_async(Trigger.Request()) for r in pending}
            t_call = time.monotonic()
            while not all(f.done() for f in futs.values()):
                spin()
                if time.monotonic() - t_call > 15.0:
                    raise RuntimeError("planner/start did not answer within 15 s")
            refused = {r: f.result().message for r, f in futs.items() if not f.result().success}
            bad = {r: msg for r, msg in refused.items() if "not available" not in msg}
            if bad:
                raise RuntimeError(f"planner/start refused: {bad}")
            pending = list(refused)
            if not pending:
                break
            t_wait = time.monotonic()
            while time.monotonic() - t_wait < 0.5:
                spin()
        if pending:
            raise RuntimeError(f"planner/start refused: {pending}")
        t_start = time.monotonic()
        last_print = 0.0
        done_since: float | None = None
        while True:
            spin()
            now = time.monotonic()
            check_nodes()
            if kill_robot and kill_robot not in dead and (fleet.progress[kill_robot].get("picked") or 0) >= kill_picks:
                names = kill_graph(logdirs[kill_robot])
                dead[kill_robot] = {"why": "killed (--kill)", "wall_s": now - t0, "picked": kill_picks,
                                    "progress": dict(fleet.progress[kill_robot]), "processes": names}
                print(f"fleet_run: killed {kill_robot}'s graph ({', '.join(names)}) after {kill_picks} picks, "
                      f"at {fleet.progress[kill_robot]}", flush=True)
            if now - last_print > 10.0:
                last_print = now
                parts = [f"{r} {'DEAD' if r in dead else fleet.phase(r) or '?'} aisle "
                         f"{fleet.progress[r].get('aisle', '?')} picked {fleet.progress[r].get('picked', '?')} "
                         f"rtf {fleet.rtf[r]:.2f}" for r in robots]
                print(f"[{now - t_start:6.0f} s wall] " + " | ".join(parts), flush=True)
            alive = [r for r in robots if r not in dead]
            if fleet.finished() and all(fleet.phase(r) == "done" for r in alive):
                print(f"fleet_run: every aisle harvested, in {now - t_start:.0f} s wall", flush=True)
                code = 0
                break
            if not alive:
                print("fleet_run: every robot is dead", file=sys.stderr)
                break
            all_done = all(fleet.phase(r) == "done" for r in alive) and not fleet.finished()
            done_since = (done_since or now) if all_done else None
            if done_since is not None and now - done_since > 30.0:
                print("fleet_run: every robot is done but the coordinator did not finish", file=sys.stderr)
                break
            if now - t_start > args.timeout:
                print(f"fleet_run: timed out after {args.timeout:.0f} s wall", file=sys.stderr)
                break
    except RuntimeError as exc:
        print(f"fleet_run: {exc}", file=sys.stderr)
    except KeyboardInterrupt:
        code = 130
    finally:
        if args.summary:
            doc = {"run": args.run, "robots": robots, "completed": code == 0, "meta": json.loads(args.meta or "{}"),
                   "wall_s": time.monotonic() - t0,
                   "harvest_wall_s": None if math.isnan(t_start) else time.monotonic() - t_start,
                   "dead": dead, "events": fleet.events, "status": fleet.status,
                   "rtf": {r: (None if math.isnan(v) else v) for r, v in fleet.rtf.items()},
                   "sim_time_s": {r: (None if math.isnan(v) else v) for r, v in fleet.sim_time.items()}}
            Path(args.summary).write_text(json.dumps(doc) + "\n")
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="fleet_run")
    p.add_argument("--run", required=True)
    p.add_argument("--robots", required=True, help="comma-separated robot names (their namespaces)")
    p.add_argument("--logdir", required=True, help="log/RUN: each robot's pid files under log/RUN/ROBOT")
    p.add_argument("--timeout", type=float, default=5400.0, help="wall seconds for the harvest")
    p.add_argument("--kill", default="", help="ROBOT:PICKS: kill ROBOT's graph once it has picked PICKS fruit")
    p.add_argument("--summary", default="")
    p.add_argument("--meta", default="", help="JSON object copied into the summary (the run's settings)")
    a = p.parse_args(argv)
    if a.kill and (a.kill.count(":") != 1 or not a.kill.split(":")[1].isdigit()):
        p.error("--kill needs ROBOT:PICKS")
    return run(a)


if __name__ == "__main__":
    raise SystemExit(main())
