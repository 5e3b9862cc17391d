"""The campaign runner: a job's command keeps its exit code, and dies at its deadline or with its worker."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

RUNNER = [sys.executable, "-m", "picker_eval.campaign.runner"]


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] not in ("Z", "X")
    except OSError:
        return False


def _wait_for(pred, timeout: float) -> bool:  # noqa: ANN001
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        if pred():
            return True
        time.sleep(0.1)
    return pred()


def _run(tmp_path: Path, deadline: float, *cmd: str) -> dict[str, object]:
    out = subprocess.run([*RUNNER, "--parent", str(os.getpid()), "--deadline", str(deadline), "--log",
                          str(tmp_path / "job.log"), "--root", str(tmp_path), "--", *cmd],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_the_command_exit_code_and_output_are_kept(tmp_path: Path) -> None:
    res = _run(tmp_path, 60, "sh", "-c", "echo first line; exit 3")
    assert res["exit_code"] == 3 and res["reason"] is None
    assert (tmp_path / "job.log").read_text() == "first line\n"


def test_a_command_past_its_deadline_is_stopped_with_its_group(tmp_path: Path) -> None:
    pidfile = tmp_path / "child.pid"
    t0 = time.monotonic()
    res = _run(tmp_path, 1.0, "sh", "-c", f"sleep 60 & echo $! > {pidfile}; wait")
    assert res["exit_code"] == 124 and "deadline of 1 s" in str(res["reason"])
    assert time.monotonic() - t0 < 30
    assert not _alive(int(pidfile.read_text()))  # the background child of the command died too


def test_the_command_dies_when_its_parent_worker_does(tmp_path: Path) -> None:
    pidfile = tmp_path / "child.pid"
    # A stand-in worker: starts the runner (in its own session, as task.py does), then waits to be killed.
    worker = subprocess.Popen([sys.executable, "-c", (
        "import os, subprocess, sys, time\n"
        f"subprocess.Popen({RUNNER!r} + ['--parent', str(os.getpid()), '--deadline', '600', '--log', "
        f"{str(tmp_path / 'job.log')!r}, '--', 'sh', '-c', 'echo $$ > {pidfile}; exec sleep 120'], "
        "start_new_session=True, stdout=subprocess.DEVNULL)\n"
        "time.sleep(120)\n")])
    try:
        assert _wait_for(lambda: pidfile.is_file() and pidfile.read_text().strip(), 30), "command never started"
        child = int(pidfile.read_text())
        assert _alive(child)
        os.kill(worker.pid, signal.SIGKILL)
        worker.wait(timeout=10)
        assert _wait_for(lambda: not _alive(child), 20), "the command outlived its worker"
    finally:
        if worker.poll() is None:
            worker.kill()
        if pidfile.is_file() and pidfile.read_text().strip() and _alive(int(pidfile.read_text())):
            os.kill(int(pidfile.read_text()), signal.SIGKILL)  # a failed check leaves no sleeper behind
