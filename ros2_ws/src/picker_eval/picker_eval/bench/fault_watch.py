"""What the fault benchmark sees of one live harvest, turned into its RunRecord (pure, no ROS).

The runner (picker_eval.bench.faults) feeds a `Watch` with what it receives, each at its sim time: the
planner's status documents (progress: a counter of stops, attempts, picks, failures or skips above its
high-water mark; a restarted planner that reloads its counters is not progress), its track lists (which
fruit it reports picked, and where), the supervisor's events (deaths and returns of nodes) and the faults it
injected. From these it derives:
- per fault, when the harvest moved again: the first progress moment after the fault is over (a stall or a
  camera drop ended, a killed node started again and, when it has a heartbeat, spoke) - None when never;
- double picks: a pick attempt at a fruit the planner already reported picked (the same track, or another
  within `same_fruit_m` of a picked one);
- deaths nobody injected: a node death with no signal fault on that node in the `expected_s` before it
  (the benchmark fuzzes all through the harvest, so these are the nodes crashed by fuzz).
Tests: tests/unit/test_fault_watch.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from picker_eval.bench.fault_summary import FaultOutcome

PROGRESS_COUNTERS = ("stops", "attempts", "picked", "failed", "skipped")
DEATH_KINDS = ("node_died", "node_failed", "node_exited", "heartbeat_lost")
BACK_KINDS = ("node_ready", "node_started", "node_respawned")
KILL_KINDS = ("sigkill", "sigterm")


@dataclass
class Injected:
    t_s: float
    kind: str
    target: str
    duration_s: float = 0.0


@dataclass
class Watch:
    same_fruit_m: float = 0.03
    expected_s: float = 15.0  # a signalled node's death within this long after the signal is the fault's
    progress_s: list[float] = field(default_factory=list)
    faults: list[Injected] = field(default_factory=list)
    deaths: list[tuple[float, str, str]] = field(default_factory=list)  # (t, node, kind)
    backs: list[tuple[float, str, str]] = field(default_factory=list)  # (t, node, kind)
    double_picks: list[tuple[float, str]] = field(default_factory=list)
    _high: dict[str, int] = field(default_factory=dict)
    _picked: dict[str, tuple[float, float, float] | None] = field(default_factory=dict)
    _positions: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    _current: str = ""

    # ---- inputs -----------------------------------------------------------------------------------
    def status(self, t_s: float, doc: dict[str, Any]) -> None:
        moved = False
        for key in PROGRESS_COUNTERS:
            v = doc.get(key)
            if isinstance(v, int) and v > self._high.get(key, -1):
                moved = moved or key in self._high  # the first value seen is the baseline
                self._high[key] = v
        if moved:
            self.progress_s.append(t_s)
        fruit = str(doc.get("current_fruit") or "")
        if fruit and fruit != self._current and self._already_picked(fruit):
            self.double_picks.append((t_s, fruit))
        self._current = fruit

    def tracks(self, tracks: list[dict[str, Any]]) -> None:
        """A planner/tracks document's track list: [{id, xyz, status}, ...]."""
        for tr in tracks:
            tid = str(tr.get("id", ""))
            xyz = tr.get("xyz")
            pos = (float(xyz[0]), float(xyz[1]), float(xyz[2])) if xyz and len(xyz) == 3 else None
            if pos is not None and all(math.isfinite(v) for v in pos):
                self._positions[tid] = pos
            if tr.get("status") == "picked" and tid not in self._picked:
                self._picked[tid] = self._positions.get(tid)

    def supervisor_event(self, t_s: float, kind: str, detail: str) -> None:
        node = detail.split(":", 1)[0].strip()
        if kind in DEATH_KINDS:
            self.deaths.append((t_s, node, kind))
        elif kind in BACK_KINDS:
            self.backs.append((t_s, node, kind))

    def injected(self, t_s: float, kind: str, target: str, duration_s: float = 0.0) -> None:
        self.faults.append(Injected(t_s, kind, target, duration_s))

    # ---- results ----------------------------------------------------------------------------------
    def _already_picked(self, fruit: str) -> bool:
        if fruit in self._picked:
            return True
        pos = self._positions.get(fruit)
        if pos is None:
            return False
        return any(p is not None and math.dist(p, pos) < self.same_fruit_m for p in self._picked.values())

    def back_at(self, f: Injected) -> float | None:
        """When the fault is over: its end for a stall or drop; for a kill, the node's first return after its
        death (its heartbeat's first message when it has one, else its start) - None if it never came back."""
        if f.kind not in KILL_KINDS:
            return f.t_s + f.duration_s
        died = [t for t, n, _ in self.deaths if n == f.target and t >= f.t_s]
        if not died:
            return None
        returns = [(t, k) for t, n, k in self.backs if n == f.target and t >= died[0]]
        ready = [t for t, k in returns if k == "node_ready"]
        started = [t for t, k in returns if k != "node_ready"]
        if ready:
            return ready[0]
        return started[0] if started else None

    def outcomes(self) -> tuple[FaultOutcome, ...]:
        out = []
        for f in self.faults:
            back = self.back_at(f)
            moving = None if back is None else next((t for t in sorted(self.progress_s) if t >= back), None)
            out.append(FaultOutcome(f.kind, f.target, f.t_s, moving))
        return tuple(out)

    def unexpected_deaths(self) -> list[tuple[float, str, str]]:
        """Deaths of a node no signal fault hit in the `expected_s` before (heartbeat loss after a stall of
        that node counts as the stall's)."""
        def explained(t: float, node: str) -> bool:
            return any(f.target == node and f.kind in (*KILL_KINDS, "stall") and f.t_s <= t <= f.t_s
                       + f.duration_s + self.expected_s for f in self.faults)
        return [(t, n, k) for t, n, k in self.deaths if not explained(t, n)]
