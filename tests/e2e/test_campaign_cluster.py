"""A campaign on a Dask scheduler and worker started as separate processes (`dask scheduler`, `dask worker`),
as on a cluster, with a real lab_box harvest: the worker is killed mid-run and restarted; the campaign
finishes, the lost run is rerun, results.jsonl holds it exactly once, and no node of the lost run lives on."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest
from picker_eval.campaign.jobs import expand
from picker_eval.campaign.run import run_campaign
from picker_eval.campaign.spec import build

ROOT = Path(__file__).resolve().parents[2]
DASK = str(Path(sys.executable).parent / "dask")

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES="0")
    with open(log, "ab") as f:
        return subprocess.Popen([DASK, *args], stdout=f, stderr=subprocess.STDOUT, env=env, cwd=ROOT,
                                start_new_session=True)


def _kill(p: subprocess.Popen[bytes]) -> None:
    try:
        os.killpg(p.pid, signal.SIGKILL)  # the worker and its nanny, as a machine that goes away
    except ProcessLookupError:
        pass
    p.wait(timeout=30)


def _processes_with_env(entry: str) -> list[int]:
    """Pids of live processes whose environment holds `entry` (every node of a run inherits PICKER_RUN)."""
    found = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if entry.encode() in (d / "environ").read_bytes().split(b"\0"):
                    found.append(int(d.name))
            except OSError:
                continue
    return found


def _wait_for(pred: Any, timeout: float) -> bool:
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.5)
    return bool(pred())


@pytest.mark.timeout(1500)
def test_a_worker_killed_mid_run_is_rerun_once_the_worker_is_back(tmp_path: Path) -> None:
    addr = f"tcp://127.0.0.1:{_free_port()}"
    worker_args = ["worker", addr, "--nworkers", "1", "--nthreads", "1", "--resources", "harvest=1",
                   "--no-dashboard"]
    procs = [_start(["scheduler", "--host", "127.0.0.1", "--port", addr.rsplit(":", 1)[1], "--no-dashboard"],
                    tmp_path / "scheduler.log")]
    try:
        procs.append(_start(worker_args, tmp_path / "worker1.log"))
        spec = build({"name": f"kill_{os.getpid()}", "base": {"scenario": "lab_box", "rtf": 1},
                      "matrix": {"controller": ["shi_p"]}, "seed": 7, "seeds": 1, "timeout": 600})
        lines: list[str] = []
        started = threading.Event()

        def log(msg: str) -> None:
            lines.append(msg)
            if " started on " in msg:
                started.set()

        out: dict[str, Any] = {}

        def client() -> None:
            try:
                out["doc"] = run_campaign(spec, root=ROOT, out=tmp_path / "c", scheduler=addr, log=log)
            except BaseException as exc:  # noqa: BLE001 - handed to the test thread
                out["error"] = exc

        th = threading.Thread(target=client, daemon=True)
        th.start()
        assert started.wait(300), "the run never started:\n" + "\n".join(lines)
        first = ROOT / "log" / f"{expand(spec)[0].run_name(spec.name, 1)}.campaign.log"
        # The harvest is under way once harvest.sh has printed its first line (its run, seed, domain).
        assert _wait_for(lambda: first.is_file() and "harvest.sh: run" in first.read_text(errors="replace"),
                         300), sorted(p.name for p in (ROOT / "log").glob(f"camp_{spec.name}*"))
        _kill(procs[1])
        assert _wait_for(lambda: any("failed on" in ln for ln in lines), 120), "\n".join(lines)
        procs.append(_start(worker_args, tmp_path / "worker2.log"))
        th.join(timeout=1300)
        assert not th.is_alive(), "the campaign did not finish:\n" + "\n".join(lines[-20:])
        assert "error" not in out, out.get("error")
        doc = out["doc"]
        recs = [json.loads(x) for x in (tmp_path / "c" / spec.name / "results.jsonl").read_text().splitlines()]
        assert len(recs) == 1 and doc["runs"] == 1
        (rec,) = recs
        assert rec["status"] == "ok", rec.get("reason")
        assert [a["status"] for a in rec["attempts"]] == ["failed", "ok"]
        assert "worker lost" in rec["attempts"][0]["reason"]
        assert doc["runs_completed"] == 1 and doc["cells"][0]["runs_completed"] == 1
        assert (tmp_path / "c" / spec.name / rec["metrics"]).is_file()
        assert rec["figures"]["fruits_ripe_reachable"] > 0
        lost_run = rec["attempts"][0]["harvest_run"] or expand(spec)[0].run_name(spec.name, 1)
        assert _processes_with_env(f"PICKER_RUN={lost_run}") == []
    finally:
        for p in reversed(procs):
            _kill(p)
