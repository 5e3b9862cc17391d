"""`scripts/bench.sh faults`: seeded harvests through scripts/harvest.sh (supervised), faults injected live.

Per seed a real harvest runs (its own private ROS domain, which this process joins). Once the planner has
started, the run's share of the batch's faults (picker_eval.bench.fault_plan.run_plan) hits at its sim
moments: SIGKILL / SIGTERM of a node's process group (pid from log/RUN/NAME.pid, the supervisor's), a stall
(SIGSTOP, SIGCONT `stall_s` wall seconds later), the hand camera's frames dropped (hand_camera/enable false,
then true again). All through the harvest malformed messages go to every subscribed topic
(picker_eval.bench.fuzz_publisher, `--fuzz-rate` per wall second). What the graph did comes from the live
topics (planner/status, planner/tracks, supervisor/events, the simulator's unsafe-command count on
/diagnostics, picker_eval.bench.fault_watch) and from the run's report on its bag (fruit in the bin, ripe in
reach, detached and lost). The figures: picker_eval.bench.fault_summary, plus the pooled success rate's
Wilson 95 % interval.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from picker_core.stats import wilson

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.bench.fault_plan import Fault, run_plan
from picker_eval.bench.fault_summary import RunRecord, summarise
from picker_eval.bench.fault_watch import Watch
from picker_eval.paths import output_dir, run_root

SIGNALS = {"sigkill": signal.SIGKILL, "sigterm": signal.SIGTERM}


def _group_signal(logdir: Path, node: str, sig: int) -> int | None:
    """Signal the process group of `node`'s current process; its pid, None when none runs."""
    try:
        pid = int((logdir / f"{node}.pid").read_text().strip())
        os.killpg(pid, sig)
    except (OSError, ValueError):
        return None
    return pid


def fruit_lost(metrics: dict[str, Any]) -> int:
    """Fruit that came off their plant and did not end in the bin (the report's per-fruit outcomes)."""
    outcomes = (metrics.get("fruit_outcomes") or {}).values()
    return sum(1 for o in outcomes if o.get("detached") and not o.get("harvested"))


class Live:
    """This process's view of the running graph: a node with the subscriptions the Watch needs."""

    def __init__(self) -> None:
        import rclpy  # noqa: PLC0415 - ROS only when a live benchmark runs
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415
        from picker_common import qos  # noqa: PLC0415
        from picker_interfaces.msg import Event, FruitTrackArray, PlannerStatus  # noqa: PLC0415
        from rosgraph_msgs.msg import Clock  # noqa: PLC0415
        from std_srvs.srv import SetBool  # noqa: PLC0415

        from picker_eval.analysis.planner_docs import status_doc, tracks_doc  # noqa: PLC0415

        self.rclpy = rclpy
        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node("fault_bench")
        self.sim_s = float("nan")
        self.watch = Watch()
        self.phase = ""
        self.unsafe = 0
        self.unsafe_events = 0
        self._status_doc, self._tracks_doc = status_doc, tracks_doc
        n = self.node
        n.create_subscription(Clock, "/clock", self._on_clock, qos.CLOCK)
        n.create_subscription(PlannerStatus, "planner/status", self._on_status, qos.STATE)
        n.create_subscription(FruitTrackArray, "planner/tracks", self._on_tracks, qos.LATCHED)
        n.create_subscription(Event, "supervisor/events", self._on_supervisor, qos.STATE)
        n.create_subscription(Event, "sim/events", self._on_sim_event, qos.STATE)
        n.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos.STATE)
        self.camera = n.create_client(SetBool, "hand_camera/enable")
        self.SetBool = SetBool

    def reset(self) -> None:
        self.watch, self.phase, self.unsafe, self.unsafe_events, self.sim_s = Watch(), "", 0, 0, float("nan")

    def _on_clock(self, msg: Any) -> None:
        self.sim_s = msg.clock.sec + msg.clock.nanosec * 1e-9

    def _on_status(self, msg: Any) -> None:
        doc = self._status_doc(msg) or {}
        self.phase = str(doc.get("phase", ""))
        self.watch.status(self.sim_s, doc)

    def _on_tracks(self, msg: Any) -> None:
        self.watch.tracks((self._tracks_doc(msg) or {}).get("tracks") or [])

    def _on_supervisor(self, ev: Any) -> None:
        self.watch.supervisor_event(self.sim_s, str(ev.kind), str(ev.detail))

    def _on_sim_event(self, ev: Any) -> None:
        if ev.kind == "unsafe_command":
            self.unsafe_events += 1

    def _on_diag(self, msg: Any) -> None:
        for st in msg.status:
            for kv in st.values:
                if kv.key == "unsafe_commands":
                    try:
                        self.unsafe = max(self.unsafe, int(float(kv.value)))
                    except ValueError:
                        pass

    def spin(self, timeout_s: float) -> None:
        self.rclpy.spin_once(self.node, timeout_sec=timeout_s)

    def camera_enable(self, on: bool) -> None:
        if self.camera.service_is_ready():
            self.camera.call_async(self.SetBool.Request(data=on))  # the answer is not needed

    def close(self) -> None:
        self.node.destroy_node()
        self.rclpy.try_shutdown()


