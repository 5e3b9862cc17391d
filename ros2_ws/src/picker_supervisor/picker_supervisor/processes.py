"""Child processes of the supervisor (no rclpy): start, reap, signal, stop with escalation.

Each child runs in a session (process group) of its own, as scripts/start_node.sh starts nodes, so a signal
to the group reaches everything it started and nothing else; its output is appended to its log file under
one header line per start. `stop_all` sends SIGINT to every group, SIGTERM after `timeout_s`, SIGKILL after
as long again (launch's shutdown escalation), and reaps them all.
"""

from __future__ import annotations

import datetime as dt
import os
import signal
import subprocess
import time
from collections.abc import Iterable, Sequence
from pathlib import Path

REAP_POLL_S = 0.05


class ChildProcess:
    def __init__(self, name: str, cmd: Sequence[str], log_path: Path, cwd: Path, note: str = "") -> None:
        self.name = name
        log_path.parent.mkdir(parents=True, exist_ok=True)
        with open(log_path, "ab") as log:
            stamp = dt.datetime.now().isoformat(timespec="seconds")
            log.write(f"[supervisor {stamp}] start {name}{': ' + note if note else ''}\n".encode())
            log.flush()
            self.proc = subprocess.Popen(list(cmd), stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                         cwd=cwd, start_new_session=True)
        self.pid = self.proc.pid

    def poll(self) -> int | None:
        """The return code once the process ended (reaped), else None."""
        return self.proc.poll()

    def signal(self, sig: int) -> bool:
        """Send `sig` to the child's process group; False when it is gone."""
        if self.proc.poll() is not None:
            return False
        try:
            os.killpg(self.pid, sig)
        except ProcessLookupError:
            return False
        return True


def stop_all(children: Iterable[ChildProcess], timeout_s: float) -> dict[str, int]:
    """Stop every child (SIGINT, SIGTERM, SIGKILL, `timeout_s` apart); their return codes by name."""
    children = list(children)
    live = [c for c in children if c.poll() is None]
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        for c in live:
            c.signal(sig)
        deadline = time.monotonic() + timeout_s
        while live and time.monotonic() < deadline:
            live = [c for c in live if c.poll() is None]
            if live:
                time.sleep(REAP_POLL_S)
        if not live:
            break
    return {c.name: int(c.proc.returncode) for c in children if c.proc.returncode is not None}
