"""Helpers for tests that start real ROS 2 node processes (imported by tests/graph and tests/e2e conftest).

- `claim_domain()` holds an exclusive lock on a free ROS_DOMAIN_ID for this test session, so concurrent
  test runs on one machine never see each other.
- `NodeProcess` starts a real process (own process group, output to a log file) and stops it with SIGINT,
  escalating to SIGTERM/SIGKILL.
- `wait_for(predicate, timeout, node=...)` spins an rclpy node until the predicate holds: never a bare sleep.
"""

from __future__ import annotations

import fcntl
import os
import random
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
_domain_lock = None


def claim_domain(lo: int = 120, hi: int = 220) -> int:
    """Lock and return a free ROS_DOMAIN_ID in [lo, hi)."""
    global _domain_lock
    ids = list(range(lo, hi))
    random.Random(os.getpid()).shuffle(ids)
    for d in ids:
        f = open(f"/tmp/picker_ros_domain_{d}.lock", "w")  # noqa: SIM115 - held for the session
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            f.close()
            continue
        _domain_lock = f
        return d
    raise RuntimeError(f"no free ROS_DOMAIN_ID in [{lo}, {hi})")


def ros_env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(ROOT / "config" / "fastdds.xml"))
    env["PYTHONUNBUFFERED"] = "1"
    env["RCUTILS_COLORIZED_OUTPUT"] = "0"
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    return env


def executable(package: str, name: str) -> str:
    """Path of a package's console script, as `ros2 run PKG EXE` finds it."""
    from ament_index_python.packages import get_package_prefix

    path = Path(get_package_prefix(package)) / "lib" / package / name
    if not path.exists():
        raise FileNotFoundError(f"no executable {name!r} in package {package!r} ({path})")
    return str(path)


class NodeProcess:
    def __init__(self, cmd: Sequence[str], env: dict[str, str], log_path: Path) -> None:
        self.cmd = list(cmd)
        self.log_path = log_path
        log_path.parent.mkdir(parents=True, exist_ok=True)
        self._log = open(log_path, "wb")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(self.cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, start_new_session=True)

    @classmethod
    def node(cls, package: str, name: str, *ros_args: str, env: dict[str, str], log_dir: Path) -> NodeProcess:
        cmd = [executable(package, name)]
        if ros_args:
            cmd += ["--ros-args", *ros_args]
        return cls(cmd, env, log_dir / f"{name}.log")

    @classmethod
    def script(cls, path: Path, *args: str, env: dict[str, str], log_dir: Path) -> NodeProcess:
        return cls([sys.executable, str(path), *args], env, log_dir / f"{path.stem}.log")

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        self._log.flush()
        return self.log_path.read_text(errors="replace")

    def wait(self, timeout: float) -> int:
        return self.proc.wait(timeout=timeout)

    def stop(self, timeout: float = 10.0) -> int | None:
        if self.proc.poll() is None:
            for sig, t in ((signal.SIGINT, timeout), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
                try:
                    os.killpg(self.proc.pid, sig)
                except ProcessLookupError:
                    break
                try:
                    self.proc.wait(timeout=t)
                    break
                except subprocess.TimeoutExpired:
                    continue
        self._log.close()
        return self.proc.returncode


def wait_for(predicate: Callable[[], bool], timeout: float, node=None, what: str = "condition",  # noqa: ANN001
             poll_s: float = 0.02) -> None:
    """Spin `node` (if given) until predicate() is true; AssertionError naming `what` after `timeout` s."""
    import rclpy

    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout:.1f} s waiting for {what}")
        if node is not None:
            rclpy.spin_once(node, timeout_sec=poll_s)
        else:
            time.sleep(poll_s)
