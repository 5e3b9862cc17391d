"""Run one command for a campaign worker and make sure it dies with the worker or at its deadline.

    python -m picker_eval.campaign.runner --parent PID --deadline S --log FILE [--stop-run RUN] -- CMD...

The command (scripts/harvest.sh or a benchmark) runs in its own session and process group, with its output in
FILE. This process watches three things twice a second: the command exiting (its code is the result), the
deadline passing (exit code 124), and its parent, the Dask worker, going away (the worker killed or lost:
exit code 137); in the last two cases it stops the command's process group (SIGTERM, which harvest.sh turns
into stopping its nodes; SIGKILL 30 s later) and then `scripts/stop_all.sh --run RUN` for nodes that
outlived it. A harvest therefore never runs on after the worker that started it: its rerun elsewhere does not
share the machine with a ghost. Prints one JSON line: exit_code, reason (null when the command exited by
itself), wall_s.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

POLL_S = 0.5
GRACE_S = 30.0  # SIGTERM to SIGKILL: harvest.sh's own stop_all.sh takes up to ~15 s per signal step
EXIT_DEADLINE = 124
EXIT_ORPHANED = 137


def _signal_group(pgid: int, sig: int) -> None:
    try:
        os.killpg(pgid, sig)
    except ProcessLookupError:
        pass


def stop(proc: subprocess.Popen[bytes], stop_run: str | None, root: Path) -> None:
    """SIGTERM the command's group, SIGKILL after GRACE_S, then stop the run's setsid'd nodes (bounded)."""
    _signal_group(proc.pid, signal.SIGTERM)
    try:
        proc.wait(timeout=GRACE_S)
    except subprocess.TimeoutExpired:
        _signal_group(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10.0)
    _signal_group(proc.pid, signal.SIGKILL)  # anything left in the group (e.g. evaluate.sh's python)
    if stop_run:
        try:
            subprocess.run([str(root / "scripts" / "stop_all.sh"), "--run", stop_run], cwd=root, timeout=120,
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        except (OSError, subprocess.TimeoutExpired):
            pass


def supervise(cmd: list[str], parent: int, deadline_s: float, log: Path, root: Path,
              stop_run: str | None) -> dict[str, object]:
    t0 = time.monotonic()
    log.parent.mkdir(parents=True, exist_ok=True)
    with open(log, "ab") as out:
        proc = subprocess.Popen(cmd, cwd=root, stdout=out, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                start_new_session=True)
    stopping: list[str] = []

    def on_signal(signum: int, _frame: object) -> None:
        stopping.append(f"runner got signal {signum}")

    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    reason: str | None = None
    code: int
    while True:
        rc = proc.poll()
        if rc is not None:
            code = rc
            break
        if stopping:
            reason, code = stopping[0], 130
        elif os.getppid() != parent:
            reason, code = "worker process exited while the run was going", EXIT_ORPHANED
        elif time.monotonic() - t0 > deadline_s:
            reason, code = f"deadline of {deadline_s:.0f} s wall passed", EXIT_DEADLINE
        else:
            time.sleep(POLL_S)
            continue
        stop(proc, stop_run, root)
        break
    return {"exit_code": code, "reason": reason, "wall_s": round(time.monotonic() - t0, 1)}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="picker_eval.campaign.runner")
    p.add_argument("--parent", type=int, required=True, help="pid whose exit stops the command")
    p.add_argument("--deadline", type=float, required=True, help="wall seconds before the command is stopped")
    p.add_argument("--log", type=Path, required=True, help="file for the command's stdout and stderr")
    p.add_argument("--root", type=Path, default=Path.cwd(), help="working directory (the checkout)")
    p.add_argument("--stop-run", default=None, help="harvest run whose nodes stop_all.sh stops after a kill")
    p.add_argument("cmd", nargs=argparse.REMAINDER)
    args = p.parse_args(argv)
    cmd = args.cmd[1:] if args.cmd[:1] == ["--"] else args.cmd
    if not cmd:
        p.error("no command after --")
    res = supervise(cmd, args.parent, args.deadline, args.log, args.root, args.stop_run)
    try:
        print(json.dumps(res), flush=True)
    except BrokenPipeError:  # the worker that would read it is gone
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
