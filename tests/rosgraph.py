"""Helpers for tests that start real ROS 2 node processes (imported by tests/graph and tests/e2e conftest).

- `claim_domain()` holds an exclusive lock on a free ROS_DOMAIN_ID for this test session
  (picker_eval.domain, the same locks scripts/lib/domain.sh takes), so concurrent test runs and scripts on
  one machine never see each other.
- `NodeProcess` starts a real process (own process group, output to a log file) and stops it with SIGINT,
  escalating to SIGTERM/SIGKILL.
- `wait_for(predicate, timeout, node=...)` spins an rclpy node until the predicate holds: never a bare sleep.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from picker_eval import domain as _domain

ROOT = Path(__file__).resolve().parents[1]


def claim_domain(lo: int = 120, hi: int = 220) -> int:
    """Lock and return a free ROS_DOMAIN_ID in [lo, hi), held until the test process exits."""
    return _domain.claim_domain(lo, hi)


def ros_env(domain: int) -> dict[str, str]:
    """The environment for node processes of a test on `domain` (picker_eval.domain.ros_env)."""
    return _domain.ros_env(domain)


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
