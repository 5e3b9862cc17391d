"""The robot's side of the fleet protocol, pure: when its planner asks the coordinator for work, what it
reports, and what an answer or a revoked lease does to its open-ended harvest manager.

The chassis_planner node's fleet client (picker_planning.fleet_client) carries the messages; this class
decides. A manager that WAITs wants work (`due(t)`, at most every `retry_s`, one request outstanding, each
given up after `call_timeout_s`); the request names the lease whose legs it has driven (`finished`) until the
coordinator has answered one. GRANTED: a lease that is new appends its legs (fleet_layout.work_legs); the
robot's current lease again means its answer was lost before and nothing changes. WAIT: ask again later.
FINISHED / REFUSED: the harvest ends (DONE). A revoked lease (taken away: the coordinator thought the robot
dead or stuck) drops its legs; the robot WAITs and asks again. Without any answer for `give_up_s` of
waiting, the harvest ends too: a bound on every wait.
Tests: tests/unit/test_planning_fleet.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from picker_core.planning.fleet import GrantStatus
from picker_core.planning.fleet_layout import work_legs
from picker_core.planning.fruit_map import TrackStatus
from picker_core.planning.harvest import HarvestManager, Phase


@dataclass(frozen=True)
class Progress:
    lease: str
    work_s: float  # m along the lease's aisle line; NaN while on its approach
    picked: int  # the robot's totals (the coordinator watches them change)
    attempts: int
    phase: str


class FleetMember:
    def __init__(self, manager: HarvestManager, *, retry_s: float = 2.0, call_timeout_s: float = 10.0,
                 give_up_s: float = 600.0) -> None:
        if not manager.open_ended:
            raise ValueError("a fleet member needs an open-ended harvest manager")
        self.mgr = manager
        self.retry_s = retry_s
        self.call_timeout_s = call_timeout_s
        self.give_up_s = give_up_s
        self.lease = ""  # the lease being worked ('' none)
        self.finished = ""  # driven, not yet acknowledged by an answer
        self._first = 0  # index of the lease's first leg
        self._asked_t: float | None = None  # the outstanding request's time
        self._next_t = -math.inf
        self._answered_t: float | None = None  # latest answer, or when waiting began

    def due(self, t: float) -> bool:
        """Should a request go out now?"""
        self._note_finished()
        if self.mgr.phase != Phase.WAIT:
            self._answered_t = None
            return False
        if self._answered_t is None:
            self._answered_t = t
        if t - self._answered_t > self.give_up_s:
            self.mgr.finish(t, f"no answer from the fleet coordinator for {self.give_up_s:.0f} s: harvest ended")
            return False
        if self._asked_t is not None and t - self._asked_t < self.call_timeout_s:
            return False
        return t >= self._next_t

    def asked(self, t: float) -> str:
        """A request went out at `t`; returns the lease to report as finished ('' none)."""
        self._asked_t = t
        self._next_t = t + self.retry_s
        return self.finished

    def on_answer(self, t: float, status: int, lease: str, route: Sequence[Sequence[float]],
                  start: Sequence[float], end: Sequence[float], aisle: int, band: tuple[float, float],
                  message: str) -> None:
        self._asked_t = None
        self._answered_t = t
        self.finished = ""
        st = GrantStatus(status)
        if st == GrantStatus.GRANTED and lease != self.lease:
            self.lease = lease
            self._first = self.mgr.add_work(t, work_legs(route, start, end, aisle, band))
        elif st in (GrantStatus.FINISHED, GrantStatus.REFUSED):
            self.lease = ""
            self.mgr.finish(t, f"fleet coordinator: {message}")

    def on_revoked(self, t: float, lease: str) -> bool:
        """The coordinator took `lease` away; True when it was this robot's current one."""
        if not lease or lease != self.lease:
            return False
        self.mgr.abandon(t, self._first, f"lease {lease} revoked: the work went to another robot")
        self.lease = ""
        return True

    def progress(self) -> Progress | None:
        self._note_finished()
        if not self.lease:
            return None
        m = self.mgr
        leg = m.current_leg
        on_work = leg is not None and leg.aisle is not None and m.current_leg_index >= self._first
        picked = m.fruit_map.counts()[TrackStatus.PICKED.value]
        return Progress(self.lease, float(m.aisle_s) if on_work and m.aisle_s is not None else math.nan,
                        int(picked), len(m.tally.attempts_log), m.phase.value)

    def _note_finished(self) -> None:
        """A manager waiting with a lease has driven all of its legs."""
        if self.lease and self.mgr.phase in (Phase.WAIT, Phase.DONE):
            self.finished, self.lease = self.lease, ""
