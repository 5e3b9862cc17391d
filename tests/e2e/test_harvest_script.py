"""End to end through the user's entry point: scripts/harvest.sh on a short seeded scenario."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
from rosgraph import claim_domain, ros_env  # noqa: E402

pytestmark = [pytest.mark.e2e, pytest.mark.slow]


def _pids_alive(run_dir: Path) -> list[int]:
    alive = []
    for f in run_dir.glob("*.pid"):
        try:
            pid = int(f.read_text())
            os.kill(pid, 0)
            alive.append(pid)
        except (OSError, ValueError):
            pass
    return alive


def _processes_with_env(entry: str) -> list[int]:
    """Pids of live processes whose environment holds `entry` (every node of a run inherits PICKER_RUN)."""
    found = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if entry.encode() in (d / "environ").read_bytes().split(b"\0"):
                found.append(int(d.name))
        except OSError:
            continue
    return found


def _log_tails(run: str, lines: int = 15) -> str:
    """The last lines of every node log of the run: what a failed assertion should show."""
    out = []
    for f in sorted((ROOT / "log" / run).glob("*.log")):
        out.append(f"--- {f.name}\n" + "\n".join(f.read_text(errors="replace").splitlines()[-lines:]))
    return "\n".join(out)


def test_harvest_sh_short_run_records_and_reports(tmp_path: Path) -> None:
    run = f"e2e_{os.getpid()}"
    env = ros_env(claim_domain(221, 232))
    env["PICKER_KEEP_DOMAIN"] = "1"
    # Arrangement 1 (zig-zag): the straight row (0) is seen end-on by the forward-looking pair and is the
    # benchmark's hard case (some runs detect none of it), not a pipeline check. Real time (--rtf 1): free-run
    # on a fast machine lets the simulator outrun the controllers (more sim seconds per fruit, drive timeouts).
    cmd = [str(ROOT / "scripts" / "harvest.sh"), "--scenario", "lab_hanger", "--seed", "3", "--rtf", "1",
           "--set", "arrangement=1", "--run", run, "--timeout", "420",
           "--param", "chassis_planner:late_array_timeout_s=14.0", "--param", "arm_servo:gains=k_waist=0.8"]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)
    out = proc.stdout + proc.stderr
    assert proc.returncode == 0, out[-4000:]
    bag = ROOT / "bags" / run
    assert (bag / "metadata.yaml").is_file(), out[-2000:]
    assert list(bag.glob("*.mcap")), "no .mcap in the bag"
    report = bag / "report"
    assert (report / "report.html").is_file()
    metrics = json.loads((report / "metrics.json").read_text())
    h = metrics.get("harvest", metrics)
    assert h["unripe_picked"] == 0
    # The pipeline ran a real pick cycle (quality figures are the harvest benchmark's job).
    why = f"{h}\n{proc.stdout[-1500:]}\n{_log_tails(run)}"
    assert h["attempted"] >= 1, why
    assert h["fruits_ripe_reachable"] >= 1, why
    assert 0.0 <= h["success_rate"] <= 1.0
    assert h["picked"] == round(h["success_rate"] * h["fruits_ripe_reachable"]), why
    assert "harvest summary:" in proc.stdout
    # Peak memory and CPU per node process, read from /proc before the graph was stopped.
    procs = json.loads((ROOT / "log" / run / "summary.json").read_text())["processes"]
    assert {"sim_bridge", "stereo_ripeness", "arm_servo", "chassis_planner", "gripper"} <= set(procs), procs
    assert all(p["peak_rss_mib"] > 20.0 and p["cpu_s"] > 0.0 for p in procs.values()), procs
    assert "peak memory (MiB)" in proc.stdout
    # Every process the run started is gone, and the pid files with them.
    assert _pids_alive(ROOT / "log" / run) == []
    assert _processes_with_env(f"PICKER_RUN={run}") == []


@pytest.mark.timeout(180)
def test_harvest_sh_names_an_unknown_node_parameter_and_stops_everything() -> None:
    run = f"e2e_bad_{os.getpid()}"
    env = ros_env(claim_domain(221, 232))
    env["PICKER_KEEP_DOMAIN"] = "1"
    cmd = [str(ROOT / "scripts" / "harvest.sh"), "--scenario", "lab_hanger", "--seed", "3", "--no-record",
           "--run", run, "--timeout", "60", "--param", "chassis_planner:survey_lift=[0.5]"]
    proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=170)
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0, out[-3000:]
    assert "'survey_lift': not a parameter of node 'chassis_planner'" in out, out[-3000:]
    assert _pids_alive(ROOT / "log" / run) == []
    assert _processes_with_env(f"PICKER_RUN={run}") == []
    bad = subprocess.run([*cmd[:-2], "--param", "no_such_node:x=1"], cwd=ROOT, env=env, capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "--param needs NODE:NAME=VALUE" in bad.stderr, bad.stderr
