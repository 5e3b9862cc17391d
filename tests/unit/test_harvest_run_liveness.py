"""harvest_run's node watch: a node that exited is dead even while it is a zombie (its parent, e.g. a
container init that never reaps, has not collected it). CI once waited out a 170 s test timeout on one."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from picker_eval.harvest_run import _alive_nodes, _pid_alive

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")


def _state(pid: int) -> str:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]


def test_an_exited_unreaped_node_is_dead_and_a_running_one_alive(tmp_path: Path) -> None:
    exited = subprocess.Popen([sys.executable, "-c", "pass"])  # not waited for: stays a zombie
    running = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        t0 = time.monotonic()
        while _state(exited.pid) != "Z" and time.monotonic() - t0 < 10.0:
            time.sleep(0.02)
        assert _state(exited.pid) == "Z"
        os.kill(exited.pid, 0)  # signal 0 still reaches it
        assert not _pid_alive(exited.pid) and _pid_alive(running.pid)
        (tmp_path / "chassis_planner.pid").write_text(f"{exited.pid}\n")
        (tmp_path / "sim_bridge.pid").write_text(f"{running.pid}\n")
        (tmp_path / "gripper.pid").write_text("not a pid\n")
        assert _alive_nodes(tmp_path) == {"chassis_planner": False, "gripper": False, "sim_bridge": True}
    finally:
        running.kill()
        running.wait()
        exited.wait()
