"""What the supervisor decides about its child processes (pure, clock-free): respawn, back off, give up.

The models are launch's `respawn` (a process that exits is started again after a delay, whatever its exit
code, until the launch shuts down) and Nav2's lifecycle manager with its bonds (a process that is alive but
sends no heartbeat for a while counts as down and is restarted). Here:
- a child that exits is started again after a back-off (backoff_initial_s, doubled per death in a row, at
  most backoff_max_s; reset once the child has run stable_after_s), except
  - exit code 2: the node refused its parameters (picker_common.node_main); starting it again cannot help,
  - a child started with respawn off (e.g. the simulator: it is the world, its death ends the run),
  - the respawn limit: max_respawns deaths within respawn_window_s, then it is given up (FAILED);
- a child that names a heartbeat (a topic it publishes regularly) and stays silent for heartbeat_timeout_s
  of "running world" time (wall time during which the simulation clock advanced, or all wall time without
  one) after its first message is killed, and then respawned like any dead child (startup_timeout_s for
  the first message after a start);
- a `required` child's end (death without respawn, or given up) asks for the whole graph to stop.
Times are seconds of one monotonic clock (the supervisor's wall clock). Tests: tests/unit/test_supervision.py.
"""

from __future__ import annotations

import math
import signal
from collections import deque
from dataclasses import dataclass, field
from enum import Enum

from picker_core.params import param

EXIT_BAD_PARAMETERS = 2  # picker_common.node_main: a parameter was refused; a respawn cannot help


@dataclass(frozen=True)
class SupervisorParams:
    """The supervisor's respawn policy (ROS parameters of the supervisor node, same names)."""

    max_respawns: int = field(default=5, metadata=param(
        "respawns allowed within respawn_window_s before a child is given up", range=(0, 1000)))
    respawn_window_s: float = field(default=600.0, metadata=param(
        "window of the respawn limit (s)", range=(1.0, 86400.0)))
    backoff_initial_s: float = field(default=0.5, metadata=param(
        "delay before the first respawn after a death (s)", range=(0.0, 60.0)))
    backoff_max_s: float = field(default=8.0, metadata=param(
        "longest delay before a respawn; the delay doubles per death in a row (s)", range=(0.0, 600.0)))
    stable_after_s: float = field(default=30.0, metadata=param(
        "a child up this long counts as healthy again: the next death starts at backoff_initial_s (s)",
        range=(0.0, 3600.0)))
    heartbeat_timeout_s: float = field(default=20.0, metadata=param(
        "a child silent on its heartbeat topic this long (while the simulation runs) is killed and respawned "
        "(s); longer than a stall the graph rides through", range=(1.0, 3600.0)))
    startup_timeout_s: float = field(default=90.0, metadata=param(
        "a child's first heartbeat must come within this after its start (s)", range=(1.0, 3600.0)))
    stop_timeout_s: float = field(default=5.0, metadata=param(
        "stopping: SIGINT, then SIGTERM after this, then SIGKILL after as long again (s)", range=(0.1, 120.0)))

    def __post_init__(self) -> None:
        if self.backoff_max_s < self.backoff_initial_s:
            raise ValueError(f"backoff_max_s {self.backoff_max_s} must be >= backoff_initial_s "
                             f"{self.backoff_initial_s}")


class ChildState(Enum):
    STARTING = "starting"  # started, no heartbeat yet (or none expected: then RUNNING at once)
    RUNNING = "running"
    BACKOFF = "backoff"  # died, respawn due at `respawn_at`
    FAILED = "failed"  # given up: respawn limit, refused parameters
    EXITED = "exited"  # ended and not respawned (respawn off)
    STOPPING = "stopping"  # the supervisor is stopping it
    STOPPED = "stopped"  # stopped by the supervisor


LIVE_STATES = (ChildState.STARTING, ChildState.RUNNING, ChildState.STOPPING)
ENDED_STATES = (ChildState.FAILED, ChildState.EXITED, ChildState.STOPPED)


def describe_exit(returncode: int) -> str:
    """'exit code N' or 'killed by SIGNAME' (subprocess convention: a negative code is the signal)."""
    if returncode < 0:
        try:
            return f"killed by {signal.Signals(-returncode).name}"
        except ValueError:
            return f"killed by signal {-returncode}"
    return f"exit code {returncode}"


