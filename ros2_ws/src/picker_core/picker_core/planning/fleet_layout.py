"""The greenhouse as a fleet sees it, pure: aisles, the work segments handed out, who owns which fruit, and
the routes between aisles.

Map frame as in cruise.py: straight aisles along x at `aisle_centres_y`, driven between the headlands
`aisle_x_range` (the planted range plus the survey lead at both ends). One plant row stands between two
neighbouring aisles and is in reach from both, so two robots working them would both pick it; with
`shared_rows` every aisle owns the row on its +y side and the lowest aisle also the row on its -y side (the
partition a single robot's serpentine makes: its first aisle picks both rows, every later one the row
ahead). A robot picks only fruit on its aisle's own side(s): `Work.band`, signed lateral offsets from the
driven line (left +), with the boundary on the aisle's centre line, half an aisle width from any fruit.

A segment is a stretch [x_from, x_to] of an aisle's planted range: the whole range at first, after a
hand-over the part the previous robot had not passed. It is driven in either direction, from the headland
nearer the robot, with the survey lead before and after it. Routes run only where no plant stands: along the
robot's aisle to a headland, along the headland, into the target aisle.
Tests: tests/unit/test_fleet_core.py.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from picker_core.params import param
from picker_core.planning.cruise import Leg, Polyline
from picker_core.planning.errors import PlanningConfigError

ON_AISLE_M = 0.10  # a robot this close to an aisle's centre line is on that aisle
MIN_LEG_M = 0.02  # shorter route pieces are dropped


@dataclass(frozen=True)
class FleetLayoutParams:
    """The greenhouse layout (the same names and values as the chassis_planner's CruiseParams, set per
    scenario by picker_eval.scenario_map)."""

    aisle_centres_y: tuple[float, ...] = field(default=(0.0,), metadata=param(
        "map y of every aisle centre line (m)"))
    aisle_x_range: tuple[float, ...] = field(default=(-1.1, 7.1), metadata=param(
        "map x of the two headlands every aisle is driven between (m)"))
    survey_lead_m: float = field(default=1.1, metadata=param(
        "driven distance before the first fruit of a segment (the first survey's reach, m)", range=(0.0, 5.0)))
    shared_rows: bool = field(default=True, metadata=param(
        "one plant row between neighbouring aisles: each aisle picks only its own side of it"))


@dataclass(frozen=True)
class Segment:
    """A stretch of an aisle's planted range, x_from < x_to (m, map x)."""

    aisle: int
    x_from: float
    x_to: float

    @property
    def length(self) -> float:
        return self.x_to - self.x_from


@dataclass(frozen=True)
class Work:
    """A segment as handed out: driven `start` -> `end` (the survey lead included) after the transfer `route`
    (waypoints from the robot, map), picking only fruit whose lateral offset lies within `band`."""

    segment: Segment
    direction: int  # +1 along +x, -1 along -x
    route: tuple[tuple[float, float], ...]
    start: tuple[float, float]
    end: tuple[float, float]
    band: tuple[float, float]

    def x_at(self, s: float) -> float:
        """Map x of the point `s` metres along the driven line."""
        return self.start[0] + self.direction * s