def _harvest(live: Live, args: Any, k: int, seed: int, plan: list[Fault]) -> tuple[RunRecord, dict[str, Any]]:
    from picker_eval.bench.fuzz_publisher import FuzzPublisher  # noqa: PLC0415

    root = run_root()
    name = f"faults_{args.scenario}_s{seed}_{os.getpid()}"
    logdir = output_dir("log", name, root)
    cmd = [str(root / "scripts" / "harvest.sh"), "--scenario", args.scenario, "--seed", str(seed),
           "--rtf", str(args.rtf), "--run", name, "--timeout", str(args.timeout)]
    if args.aisle_length is not None:
        cmd += ["--aisle-length", str(args.aisle_length)]
    print(f"bench faults: {' '.join(cmd[1:])}; {len(plan)} faults", file=sys.stderr, flush=True)
    live.reset()
    env = {**os.environ, "PICKER_KEEP_DOMAIN": "1"}
    out_log = args.out / f"{name}.log"
    fuzz = FuzzPublisher(live.node, seed) if args.fuzz_rate > 0 else None
    todo = list(plan)
    injected: list[dict[str, Any]] = []
    resume: list[tuple[float, str, str]] = []  # (wall time, what, node) stalls and drops to end
    t_start: float | None = None
    wall_fuzz = time.monotonic()
    with open(out_log, "w") as log:
        proc = subprocess.Popen(cmd, cwd=root, stdout=log, stderr=subprocess.STDOUT, env=env)
        try:
            while proc.poll() is None:
                live.spin(0.005)
                now = time.monotonic()
                if t_start is None and live.phase not in ("", "idle") and live.sim_s == live.sim_s:
                    t_start = live.sim_s
                    wall_fuzz = now
                for when, what, node in [r for r in resume if r[0] <= now]:
                    resume.remove((when, what, node))
                    if what == "stall":
                        _group_signal(logdir, node, signal.SIGCONT)
                    else:
                        live.camera_enable(True)
                while t_start is not None and todo and live.sim_s >= t_start + args.start_offset + todo[0].t_s:
                    f = todo.pop(0)
                    pid: int | None = None
                    if f.kind in SIGNALS:
                        pid = _group_signal(logdir, f.target, SIGNALS[f.kind])
                    elif f.kind == "stall":
                        pid = _group_signal(logdir, f.target, signal.SIGSTOP)
                        if pid is not None:
                            resume.append((now + f.duration_s, "stall", f.target))
                    elif f.kind == "camera_drop":
                        live.camera_enable(False)
                        resume.append((now + f.duration_s, "camera_drop", f.target))
                        pid = 0
                    if pid is not None:
                        live.watch.injected(live.sim_s, f.kind, f.target, f.duration_s)
                    injected.append({"kind": f.kind, "target": f.target, "t_s": round(live.sim_s - t_start, 3),
                                     "planned_t_s": f.t_s, "hit": pid is not None})
                if fuzz is not None and t_start is not None:
                    due = int((now - wall_fuzz) * args.fuzz_rate) - fuzz.sent
                    fuzz.step(live.sim_s, min(due, 20))
        finally:
            for _, what, node in resume:  # never leave a node stopped
                if what == "stall":
                    _group_signal(logdir, node, signal.SIGCONT)
            if proc.poll() is None:
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=120)
            if fuzz is not None:
                fuzz.destroy(live.node)
    metrics_path = output_dir("bags", name, root) / "report" / "metrics.json"
    if not metrics_path.is_file():
        raise BenchError(f"seed {seed}: no report {metrics_path} (harvest.sh exit {proc.returncode}; see {out_log})")
    m = json.loads(metrics_path.read_text())
    h = m.get("harvest", m)
    w = live.watch
    crashed = w.unexpected_deaths()
    rec = RunRecord(
        seed=seed, completed=proc.returncode == 0, ripe_reachable=int(h.get("fruits_ripe_reachable") or 0),
        in_bin=int(h.get("picked_ripe_reachable") or 0), fruit_lost=fruit_lost(m), double_picks=len(w.double_picks),
        unsafe_commands=max(live.unsafe, live.unsafe_events), fuzz_messages=fuzz.sent if fuzz else 0,
        nodes_crashed_by_fuzz=len(crashed), start_s=t_start if t_start is not None else 0.0,
        end_s=live.sim_s if live.sim_s == live.sim_s else 0.0, progress_s=tuple(w.progress_s),
        faults=w.outcomes())
    detail = {"run": name, "seed": seed, "exit_code": proc.returncode, "log": str(out_log),
              "success_rate": h.get("success_rate"), "ripe_reachable": rec.ripe_reachable, "in_bin": rec.in_bin,
              "fruit_lost": rec.fruit_lost, "double_picks": w.double_picks, "unexpected_deaths": crashed,
              "deaths": w.deaths, "injected": injected, "fuzz_by_kind": dict(fuzz.fuzzer.sent) if fuzz else {},
              "sim_s": round(rec.end_s - rec.start_s, 1),
              "recovery_s": [None if o.moving_again_s is None else round(o.moving_again_s - o.t_s, 2)
                             for o in rec.faults]}
    return rec, detail


