"""When the lift may move and a drive may start, from what the arm says (arm/servo_state phases).

The arm may end a pick over the bin and stow itself afterwards (arm_servo `stow_after_pick`): the lift, which
carries the arm, moves (survey, pre-move) only once the arm says it is at rest; a drive may start while it
stows after a successful pick (the arm moves above the robot), not after a failed one (it may still be in
the canopy). An arm that never says so holds things up for at most arm_idle_timeout_s after a result.
Tests: tests/unit/test_planning_harvest.py (StowingStandIn).
"""

from __future__ import annotations

from picker_core.planning.config import HarvestConfig
from picker_core.servo.pick_fsm import ARM_AT_REST, ARM_HOME, ARM_STOWING

# arm/servo_state phases of an arm at rest ("done": also an arm that retreats inside its Pick)
ARM_IDLE_PHASES = (ARM_HOME, ARM_AT_REST)


class ArmGate:
    def __init__(self, config: HarvestConfig) -> None:
        self.config = config
        self.phase: str | None = None  # latest arm/servo_state phase (None: never heard)
        self._t_result: float | None = None  # latest pick result, and whether it was OK
        self._result_ok = False
        self._timed_out = False
        self.timeouts = 0  # results after which the arm was not at rest within arm_idle_timeout_s

    @property
    def folded(self) -> bool:
        """The arm says it is folded at home ("idle"): not "done" (an arm that retreats itself, or one a cancel
        left where it stopped, perhaps in the canopy). Only then is it pre-moved."""
        return self.phase == ARM_HOME

    def on_phase(self, phase: str) -> None:
        self.phase = phase

    def on_result(self, t_s: float, ok: bool) -> None:
        """A pick result came at `t_s` (successful or not): the arm stows next."""
        self._t_result, self._result_ok, self._timed_out = t_s, ok, False

    def ready(self, t_s: float, driving: bool = False) -> bool:
        """May the lift move (driving False) or the chassis start a drive (driving True)?"""
        c = self.config
        if not c.wait_for_arm_idle or self.phase is None or self.phase in ARM_IDLE_PHASES:
            return True
        if driving and c.drive_while_stowing and self._result_ok and self.phase == ARM_STOWING:
            return True
        if self._t_result is not None and t_s - self._t_result > c.arm_idle_timeout_s:
            if not self._timed_out:
                self._timed_out = True
                self.timeouts += 1
            return True
        return False