class FleetLayout:
    def __init__(self, p: FleetLayoutParams) -> None:
        if not p.aisle_centres_y:
            raise PlanningConfigError("the fleet layout has no aisles (aisle_centres_y is empty)")
        if len(p.aisle_x_range) != 2 or not p.aisle_x_range[0] < p.aisle_x_range[1]:
            raise PlanningConfigError(f"aisle_x_range needs [x_lo, x_hi] with x_lo < x_hi, got {list(p.aisle_x_range)}")
        lo, hi = float(p.aisle_x_range[0]), float(p.aisle_x_range[1])
        if not hi - lo > 2.0 * p.survey_lead_m:
            raise PlanningConfigError(f"aisle_x_range {list(p.aisle_x_range)} leaves no planted range inside the "
                                      f"survey lead of {p.survey_lead_m} m at both ends")
        ys = [float(y) for y in p.aisle_centres_y]
        if len(set(ys)) != len(ys) or not all(map(math.isfinite, ys)):
            raise PlanningConfigError(f"aisle_centres_y must be finite and distinct, got {ys}")
        self.params = p
        self.centres_y = ys
        self.headlands = (lo, hi)
        self.lead = float(p.survey_lead_m)
        self.planted = (lo + self.lead, hi - self.lead)
        self._lowest = min(range(len(ys)), key=lambda k: ys[k])

    @property
    def aisles(self) -> int:
        return len(self.centres_y)

    def whole(self, aisle: int) -> Segment:
        return Segment(aisle, *self.planted)

    def band(self, aisle: int, direction: int) -> tuple[float, float]:
        """Signed lateral offsets (left +) of the fruit this aisle's robot picks, driving `direction`."""
        if not self.params.shared_rows or (self.aisles == 1):
            return (-math.inf, math.inf)
        if aisle == self._lowest:
            return (-math.inf, math.inf)
        # Own side: map y >= the centre line, i.e. left when driving +x, right when driving -x.
        return (0.0, math.inf) if direction > 0 else (-math.inf, 0.0)

    def owner(self, y: float) -> int:
        """The aisle whose robot picks a fruit at map y (the partition `band` makes)."""
        ys = self.centres_y
        if not self.params.shared_rows or self.aisles == 1:
            return min(range(len(ys)), key=lambda k: abs(ys[k] - y))
        below = [k for k in range(len(ys)) if ys[k] <= y]
        return max(below, key=lambda k: ys[k]) if below else self._lowest

    def work(self, segment: Segment, direction: int, x: float, y: float) -> Work:
        """`segment` driven in `direction` by a robot now at (x, y)."""
        if direction not in (1, -1):
            raise PlanningConfigError(f"direction must be +1 or -1, got {direction}")
        lo, hi = self.headlands
        cy = self.centres_y[segment.aisle]
        a = max(lo, segment.x_from - self.lead)
        b = min(hi, segment.x_to + self.lead)
        start, end = ((a, cy), (b, cy)) if direction > 0 else ((b, cy), (a, cy))
        return Work(segment, direction, self.route((x, y), start), start, end, self.band(segment.aisle, direction))

    def route(self, frm: tuple[float, float], to: tuple[float, float]) -> tuple[tuple[float, float], ...]:
        """Waypoints from `frm` to `to` (each on an aisle centre line or in a headland) that cross no plant
        row: straight along one aisle, else along the robot's aisle to the headland that makes the shorter
        trip, along the headland, and into the target aisle."""
        (x0, y0), (x1, y1) = frm, to
        if abs(y0 - y1) <= ON_AISLE_M:
            pts = [frm, to]
        else:
            h = min(self.headlands, key=lambda hx: abs(x0 - hx) + abs(x1 - hx))
            pts = [frm, (h, y0), (h, y1), to]
        out: list[tuple[float, float]] = []
        for p in pts:
            if not out or math.dist(out[-1], p) > MIN_LEG_M:
                out.append((float(p[0]), float(p[1])))
        return tuple(out)

    def route_length(self, frm: tuple[float, float], to: tuple[float, float]) -> float:
        pts = self.route(frm, to)
        return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


def work_legs(route: Sequence[Sequence[float]], start: Sequence[float], end: Sequence[float], aisle: int,
              band: tuple[float, float], name: str = "") -> list[Leg]:
    """The planner's legs for a handed-out segment: one straight transfer leg per route piece (the chassis
    turns in place between them), then the segment's aisle leg with its work band. The route's first point
    is where the robot stood when it asked; a route that ends short of `start` is joined to it."""
    pts = [(float(p[0]), float(p[1])) for p in route]
    s0 = (float(start[0]), float(start[1]))
    if not pts or math.dist(pts[-1], s0) > MIN_LEG_M:
        pts.append(s0)
    legs: list[Leg] = []
    for k, (a, b) in enumerate(zip(pts, pts[1:])):
        if math.dist(a, b) > MIN_LEG_M:
            legs.append(Leg(Polyline([a, b]), None, f"to aisle {aisle} ({k + 1})"))
    lo, hi = band
    if not (lo < hi) or math.isnan(lo) or math.isnan(hi):
        raise PlanningConfigError(f"work band needs lateral_min < lateral_max, got {band}")
    legs.append(Leg(Polyline([s0, (float(end[0]), float(end[1]))]), aisle, name or f"aisle {aisle}", (lo, hi)))
    return legs