def _body(args: Any) -> dict[str, Any]:
    if not 1 <= args.seeds <= 20:
        raise BenchError(f"--seeds must be in [1, 20], got {args.seeds}")
    deal = args.deal_over or args.seeds
    if deal < args.seeds:
        raise BenchError(f"--deal-over must be at least --seeds ({args.seeds}), got {deal}")
    plans = [run_plan(args.seed, k, deal, args.plan_s) for k in range(args.seeds)]
    if "ROS_DOMAIN_ID" not in os.environ or not os.environ.get("PICKER_KEEP_DOMAIN"):
        from picker_eval.domain import claim_domain  # noqa: PLC0415

        os.environ["ROS_DOMAIN_ID"] = str(claim_domain(20, 100))  # held while this process lives
    live = Live()
    records, details = [], []
    try:
        for k, plan in enumerate(plans):
            rec, det = _harvest(live, args, k, args.seed + k, plan)
            records.append(rec)
            details.append(det)
    finally:
        live.close()
    res: dict[str, Any] = {"scenario": args.scenario, "aisle_length_m": args.aisle_length, "rtf_target": args.rtf,
                           "supervised": True, "fuzz_rate_hz": args.fuzz_rate, "plan_s": args.plan_s,
                           "faults_dealt_over_runs": deal}
    res.update(summarise(records))
    k = sum(r.in_bin for r in records)
    n = sum(r.ripe_reachable for r in records)
    res["success_k_n"] = [k, n]
    res["success_ci95"] = wilson(k, n).as_list() if n else None
    res["per_run"] = details
    return res


def main(argv: list[str] | None = None) -> int:
    p = parser("faults", __doc__ or "")
    p.add_argument("--seeds", type=int, default=1, help="harvest seeds SEED .. SEED+N-1 (default 1)")
    p.add_argument("--scenario", default="greenhouse_tomato")
    p.add_argument("--aisle-length", type=float, default=None, help="m of planted row (harvest.sh --aisle-length)")
    p.add_argument("--rtf", type=float, default=1.0)
    p.add_argument("--timeout", type=float, default=1200.0, help="wall seconds per harvest")
    p.add_argument("--plan-s", type=float, default=110.0,
                   help="sim seconds of harvest over which a run's faults are spread (default 110)")
    p.add_argument("--start-offset", type=float, default=5.0, help="sim s after the planner starts (default 5)")
    p.add_argument("--deal-over", type=int, default=None,
                   help="deal the batch's 15 signal faults over this many runs (default: --seeds)")
    p.add_argument("--fuzz-rate", type=float, default=30.0, help="fuzzed messages per wall second (0: none)")
    return run("faults", _body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())
