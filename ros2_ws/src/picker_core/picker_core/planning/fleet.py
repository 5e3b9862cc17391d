"""Fleet coordination, pure and clock-free: one greenhouse's aisles handed out to robots that ask for work,
their progress and liveness watched, a dead or stuck robot's remaining work handed to the others.

Per request (`claim`): a robot that finished its work, or has none, asks; it gets the pending segment it
reaches first (a remainder of a robot that failed before any untouched aisle), driven from the nearer end
(fleet_layout.FleetLayout.work), under a new lease. While nothing is pending but other leases are active it
is told to WAIT (their work may come back); when every segment is done, FINISHED. Asking again without
having finished returns the robot's current lease (the answer to its first request may have been lost).

Watching (`progress`, `check`): every progress report or claim is a sign of life; a robot silent for
`liveness_timeout_s` of the coordinator's clock is dead, one whose progress (place on its segment, picks,
attempts, phase) has not changed for `stuck_timeout_s` of its own clock is stuck and retired (refused from
then on). Either way its lease is revoked and the part of its segment it had not passed, from
`handover_overlap_m` behind the furthest point it reached, becomes a pending remainder. A dead robot that
reports again is alive again (its revoked lease stays revoked) and may ask for new work.

Times: `t` is the coordinator's clock (s); robot times (`robot_t`) are each robot's own clock, compared only
with themselves. Outputs: Grants, `leases` (every lease and its state), `drain_events()` (what happened, for
/fleet/events and the fleet report). Tests: tests/unit/test_fleet_core.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from picker_core.params import param
from picker_core.planning.errors import PlanningConfigError
from picker_core.planning.fleet_layout import FleetLayout, Segment, Work

ACTIVE, DONE, REVOKED = "active", "done", "revoked"


class GrantStatus(IntEnum):
    """As picker_interfaces/srv/ClaimAisle's response constants."""

    GRANTED = 0
    WAIT = 1
    FINISHED = 2
    REFUSED = 3


@dataclass(frozen=True)
class CoordinatorConfig:
    liveness_timeout_s: float = field(default=20.0, metadata=param(
        "a robot silent this long (no progress report, no claim) is dead (s, coordinator clock)",
        range=(0.5, 3600.0)))
    stuck_timeout_s: float = field(default=300.0, metadata=param(
        "a robot whose progress has not changed for this long of its own clock is stuck (s)",
        range=(1.0, 86400.0)))
    handover_overlap_m: float = field(default=0.5, metadata=param(
        "a remainder starts this far behind the furthest point its robot reached (m)", range=(0.0, 10.0)))
    min_segment_m: float = field(default=0.1, metadata=param(
        "a remainder shorter than this is not handed out (m)", range=(0.0, 5.0)))

    def __post_init__(self) -> None:
        for name in ("liveness_timeout_s", "stuck_timeout_s"):
            if not getattr(self, name) > 0:
                raise PlanningConfigError(f"{name} must be > 0")


@dataclass
class Lease:
    id: str
    robot: str
    work: Work
    handover: bool  # a remainder of another robot's segment
    granted_t: float
    state: str = ACTIVE
    ended_t: float | None = None
    reached_s: float = -math.inf  # furthest point reached on the work line (m); -inf: not on it yet
    left_nothing: bool = False  # revoked past its segment's end: nothing was left to hand on
    picked: int = 0  # the robot's totals at its latest report on this lease
    attempts: int = 0

    @property
    def aisle(self) -> int:
        return self.work.segment.aisle

    def summary(self) -> dict[str, Any]:
        seg = self.work.segment
        return {"lease": self.id, "robot": self.robot, "aisle": seg.aisle, "x_from": round(seg.x_from, 3),
                "x_to": round(seg.x_to, 3), "direction": self.work.direction, "handover": self.handover,
                "state": self.state, "left_nothing": self.left_nothing, "granted_t": self.granted_t,
                "ended_t": self.ended_t,
                "reached_s": None if math.isinf(self.reached_s) else round(self.reached_s, 3),
                "picked": self.picked, "attempts": self.attempts}


@dataclass
class RobotState:
    name: str
    last_seen_t: float
    alive: bool = True
    retired: bool = False
    lease: str | None = None  # its active lease
    robot_t: float = math.nan  # its clock at its latest message
    changed_robot_t: float = math.nan  # its clock when its progress last changed
    signature: tuple[Any, ...] = ()


