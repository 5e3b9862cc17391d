"""What every graph verb of the fallback CLI shares: a hidden rclpy node for one call (`Graph`), the
user-facing error (`CliError`), name helpers and the common options (`--spin-time`, QoS overrides).

No daemon: each call discovers the graph itself. Listings spin the whole `--spin-time`; lookups of one name
return once it is found, waiting up to LOOKUP_WAIT_S at least (a fresh participant can take seconds to learn
the endpoints of a loaded graph, which a daemon would already know).
"""

from __future__ import annotations

import argparse
import os
import threading
import time
from collections.abc import Callable
from typing import TypeVar

S = TypeVar("S")

LOOKUP_WAIT_S = 10.0  # longest wait for one named topic, service or action to be discovered


class CliError(RuntimeError):
    """A user-facing error: printed as one line, exit code 1."""


class Graph:
    """An rclpy node for one CLI call (hidden name, like the genuine CLI's), spun in a thread."""

    def __init__(self, args: argparse.Namespace) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self._rclpy = rclpy
        sim = "true" if getattr(args, "use_sim_time", False) else "false"
        rclpy.init(args=["--ros-args", "-p", f"use_sim_time:={sim}"])
        self.node = rclpy.create_node(f"_ros2cli_{os.getpid()}")
        self.spin_time = float(getattr(args, "spin_time", 3.0))
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self._executor.spin()
        except (ExternalShutdownException, Exception):  # noqa: BLE001 - shutting down
            pass

    def close(self) -> None:
        """Shut the context down first (wakes the spinning executor), join it, then destroy the node: any
        other order leaves a C++ thread running at exit ("terminate called without an active exception")."""
        self._rclpy.try_shutdown()
        self._thread.join(timeout=3.0)
        self._executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()

    def ok(self) -> bool:
        return bool(self._rclpy.ok())

    def __enter__(self) -> Graph:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def settle(self, snapshot: Callable[[], S], ready: Callable[[S], bool] | None = None) -> S:
        """Poll `snapshot()` until `ready(snapshot)` holds, at most max(spin_time, LOOKUP_WAIT_S) s. Without `ready` (a
        listing) it spins the whole `spin_time`, as the genuine CLI does without a daemon: a graph that has
        looked stable for a second can still be missing a participant on a loaded machine."""
        wait = self.spin_time if ready is None else max(self.spin_time, LOOKUP_WAIT_S)
        deadline = time.monotonic() + wait
        last = snapshot()
        while time.monotonic() < deadline:
            if ready is not None and ready(last):
                return last
            time.sleep(0.1)
            last = snapshot()
        return last

    def topics(self) -> list[tuple[str, list[str]]]:
        return sorted((n, list(t)) for n, t in self.node.get_topic_names_and_types())

    def topic_types(self, topic: str, wait: bool = True) -> list[str]:
        def snap() -> list[str]:
            return next((t for n, t in self.topics() if n == topic), [])

        types = self.settle(snap, ready=lambda s: bool(s)) if wait else snap()
        return list(types)

    def nodes(self) -> list[str]:
        out = []
        for name, ns in self.node.get_node_names_and_namespaces():
            out.append((ns.rstrip("/") + "/" + name) if ns != "/" else "/" + name)
        return sorted(set(out))


def expand(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


def split_node(full: str) -> tuple[str, str]:
    full = full if full.startswith("/") else "/" + full
    ns, _, name = full.rpartition("/")
    return name, ns or "/"


def add_qos_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--qos-reliability", choices=["reliable", "best_effort"])
    p.add_argument("--qos-durability", choices=["volatile", "transient_local"])
    p.add_argument("--qos-depth", type=int)


def add_common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--spin-time", type=float, default=3.0, help="longest graph discovery wait (s)")
    p.add_argument("--use-sim-time", action="store_true", help="use /clock for this call's node")
    p.add_argument("--no-daemon", action="store_true", help="accepted for compatibility (there is no daemon)")
