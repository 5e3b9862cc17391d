"""The worker side of a campaign: run one job exactly as the scripts run it and return what it produced.

`run_job(payload)` runs inside a Dask worker (one at a time per worker: resource `harvest=1`). A harvest is
`scripts/harvest.sh ARGS --run NAME` of the worker's own checkout (its $PICKER_ROOT, else the client's
root), which claims its own free ROS_DOMAIN_ID for its lifetime, records the bag and evaluates it; a
benchmark is `python -m picker_eval.bench.MODULE --json`. Either runs under picker_eval.campaign.runner (its
own process group, stopped with the worker or at the deadline). The result is plain data: status ("ok" or
"failed") with its reason, exit code, host and worker, the domain harvest.sh used, the run's metrics.json and
summary.json (or the benchmark's JSON), and where the bag stays on the worker's disk.
`list_files` / `read_chunk` let the client copy a bag from the worker that holds it (`--collect-bags`).
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

EVENT_TOPIC = "picker-campaign"
CHUNK_BYTES = 8 * 1024 * 1024
# harvest.sh exit codes: 0 completed, 1 failed or timed out, 2 bad arguments (a rerun cannot help), 130
# interrupted; the runner adds 124 (deadline) and 137 (its worker died).
EXIT_REASONS = {1: "harvest failed or timed out", 2: "bad arguments", 124: "deadline passed",
                130: "interrupted", 137: "worker lost"}


def _worker() -> Any:
    try:
        from distributed import get_worker

        return get_worker()
    except (ImportError, ValueError):
        return None  # called outside a worker (tests, a local fallback)


def _announce(payload: dict[str, Any], host: str) -> str:
    """Tell the client the job started here (its deadline counts from now); returns the worker address."""
    w = _worker()
    addr = getattr(w, "address", "") or ""
    if w is not None:
        w.log_event(EVENT_TOPIC, {"event": "start", "key": payload.get("key_token"), "run_id": payload["run_id"],
                                  "worker": addr, "host": host, "pid": os.getpid(), "t": time.time()})
    return addr


def _code_version(root: Path) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() or None


def _root(payload: dict[str, Any]) -> Path:
    """The checkout this worker runs: its own $PICKER_ROOT (set by scripts/env.sh), else the client's."""
    return Path(os.environ.get("PICKER_ROOT") or payload["root"])


def _free_name(root: Path, name: str) -> str:
    """`name`, or name_rK when a rerun of the same attempt (the scheduler's own, after a lost worker) finds
    the directories of the lost one."""
    k, cand = 1, name
    while (root / "bags" / cand).exists() or (root / "log" / cand).exists():
        k += 1
        cand = f"{name}_r{k}"
    return cand


def _supervised(cmd: list[str], payload: dict[str, Any], root: Path, log: Path, stop_run: str | None
                ) -> dict[str, Any]:
    env = dict(os.environ)
    env.pop("PICKER_KEEP_DOMAIN", None)  # harvest.sh claims its own free domain
    env.pop("ROS_DOMAIN_ID", None)
    runner = [sys.executable, "-m", "picker_eval.campaign.runner", "--parent", str(os.getpid()),
              "--deadline", f"{payload['deadline_s']:g}", "--log", str(log), "--root", str(root)]
    if stop_run:
        runner += ["--stop-run", stop_run]
    proc = subprocess.run([*runner, "--", *cmd], cwd=root, env=env, capture_output=True, text=True,
                          timeout=payload["deadline_s"] + 180, start_new_session=True)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    if proc.returncode != 0 or not lines:
        return {"exit_code": -1, "reason": f"runner failed: {(proc.stderr.strip().splitlines() or ['?'])[-1]}"}
    return dict(json.loads(lines[-1]))


def _tail(path: Path, n: int = 3) -> str:
    try:
        lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return " | ".join(lines[-n:])[-400:]