@dataclass(frozen=True)
class Grant:
    status: GrantStatus
    lease: Lease | None = None
    message: str = ""


@dataclass(frozen=True)
class FleetEvent:
    t: float
    kind: str  # handout, done, dead, stuck, revoked, returned, refused, finished
    robot: str = ""
    lease: str = ""
    aisle: int = -1
    detail: dict[str, Any] = field(default_factory=dict)


@dataclass
class _Pending:
    segment: Segment
    handover: bool


class FleetCoordinator:
    def __init__(self, layout: FleetLayout, config: CoordinatorConfig | None = None) -> None:
        self.layout = layout
        self.config = config if config is not None else CoordinatorConfig()
        self.pending: list[_Pending] = [_Pending(layout.whole(k), False) for k in range(layout.aisles)]
        self.leases: dict[str, Lease] = {}
        self.robots: dict[str, RobotState] = {}
        self._events: list[FleetEvent] = []
        self._finished_sent = False
        self._n = 0

    # ------------------------------------------------------------------ state
    @property
    def complete(self) -> bool:
        """Every segment handed out and done."""
        return not self.pending and not any(le.state == ACTIVE for le in self.leases.values())

    def aisles_harvested(self) -> list[int]:
        """Aisles with nothing pending, no active lease and at least one lease done."""
        busy = {p.segment.aisle for p in self.pending} | {le.aisle for le in self.leases.values()
                                                           if le.state == ACTIVE}
        done = {le.aisle for le in self.leases.values() if le.state == DONE or le.left_nothing}
        return sorted(done - busy)

    def drain_events(self) -> list[FleetEvent]:
        out, self._events = self._events, []
        return out

    # ------------------------------------------------------------------ inputs
    def claim(self, t: float, robot: str, x: float, y: float, finished: str = "",
              robot_t: float = math.nan) -> Grant:
        """A robot at map (x, y) asks for work, reporting the lease it `finished` ('' none)."""
        if not robot:
            raise PlanningConfigError("a claim needs the robot's name")
        if not (math.isfinite(x) and math.isfinite(y)):
            raise PlanningConfigError(f"claim of {robot}: position must be finite, got ({x}, {y})")
        r = self._seen(t, robot, robot_t)
        if finished:
            self._finish(t, r, finished)
        if r.retired:
            self._emit(t, "refused", robot)
            return Grant(GrantStatus.REFUSED, message=f"{robot} was retired: its work went to the others")
        if r.lease is not None:
            return Grant(GrantStatus.GRANTED, self.leases[r.lease], "your current lease (asked again)")
        if not self.pending:
            if self.complete:
                if not self._finished_sent:
                    self._finished_sent = True
                    self._emit(t, "finished", detail={"aisles_harvested": self.aisles_harvested()})
                return Grant(GrantStatus.FINISHED, message="every aisle is harvested")
            return Grant(GrantStatus.WAIT, message="no work free now; other robots' work may come back")
        best: tuple[tuple[bool, float], int, int] | None = None
        for i, p in enumerate(self.pending):
            for d in (1, -1):
                w = self.layout.work(p.segment, d, x, y)
                key = (not p.handover, self.layout.route_length((x, y), w.start))
                if best is None or key < best[0]:
                    best = (key, i, d)
        assert best is not None
        _, i, d = best
        p = self.pending.pop(i)
        self._n += 1
        lease = Lease(f"L{self._n}-a{p.segment.aisle}", robot, self.layout.work(p.segment, d, x, y), p.handover, t)
        self.leases[lease.id] = lease
        r.lease = lease.id
        r.signature = ()
        r.changed_robot_t = r.robot_t
        seg = p.segment
        self._emit(t, "handout", robot, lease.id, seg.aisle, {
            "x_from": round(seg.x_from, 3), "x_to": round(seg.x_to, 3), "direction": d, "handover": p.handover,
            "robot_t": None if math.isnan(robot_t) else robot_t})
        return Grant(GrantStatus.GRANTED, lease, f"aisle {seg.aisle} x {seg.x_from:.2f}..{seg.x_to:.2f} m"
                     + (" (hand-over)" if p.handover else ""))

    def progress(self, t: float, robot: str, lease_id: str, work_s: float, picked: int, attempts: int,
                 phase: str, robot_t: float = math.nan) -> None:
        """A robot's progress report: `work_s` (m along its work line; NaN before it is on it), picks and
        attempts on the lease so far, its planner phase, its clock."""
        r = self._seen(t, robot, robot_t)
        lease = self.leases.get(lease_id)
        if lease is None or lease.robot != robot or lease.state != ACTIVE or r.lease != lease_id:
            return  # a report about work it no longer holds (it learns that from the leases)
        on_line = math.isfinite(work_s)
        sig = (lease_id, round(work_s, 2) if on_line else None, int(picked), int(attempts), str(phase))
        if sig != r.signature:
            r.signature = sig
            r.changed_robot_t = r.robot_t
        if on_line:
            lease.reached_s = max(lease.reached_s, float(work_s))
        lease.picked, lease.attempts = int(picked), int(attempts)

    def check(self, t: float) -> None:
        """Liveness and progress of every robot at time `t`."""
        c = self.config
        for r in self.robots.values():
            if r.alive and t - r.last_seen_t > c.liveness_timeout_s:
                r.alive = False
                self._emit(t, "dead", r.name, r.lease or "", detail={"silent_s": round(t - r.last_seen_t, 3)})
                if r.lease is not None:
                    self._revoke(t, r, "dead")
            elif r.alive and r.lease is not None and r.robot_t - r.changed_robot_t > c.stuck_timeout_s:
                r.retired = True
                self._emit(t, "stuck", r.name, r.lease, detail={
                    "no_progress_s": round(r.robot_t - r.changed_robot_t, 3)})
                self._revoke(t, r, "stuck")

    # ------------------------------------------------------------------ internals
    def _seen(self, t: float, robot: str, robot_t: float) -> RobotState:
        r = self.robots.get(robot)
        if r is None:
            r = self.robots[robot] = RobotState(robot, t)
        if not r.alive:
            r.alive = True
            self._emit(t, "returned", robot, detail={"silent_s": round(t - r.last_seen_t, 3)})
        r.last_seen_t = t
        if math.isfinite(robot_t):
            r.robot_t = float(robot_t)
        return r

    def _finish(self, t: float, r: RobotState, lease_id: str) -> None:
        lease = self.leases.get(lease_id)
        if lease is None or lease.robot != r.name or lease.state != ACTIVE:
            return  # unknown, another's, or revoked and handed on: nothing to close
        lease.state, lease.ended_t = DONE, t
        r.lease = None
        self._emit(t, "done", r.name, lease.id, lease.aisle, {"picked": lease.picked, "attempts": lease.attempts})

    def _revoke(self, t: float, r: RobotState, why: str) -> None:
        assert r.lease is not None
        lease = self.leases[r.lease]
        lease.state, lease.ended_t = REVOKED, t
        r.lease = None
        rest = self._remainder(lease)
        detail: dict[str, Any] = {"why": why, "reached_s": None if math.isinf(lease.reached_s) else lease.reached_s}
        if rest is not None:
            self.pending.insert(0, _Pending(rest, True))
            detail.update(x_from=round(rest.x_from, 3), x_to=round(rest.x_to, 3))
        else:
            lease.left_nothing = True
        self._emit(t, "revoked", r.name, lease.id, lease.aisle, detail)

    def _remainder(self, lease: Lease) -> Segment | None:
        """The part of the lease's segment its robot had not passed (None: too short to hand out)."""
        seg = lease.work.segment
        if math.isinf(lease.reached_s):
            return seg
        x = lease.work.x_at(lease.reached_s)
        ov = self.config.handover_overlap_m
        a, b = (max(seg.x_from, x - ov), seg.x_to) if lease.work.direction > 0 else (seg.x_from, min(seg.x_to, x + ov))
        if b - a < self.config.min_segment_m:
            return None
        return Segment(seg.aisle, a, b)

    def _emit(self, t: float, kind: str, robot: str = "", lease: str = "", aisle: int = -1,
              detail: dict[str, Any] | None = None) -> None:
        self._events.append(FleetEvent(t, kind, robot, lease, aisle, dict(detail or {})))
