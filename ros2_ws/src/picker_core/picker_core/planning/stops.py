"""Stop decisions: where the robot goes next from a rest on an aisle, and where else an unreachable fruit
can be picked from.

At rest (after a survey or a stop's last pick): look back for fruit the picked ones hid (`look_back_m`),
survey when one is due (never more than the survey spacing past the last, so the surveys' reliable views
overlap), else apply Shi's rule (stop_rule.plan_next_stop) to the fruit map's candidates: pick here, drive
to the next stop (not past the survey limit), advance by the spacing when nothing is in reach, or leave
the aisle at its end.

A fruit the reach check refuses at its stop is left once for a later stop when it is well ahead of the
box's rear edge (the stop rule puts it there next; low fruit near the waist are reachable there), else
it gets one stop of its own within `reposition_max_m` (the nearest move both ways from which the check
passes, `reposition_margin_m` to spare), else it fails UNREACHABLE.
Tests: tests/unit/test_planning_harvest.py (look-back, reach and reposition tests), test_planning_stop_rule.py.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from picker_core.planning.config import HarvestConfig
from picker_core.planning.cruise import Leg
from picker_core.planning.fruit_map import FruitMap, Track
from picker_core.planning.stop_rule import Candidate, lift_interval, plan_next_stop, window_at

# A fruit the arm cannot reach from a stop is left for the next one only if that stop can bring it this much
# closer to the pick box's rear edge (m).
DEFER_MIN_AHEAD_M = 0.05
REACH_SHIFT_STEP_M = 0.01  # the reposition search's step along the aisle

ReachCheck = Callable[[NDArray[np.float64]], "str | None"]


class Action(Enum):
    LOOK_BACK = "look_back"  # drive back to target_s and survey there
    SURVEY = "survey"  # survey here
    PICK = "pick"  # pick `picks` from here
    DRIVE = "drive"  # drive to target_s, then pick `picks`; `sweep`: survey on the way
    LEAVE = "leave"  # the aisle is done: the next leg


@dataclass(frozen=True)
class Decision:
    action: Action
    target_s: float = 0.0
    picks: tuple[str, ...] = ()
    sweep: bool = False


class Relocation(Enum):
    DEFER = "defer"  # leave it for a later stop
    SHIFT = "shift"  # a stop of its own
    FAIL = "fail"  # UNREACHABLE


class StopPlanner:
    def __init__(self, config: HarvestConfig, fruit_map: FruitMap, legs: Sequence[Leg],
                 reach_check: ReachCheck | None) -> None:
        self.config = config
        self.fruit_map = fruit_map
        self.legs = list(legs)
        self.reach_check = reach_check
        self._look_backs: dict[tuple[int, int], int] = {}  # (leg, stop s in cm) -> look-backs done
        self._repositioned: set[str] = set()  # tracks given a stop of their own once (reposition_max_m)
        self._deferred: set[str] = set()  # tracks left once for a stop that puts them at the box's rear

    @property
    def repositions(self) -> int:
        """Stops of their own given to fruit out of reach from theirs (reposition_max_m)."""
        return len(self._repositioned)

    # ------------------------------------------------------------------ at rest
    def decide(self, leg: Leg, leg_index: int, s: float, last_survey_s: float | None, picked_since_survey: bool,
               may_sweep: bool) -> Decision:
        """The next move of a robot at rest at `s` on the aisle `leg` (index `leg_index`)."""
        c = self.config
        end = leg.line.length
        if c.look_back_m > 0 and picked_since_survey:
            key = (leg_index, int(round(s * 100)))
            back = max(0.0, s - c.look_back_m)
            if self._look_backs.get(key, 0) < c.max_look_backs and back < s - c.stop_tolerance_m:
                self._look_backs[key] = self._look_backs.get(key, 0) + 1
                return Decision(Action.LOOK_BACK, back)
        due = last_survey_s is None or s >= last_survey_s + c.spacing_m - c.stop_tolerance_m
        if due and not may_sweep:
            return Decision(Action.SURVEY)
        assert last_survey_s is not None  # may_sweep needs a survey on this leg
        # Survey on the next drive: when due, or due within the lead (the sweep's later views come further on).
        sweep = may_sweep and s >= last_survey_s + c.spacing_m - max(c.moving_survey_lead_m, c.stop_tolerance_m)
        cands = self.candidates(leg, s)
        box = c.planning_box
        plan = plan_next_stop(cands, box)
        survey_limit = s + c.spacing_m if sweep else last_survey_s + c.spacing_m
        if may_sweep:
            # The surveys falling due on the way are swept while driving (HarvestManager.step).
            survey_limit += (c.max_sweeps_per_drive - 1) * c.spacing_m
        if plan is not None:
            stop_abs = s + plan.stop_x
            window = plan
            if stop_abs > max(end, s):  # clamp to the aisle end (or here, beyond it)
                stop_abs = max(end, s)
                window = window_at(cands, stop_abs - s, box)
            elif stop_abs < s:  # A lies in the margin behind the planning box: pick it from here
                stop_abs = s
                window = window_at(cands, 0.0, c.box, c.stop_tolerance_m)
            if abs(stop_abs - s) <= c.stop_tolerance_m:
                if window.shi_order:
                    return Decision(Action.PICK, s, tuple(window.shi_order))
                # Clamped at the aisle end with nothing in reach: as if there were no plan.
            else:
                target = min(stop_abs, survey_limit)
                if target <= s + c.stop_tolerance_m:
                    return Decision(Action.SURVEY)
                picks = tuple(window.shi_order) if target == stop_abs else ()
                return Decision(Action.DRIVE, target, picks, sweep)
        # No fruit to plan for: advance by the survey spacing, or leave the aisle.
        if s >= end - c.stop_tolerance_m:
            return Decision(Action.LEAVE)
        target = min(s + c.spacing_m, survey_limit, end)
        if target > s + c.stop_tolerance_m:
            return Decision(Action.DRIVE, target, (), sweep)
        return Decision(Action.SURVEY)

    def candidates(self, leg: Leg, s_robot: float) -> list[Candidate]:
        """Pickable tracks in the current aisle's pick band (and its work band, when a fleet split the rows),
        ahead of the pick box's rear edge, in the arm base frame at the robot's current s (x along the aisle,
        y left, z above the arm base at lift 0)."""
        c = self.config
        ax, ay, az = c.arm_base_in_base_link
        out: list[Candidate] = []
        for tr in self.fruit_map.tracks():
            if not self.fruit_map.pickable(tr):
                continue
            pr = leg.line.project(float(tr.position[0]), float(tr.position[1]))
            if leg.band is not None and not leg.band[0] <= pr.lateral <= leg.band[1]:
                continue  # another aisle's side of the row
            x, y, z = pr.s - s_robot - ax, pr.lateral - ay, float(tr.position[2]) - az
            if self.outside_pick_band(y, z):
                continue
            if x < c.box.x_min - c.stop_tolerance_m or pr.s > leg.line.length + c.box.x_max:
                continue  # passed, or beyond the aisle end
            out.append(Candidate(tr.id, x, y, z))
        return out

    def outside_pick_band(self, y: float, z: float) -> str:
        """Why a fruit at lateral y and height z above the arm base at lift 0 (m) can never be in a pick
        window ('' when it can)."""
        c = self.config
        if not c.box.lateral_ok(y, c.lateral_slack_m):
            return f"lateral {abs(y):.2f} m from the arm base: outside the pick box"
        if lift_interval(z, c.box, c.lift_range) is None:
            return f"height {z:.2f} m above the arm base at lift 0: outside the lift range"
        return ""

    def never_sent_reason(self, tr: Track) -> str:
        """At the end of the harvest, why a pickable track was never sent."""
        ax, ay, az = self.config.arm_base_in_base_link
        aisles = [leg for leg in self.legs if leg.aisle is not None]
        if aisles:
            leg, pr = min(((leg, leg.line.project(float(tr.position[0]), float(tr.position[1]))) for leg in aisles),
                          key=lambda lp: abs(lp[1].lateral))
            if leg.band is not None and not leg.band[0] <= pr.lateral <= leg.band[1]:
                return "another aisle's side of the row (outside the work band)"
            why = self.outside_pick_band(pr.lateral - ay, float(tr.position[2]) - az)
            if why:
                return why
        return "never inside a pick window"

    # ------------------------------------------------------------------ a fruit out of reach
    def relocate(self, fid: str, p_base: NDArray[np.float64], s_now: float | None,
                 leg: Leg | None) -> tuple[Relocation, float]:
        """Where to pick the fruit `fid` (at `p_base` in base_link) that the reach check refused from here:
        (DEFER, 0), (SHIFT, the move along the aisle to its own stop, m) or (FAIL, 0)."""
        c = self.config
        ahead_of_rear = p_base[0] - c.arm_base_in_base_link[0] - c.planning_box.x_min
        if fid not in self._deferred and ahead_of_rear > DEFER_MIN_AHEAD_M:
            self._deferred.add(fid)
            return Relocation.DEFER, 0.0
        shift = None if fid in self._repositioned or s_now is None else self._reach_shift(p_base, s_now, leg)
        if shift is not None and s_now is not None:
            self._repositioned.add(fid)
            return Relocation.SHIFT, shift
        return Relocation.FAIL, 0.0

    def _reach_shift(self, p_base: NDArray[np.float64], s_now: float, leg: Leg | None) -> float | None:
        """The smallest move along the aisle (m, + = forward) from `s_now` within reposition_max_m, inside the
        aisle, from which the reach check passes for a target at `p_base` (base_link, m), and still passes
        reposition_margin_m short of it (a stop or estimate error back toward where it failed); None if there is
        none."""
        c = self.config
        if self.reach_check is None or c.reposition_max_m <= 0 or leg is None:
            return None
        check = self.reach_check
        step = REACH_SHIFT_STEP_M
        reachable: dict[int, bool] = {}  # per move in steps: each candidate is also the "short" of a later one

        def ok(k: int) -> bool:
            if k not in reachable:
                # Moving the robot by +d along its heading moves the target by -d in base_link x.
                reachable[k] = check(p_base - np.array([k * step, 0.0, 0.0])) is None
            return reachable[k]

        margin = int(round(c.reposition_margin_m / step))
        for k in range(1, int(round(c.reposition_max_m / step)) + 1):  # bounded: nearest first, both ways
            for sign in (1, -1):
                if not 0.0 <= s_now + sign * k * step <= leg.line.length:
                    continue
                if ok(sign * k) and ok(sign * max(k - margin, 0)):
                    return sign * k * step
        return None
