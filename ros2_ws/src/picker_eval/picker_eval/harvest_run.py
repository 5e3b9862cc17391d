"""Drive one harvest run from the terminal: wait for the graph, start the planner, show progress, finish.

Used by scripts/harvest.sh (not a node of the graph). Progress comes from `planner/status` (the planner's
own bookkeeping) and, for the terminal display only, from `sim/events` (fruit in the bin) and `diagnostics`
(achieved RTF). Exit codes: 0 the run completed, 1 it failed or timed out, 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path
from typing import Any

DONE_STATES = {"done", "finished", "complete", "completed"}


def _proc_stat(pid: int) -> list[str] | None:
    """/proc/PID/stat after "pid (comm)": [state, ppid, ...] (utime and stime at 11 and 12); None if unread."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except (OSError, IndexError):
        return None


def _pid_alive(pid: int) -> bool:
    """Running (a zombie is not: a node that exited stays one until its parent, which may be a subreaper
    that never reaps, collects it, and signal 0 still reaches it)."""
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    fields = _proc_stat(pid)
    return fields is None or fields[0] not in ("Z", "X")  # no /proc (not Linux): signal 0 is all there is


def _alive_nodes(logdir: Path) -> dict[str, bool]:
    out = {}
    for pid_file in sorted(logdir.glob("*.pid")):
        try:
            out[pid_file.stem] = _pid_alive(int(pid_file.read_text().strip()))
        except (OSError, ValueError):
            out[pid_file.stem] = False
    return out


def process_stats(logdir: Path) -> dict[str, dict[str, float]]:
    """Peak resident memory (VmHWM, MiB) and CPU time (s) of each node process of the run, from /proc."""
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[str, dict[str, float]] = {}
    for pid_file in sorted(logdir.glob("*.pid")):
        try:
            pid = int(pid_file.read_text().strip())
            status = Path(f"/proc/{pid}/status").read_text()
        except (OSError, ValueError):
            continue
        fields = _proc_stat(pid)
        if fields is None:
            continue
        hwm_kb = next((int(line.split()[1]) for line in status.splitlines() if line.startswith("VmHWM:")), 0)
        out[pid_file.stem] = {
            "peak_rss_mib": round(hwm_kb / 1024.0, 1),
            "cpu_s": round((int(fields[11]) + int(fields[12])) / tick, 1),
        }
    return out


def _tail(path: Path, n: int = 5) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return ""


def print_summary(metrics_path: Path, run_summary: Path | None = None) -> int:
    try:
        m = json.loads(metrics_path.read_text())
    except (OSError, ValueError) as exc:
        print(f"harvest: no report metrics ({exc})", file=sys.stderr)
        return 1
    h = m.get("harvest", m)

    def g(k: str, fmt: str = "{}") -> str:
        v = h.get(k)
        return "n/a" if v is None else fmt.format(v)

    print("harvest summary:")
    print(f"  success rate      {g('success_rate', '{:.3f}')}  ({g('picked')} picked of "
          f"{g('fruits_ripe_reachable')} ripe reachable)")
    print(f"  mean cycle        {g('mean_cycle_s', '{:.2f}')} s per picked fruit (sim time, incl. driving)")
    print(f"  unripe picked     {g('unripe_picked')}")
    print(f"  failures          {json.dumps(h.get('failed_by_reason', {}))}")
    missed = m.get("missed") or {}
    if missed.get("available") and missed.get("by_reason"):
        print(f"  missed, why       {json.dumps(missed['by_reason'])}")
    procs: dict[str, dict[str, float]] = {}
    perception: dict[str, dict[str, float]] = {}
    if run_summary is not None:
        try:
            run = json.loads(run_summary.read_text())
            procs, perception = run.get("processes") or {}, run.get("perception") or {}
        except (OSError, ValueError):
            pass  # the summary is optional here: the metrics above are the report
    for n, st in sorted(perception.items()):
        if st.get("frames"):
            print(f"  {n + ' per frame':17s} {st['median_ms']:.0f} ms median, {st['p90_ms']:.0f} ms p90 "
                  f"({st['frames']:.0f} frames)")
    if procs:
        print("  peak memory (MiB) " + ", ".join(f"{n} {p['peak_rss_mib']:.0f}" for n, p in sorted(procs.items())))
        print("  CPU time (s)      " + ", ".join(f"{n} {p['cpu_s']:.0f}" for n, p in sorted(procs.items())))
    return 0