@dataclass(frozen=True)
class Death:
    """What a death led to: respawn after `delay_s`, or not (`ended`: FAILED or EXITED), and why."""

    state: ChildState
    text: str  # one line for the log, the event and the diagnostics
    delay_s: float = math.nan
    shutdown: bool = False  # a required child ended: stop the graph


@dataclass
class Child:
    """One supervised child: its state and the history its policy needs."""

    name: str
    respawn: bool = True
    required: bool = False
    heartbeat: str = ""  # topic it publishes regularly ("" = none: alive while the process runs)
    state: ChildState = ChildState.STARTING
    pid: int | None = None
    starts: int = 0  # processes started (1 + respawns)
    t_started: float = math.nan
    respawn_at: float = math.nan
    last_exit: str = ""
    deaths: deque[float] = field(default_factory=deque)  # times of deaths within the window
    streak: int = 0  # deaths in a row without a stable run between them
    silent_s: float = 0.0  # running-world time since the last heartbeat (or the start)
    heard: bool = False  # a heartbeat came since the latest start

    @property
    def respawns(self) -> int:
        return max(0, self.starts - 1)


class Policy:
    """Decisions for every child, from the supervisor's parameters."""

    def __init__(self, params: SupervisorParams | None = None) -> None:
        self.p = params if params is not None else SupervisorParams()

    def started(self, child: Child, t: float, pid: int) -> None:
        child.pid = pid
        child.starts += 1
        child.t_started = t
        child.respawn_at = math.nan
        child.silent_s = 0.0
        child.heard = False
        child.state = ChildState.STARTING if child.heartbeat else ChildState.RUNNING

    def heartbeat(self, child: Child) -> bool:
        """A heartbeat message came; True when it is the first since the start (now RUNNING)."""
        child.silent_s = 0.0
        first = not child.heard
        child.heard = True
        if child.state == ChildState.STARTING:
            child.state = ChildState.RUNNING
        return first

    def elapse(self, child: Child, dt_world_s: float) -> str | None:
        """Account `dt_world_s` of running-world time; the reason to kill a live child whose heartbeat is
        lost, else None."""
        if child.state not in (ChildState.STARTING, ChildState.RUNNING) or not child.heartbeat:
            return None
        child.silent_s += max(0.0, dt_world_s)
        limit = self.p.heartbeat_timeout_s if child.heard else self.p.startup_timeout_s
        if child.silent_s > limit:
            what = "no heartbeat" if child.heard else "no first heartbeat"
            return f"{what} on {child.heartbeat} for {child.silent_s:.1f} s"
        return None

    def died(self, child: Child, t: float, returncode: int, shutting_down: bool = False) -> Death:
        """The child's process ended with `returncode` at `t`: what happens next."""
        how = describe_exit(returncode)
        child.pid = None
        child.last_exit = how
        if shutting_down or child.state == ChildState.STOPPING:
            child.state = ChildState.STOPPED
            return Death(child.state, f"stopped ({how})")
        if math.isfinite(child.t_started) and t - child.t_started >= self.p.stable_after_s:
            child.streak = 0
        child.streak += 1
        window = self.p.respawn_window_s
        child.deaths.append(t)
        while child.deaths and t - child.deaths[0] > window:
            child.deaths.popleft()
        if not child.respawn:
            child.state = ChildState.EXITED
            return Death(child.state, f"{how}; not respawned (respawn off)", shutdown=child.required)
        if returncode == EXIT_BAD_PARAMETERS:
            child.state = ChildState.FAILED
            return Death(child.state, f"{how} (refused its parameters); not respawned", shutdown=child.required)
        if len(child.deaths) > self.p.max_respawns:
            child.state = ChildState.FAILED
            return Death(child.state, f"{how}; given up after {len(child.deaths)} deaths within "
                                      f"{window:.0f} s (max_respawns {self.p.max_respawns})",
                         shutdown=child.required)
        delay = min(self.p.backoff_max_s, self.p.backoff_initial_s * 2.0 ** (child.streak - 1))
        child.state = ChildState.BACKOFF
        child.respawn_at = t + delay
        return Death(child.state, f"{how}; respawn {child.starts} in {delay:.1f} s", delay_s=delay)

    def due(self, child: Child, t: float) -> bool:
        """Whether a child in back-off is to be started now."""
        return child.state == ChildState.BACKOFF and t >= child.respawn_at