def _load(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def _reason(res: dict[str, Any], ok: bool, log: Path, missing: str) -> str | None:
    if ok:
        return None
    code = int(res.get("exit_code", -1))
    why = res.get("reason") or EXIT_REASONS.get(code, "failed")
    if code == 0:
        why = missing
    tail = _tail(log)
    return f"exit {code}: {why}" + (f" ({tail})" if tail else "")


def run_harvest(payload: dict[str, Any]) -> dict[str, Any]:
    host = socket.gethostname()
    worker = _announce(payload, host)
    root = _root(payload)
    name = _free_name(root, payload["name"])
    log = root / "log" / f"{name}.campaign.log"
    cmd = [str(root / "scripts" / "harvest.sh"), *payload["argv"], "--run", name]
    t0 = time.time()
    res = _supervised(cmd, payload, root, log, stop_run=name)
    bag = root / "bags" / name
    metrics = _load(bag / "report" / "metrics.json")
    summary = _load(root / "log" / name / "summary.json")
    ok = res.get("exit_code") == 0 and isinstance(metrics, dict)
    first = ""
    try:
        first = log.read_text(errors="replace").split("\n", 1)[0]
    except OSError:
        pass
    domain = re.search(r"\bdomain (\d+)\)", first)
    return {
        "kind": "harvest", "run_id": payload["run_id"], "status": "ok" if ok else "failed",
        "reason": _reason(res, ok, log, "no report (bag not evaluated)"),
        "exit_code": res.get("exit_code"), "retryable": res.get("exit_code") != 2,
        "host": host, "worker": worker, "pid": os.getpid(), "root": str(root), "code": _code_version(root),
        "harvest_run": name, "domain": int(domain.group(1)) if domain else None,
        "bag": {"host": host, "path": str(bag)} if bag.is_dir() else None, "log": str(log),
        "started": t0, "wall_s": res.get("wall_s"), "metrics": metrics, "summary": summary,
    }


def run_bench(payload: dict[str, Any]) -> dict[str, Any]:
    host = socket.gethostname()
    worker = _announce(payload, host)
    root = _root(payload)
    out_dir = root / "results" / payload["key"]
    log = root / "log" / f"{payload['name']}.campaign.log"
    cmd = [sys.executable, "-m", f"picker_eval.bench.{payload['module']}", "--json", "--out", str(out_dir),
           *payload["argv"]]
    t0 = time.time()
    res = _supervised(cmd, payload, root, log, stop_run=None)
    result = None
    try:
        lines = [ln for ln in log.read_text(errors="replace").splitlines() if ln.strip().startswith("{")]
        result = json.loads(lines[-1]) if lines else None
    except (OSError, ValueError):
        result = None
    ok = res.get("exit_code") == 0 and isinstance(result, dict)
    return {
        "kind": "bench", "run_id": payload["run_id"], "status": "ok" if ok else "failed",
        "reason": _reason(res, ok, log, "no JSON result line"), "exit_code": res.get("exit_code"),
        "retryable": res.get("exit_code") != 2, "host": host, "worker": worker, "pid": os.getpid(),
        "root": str(root), "code": _code_version(root), "log": str(log), "started": t0,
        "wall_s": res.get("wall_s"), "result": result,
    }


def run_job(payload: dict[str, Any]) -> dict[str, Any]:
    """Run one campaign job on this worker (see the module docstring); never raises for a failed run."""
    if payload["kind"] == "harvest":
        return run_harvest(payload)
    if payload["kind"] == "bench":
        return run_bench(payload)
    raise ValueError(f"unknown job kind {payload['kind']!r}")


def list_files(directory: str) -> list[tuple[str, int]]:
    """(path relative to `directory`, size) of every file under it, on the worker that holds it."""
    base = Path(directory)
    return sorted((str(p.relative_to(base)), p.stat().st_size) for p in base.rglob("*") if p.is_file())


def read_chunk(path: str, offset: int, size: int = CHUNK_BYTES) -> bytes:
    with open(path, "rb") as f:
        f.seek(offset)
        return f.read(size)