def monitor(args: argparse.Namespace) -> int:
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from picker_common import qos
    from picker_interfaces.action import Pick
    from picker_interfaces.msg import Event
    from rclpy.action import ActionClient
    from std_msgs.msg import String
    from std_srvs.srv import Trigger

    rclpy.init()
    node = rclpy.create_node("harvest_run")
    status: dict[str, Any] = {}
    counts = {"in_bin": 0, "dropped": 0}
    rtf = [float("nan")]
    sim_time = [float("nan")]
    perception: dict[str, dict[str, float]] = {}

    def on_status(msg: String) -> None:
        try:
            status.update(json.loads(msg.data))
        except ValueError:
            status["phase"] = msg.data

    def on_event(ev: Event) -> None:
        if ev.kind == "fruit_in_bin":
            counts["in_bin"] += 1
        elif ev.kind == "fruit_dropped":
            counts["dropped"] += 1

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            if st.name.endswith(": processing"):  # picker_common.processing: per-frame perception cost
                try:
                    perception[st.hardware_id] = {kv.key: float(kv.value) for kv in st.values}
                except ValueError:
                    pass
                continue
            for kv in st.values:
                target = {"rtf_achieved": rtf, "sim_time_s": sim_time}.get(kv.key)
                if target is not None:
                    try:
                        target[0] = float(kv.value)
                    except ValueError:
                        pass

    node.create_subscription(String, "planner/status", on_status, qos.STATE)
    node.create_subscription(Event, "sim/events", on_event, qos.STATE)
    node.create_subscription(DiagnosticArray, "diagnostics", on_diag, qos.STATE)
    start = node.create_client(Trigger, "planner/start")
    pick = ActionClient(node, Pick, "arm/pick")
    logdir = Path(args.logdir)
    t0 = time.monotonic()
    code = 1
    tty = sys.stdout.isatty()
    try:
        # 1. Graph up: planner service, arm action server, a /clock-driven planner status.
        while not (start.service_is_ready() and pick.server_is_ready()):
            rclpy.spin_once(node, timeout_sec=0.1)
            dead = [n for n, ok in _alive_nodes(logdir).items() if not ok]
            if dead:
                raise RuntimeError(f"node {dead[0]} exited during start-up:\n{_tail(logdir / (dead[0] + '.log'))}")
            if time.monotonic() - t0 > 120:
                raise RuntimeError("graph not up after 120 s (planner/start or arm/pick missing)")
        print(f"harvest: graph up after {time.monotonic() - t0:.1f} s, starting the planner", flush=True)
        # The planner's own action client may match the arm server a moment after ours: retry briefly.
        for attempt in range(60):
            fut = start.call_async(Trigger.Request())
            t_call = time.monotonic()
            while not fut.done():  # bounded: a node that dies after offering the service never answers
                rclpy.spin_once(node, timeout_sec=0.1)
                dead = [n for n, ok in _alive_nodes(logdir).items() if not ok]
                if dead:
                    raise RuntimeError(f"node {dead[0]} exited during start-up:\n{_tail(logdir / (dead[0] + '.log'))}")
                if time.monotonic() - t_call > 10.0:
                    raise RuntimeError("planner/start did not answer within 10 s")
            if fut.result().success:
                break
            if attempt == 59 or "not available" not in fut.result().message:
                raise RuntimeError(f"planner/start refused: {fut.result().message}")
            t_retry = time.monotonic()
            while time.monotonic() - t_retry < 0.5:
                rclpy.spin_once(node, timeout_sec=0.1)
        t_start = time.monotonic()
        last_print = 0.0
        stopped_since: float | None = None
        while True:
            rclpy.spin_once(node, timeout_sec=0.1)
            now = time.monotonic()
            state = str(status.get("phase", "")).lower()
            if now - last_print > (0.5 if tty else 10.0):
                last_print = now
                line = (f"[{now - t_start:6.0f} s wall | sim {sim_time[0]:7.1f} s | rtf {rtf[0]:.2f}] "
                        f"{state or '?':7s} picked {status.get('picked', '?')} "
                        f"(in bin {counts['in_bin']}) attempted {status.get('attempts', '?')} "
                        f"remaining {status.get('pending_ripe', '?')} failed {status.get('failed', '?')}")
                print(("\r" + line + "   ") if tty else line, end="" if tty else "\n", flush=True)
            if state in DONE_STATES:
                print(f"\nharvest: run completed in {now - t_start:.0f} s wall", flush=True)
                code = 0
                break
            stopped_since = (stopped_since or now) if state == "stopped" else None
            if stopped_since is not None and now - stopped_since > 15.0:
                print(f"\nharvest: planner stopped: {status.get('message', '')}", file=sys.stderr)
                break
            dead = [n for n, ok in _alive_nodes(logdir).items() if not ok]
            if dead:
                print(f"\nharvest: node {dead[0]} died:\n{_tail(logdir / (dead[0] + '.log'))}", file=sys.stderr)
                break
            if now - t_start > args.timeout:
                print(f"\nharvest: timed out after {args.timeout:.0f} s wall", file=sys.stderr)
                break
    except RuntimeError as exc:
        print(f"harvest: {exc}", file=sys.stderr)
    except KeyboardInterrupt:
        code = 130
    finally:
        if args.summary:
            summary = {"status": status, "events": counts, "rtf": rtf[0], "sim_time_s": sim_time[0],
                       "wall_s": time.monotonic() - t0, "processes": process_stats(logdir),
                       "perception": perception}
            Path(args.summary).write_text(json.dumps(summary) + "\n")
        node.destroy_node()
        rclpy.try_shutdown()
    return code


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="harvest_run")
    p.add_argument("--run", required=True)
    p.add_argument("--logdir", default="")
    p.add_argument("--timeout", type=float, default=840.0, help="wall seconds for the harvest")
    p.add_argument("--summary", default="")
    p.add_argument("--print-summary", type=Path, default=None)
    args = p.parse_args(argv)
    if args.print_summary is not None:
        return print_summary(args.print_summary, Path(args.logdir) / "summary.json" if args.logdir else None)
    return monitor(args)


if __name__ == "__main__":
    raise SystemExit(main())
