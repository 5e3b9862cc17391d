"""Gripper trigger state machine (Shi's photoelectric switch, Mehta's proximity stop), pure and clock-free.

The gripper closes only when the arm has armed it and the beam has been blocked for `debounce_count`
consecutive readings; the grasp is confirmed from the finger positions alone ("a fruit between the
fingers" = the fingers stopped before closing fully). No simulator truth enters here, so the same logic
runs on a real robot. Every call passes the time `t_s` (seconds, any monotonic clock, e.g. ROS time).

States (values equal the picker_interfaces/GripperState constants):

    OPEN       fingers commanded open; the beam is ignored.
    ARMED      fingers open; the arm is at the fruit. N consecutive blocked readings -> CLOSING.
    CLOSING    fingers commanded closed. They must stall with closure in
               [contact_closure_min, fruit_closure_max] -> HOLDING; passing fruit_closure_max (closed on
               nothing), stalling below contact_closure_min (did not move), the close timeout or silent
               finger readings -> FAULT (fingers reopen).
    HOLDING    fingers commanded closed; closure passing fruit_closure_max (fruit slipped out) -> FAULT;
               release -> RELEASING; disarm (abort, e.g. the arm's pick failed) -> RELEASING too.
    RELEASING  fingers commanded open; closure <= open_closure_max -> OPEN; release timeout -> FAULT.
    FAULT      fingers commanded open; arm(True) -> ARMED or arm(False) -> OPEN, once the fingers are open.

Requests (`request_arm`, `request_release`) that make no sense in the current state are refused with a
reason and leave the state unchanged; requests that are already satisfied (arm while armed) are
accepted as no-ops. Finger closure is 0 (open) .. 1 (fully closed, `finger_travel` per finger).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum

from picker_core.params import ParameterError, param


class GripperFsmError(ValueError):
    """Invalid gripper configuration or input (the message carries the offending value)."""


class BeamReadingError(GripperFsmError):
    """A photoelectric Range reading that does not follow REP 117 fixed-distance semantics."""


class ClockJumpError(GripperFsmError):
    """The time passed went backwards (a simulator reset): the caller may `reset` and go on."""


class GripperState(IntEnum):
    OPEN = 0
    ARMED = 1
    CLOSING = 2
    HOLDING = 3
    RELEASING = 4
    FAULT = 5


# Event kind of every legal edge (published as picker_interfaces/Event kinds by the gripper node).
EDGE_KINDS: dict[tuple[GripperState, GripperState], str] = {
    (GripperState.OPEN, GripperState.ARMED): "armed",
    (GripperState.ARMED, GripperState.OPEN): "disarmed",
    (GripperState.ARMED, GripperState.CLOSING): "closing",
    (GripperState.CLOSING, GripperState.HOLDING): "grasped",
    (GripperState.CLOSING, GripperState.FAULT): "grasp_failed",
    (GripperState.CLOSING, GripperState.RELEASING): "aborted",
    (GripperState.HOLDING, GripperState.RELEASING): "releasing",
    (GripperState.HOLDING, GripperState.FAULT): "fruit_lost",
    (GripperState.RELEASING, GripperState.OPEN): "released",
    (GripperState.RELEASING, GripperState.FAULT): "release_failed",
    (GripperState.FAULT, GripperState.OPEN): "fault_cleared",
    (GripperState.FAULT, GripperState.ARMED): "armed",
    (GripperState.OPEN, GripperState.HOLDING): "resumed_holding",  # a restarted node found a fruit held
}

# Fingers are commanded closed in these states, open in all others.
_CLOSED_STATES = frozenset({GripperState.CLOSING, GripperState.HOLDING})


@dataclass(frozen=True)
class GripperFsmConfig:
    """Thresholds; closures are fractions of `finger_travel` (0 open .. 1 fully closed). The gripper node
    declares them as its parameters, all dynamic (GripperFsm reads `config` at every use); the cross-field
    rules are checked on construction, so a run-time change that breaks one is refused."""

    debounce_count: int = field(default=3, metadata=param(
        "consecutive blocked beam readings before closing", range=(1, 100), dynamic=True))
    open_closure_max: float = field(default=0.05, metadata=param(
        "finger closure (0 open .. 1 closed) at or below which the fingers count as open", range=(0.0, 0.5),
        dynamic=True))
    contact_closure_min: float = field(default=0.08, metadata=param(
        "a stall below this closure means the fingers did not move", range=(0.0, 0.9), dynamic=True))
    # Closing past this means nothing (or only a leaf) is in between.
    fruit_closure_max: float = field(default=0.85, metadata=param(
        "closing past this closure means nothing is between the fingers", range=(0.05, 0.99), dynamic=True))
    stall_tolerance: float = field(default=0.01, metadata=param(
        "closure change that still counts as stopped", range=(1e-4, 0.2), dynamic=True))
    stall_time_s: float = field(default=0.15, metadata=param(
        "fingers stopped this long (s) = resting on the fruit", range=(0.01, 5.0), dynamic=True))
    close_timeout_s: float = field(default=1.5, metadata=param(
        "CLOSING -> FAULT after this (s)", range=(0.05, 30.0), dynamic=True))
    release_timeout_s: float = field(default=1.5, metadata=param(
        "RELEASING -> FAULT after this (s)", range=(0.05, 30.0), dynamic=True))
    finger_timeout_s: float = field(default=0.5, metadata=param(
        "finger readings older than this (s) while closing/releasing -> FAULT", range=(0.01, 10.0), dynamic=True))

    def __post_init__(self) -> None:
        if self.debounce_count < 1:
            raise GripperFsmError(f"debounce_count must be >= 1, got {self.debounce_count}")
        if not 0.0 <= self.open_closure_max < self.contact_closure_min < self.fruit_closure_max < 1.0:
            raise GripperFsmError(
                "need 0 <= open_closure_max < contact_closure_min < fruit_closure_max < 1, got "
                f"{self.open_closure_max}, {self.contact_closure_min}, {self.fruit_closure_max}"
            )
        for name in ("stall_tolerance", "stall_time_s", "close_timeout_s", "release_timeout_s",
                     "finger_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise GripperFsmError(f"{name} must be finite and > 0, got {v}")
        if self.stall_time_s >= self.close_timeout_s:
            raise GripperFsmError(
                f"stall_time_s ({self.stall_time_s}) must be shorter than "
                f"close_timeout_s ({self.close_timeout_s})"
            )


@dataclass(frozen=True)
class GripperGeometry:
    """Finger travel open -> closed and the photoelectric trigger distance (m); NaN = robot.yaml's. The
    gripper node declares them as its parameters (no descriptor range: NaN must pass)."""

    finger_travel_m: float = field(default=math.nan, metadata=param(
        "finger travel open -> closed (m, > 0); NaN = robot.yaml gripper.finger_travel", allow_nan=True))
    beam_trigger_distance_m: float = field(default=math.nan, metadata=param(
        "fixed distance of the photoelectric switch (m, > 0); NaN = robot.yaml gripper.beam_trigger_distance",
        allow_nan=True))

    def resolved(self, robot: Callable[[], tuple[float, float]]) -> GripperGeometry:
        """NaN values replaced by robot() = (finger_travel, beam_trigger_distance), called only when needed;
        ParameterError naming a value that is not > 0."""
        travel, trigger = self.finger_travel_m, self.beam_trigger_distance_m
        if math.isnan(travel) or math.isnan(trigger):
            robot_travel, robot_trigger = robot()
            travel = robot_travel if math.isnan(travel) else travel
            trigger = robot_trigger if math.isnan(trigger) else trigger
        for name, v in (("finger_travel_m", travel), ("beam_trigger_distance_m", trigger)):
            if not (math.isfinite(v) and v > 0.0):
                raise ParameterError(f"parameter '{name}': must be > 0 (or NaN for robot.yaml), got {v}")
        return GripperGeometry(float(travel), float(trigger))


@dataclass(frozen=True)
class Transition:
    t_s: float
    source: GripperState
    target: GripperState
    kind: str  # see EDGE_KINDS
    reason: str


@dataclass(frozen=True)
class RequestResult:
    accepted: bool
    message: str
    transitions: tuple[Transition, ...] = ()


def finger_closure(left_m: float, right_m: float, finger_travel_m: float) -> float:
    """Mean closure 0 (open) .. 1 (closed) of two prismatic fingers (0 = open, travel = fully closed)."""
    if not (math.isfinite(finger_travel_m) and finger_travel_m > 0.0):
        raise GripperFsmError(f"finger_travel must be finite and > 0, got {finger_travel_m}")
    if not (math.isfinite(left_m) and math.isfinite(right_m)):
        raise GripperFsmError(f"finger positions must be finite, got left={left_m} right={right_m}")
    return 0.5 * (left_m + right_m) / finger_travel_m


def beam_from_range(
    range_m: float, min_range_m: float, max_range_m: float, radiation_type: int, *,
    expected_distance_m: float, infrared: int = 1, tolerance_m: float = 1e-4,
) -> bool:
    """REP 117 fixed-distance ranger -> True when blocked (range -inf), False when clear (+inf).

    Raises BeamReadingError for NaN or finite ranges, a wrong radiation type, or min/max range that is not
    the fixed trigger distance.
    """
    if radiation_type != infrared:
        raise BeamReadingError(f"radiation_type {radiation_type} is not INFRARED ({infrared})")
    for name, v in (("min_range", min_range_m), ("max_range", max_range_m)):
        if not (math.isfinite(v) and abs(v - expected_distance_m) <= tolerance_m):
            raise BeamReadingError(
                f"{name} {v} is not the fixed trigger distance {expected_distance_m} (REP 117 fixed ranger)"
            )
    if math.isnan(range_m):
        raise BeamReadingError("range is NaN")
    if range_m == -math.inf:
        return True
    if range_m == math.inf:
        return False
    raise BeamReadingError(f"range {range_m} is finite; a fixed-distance ranger reports -inf or +inf")


class GripperFsm:
    """The state machine; see the module docstring. Not thread-safe (the node serialises calls)."""

    def __init__(self, config: GripperFsmConfig | None = None, t0_s: float = 0.0) -> None:
        self.config = config if config is not None else GripperFsmConfig()
        self._clear(float(t0_s))

    def _clear(self, t0_s: float) -> None:
        self._state = GripperState.OPEN
        self._t_last = float(t0_s)
        self._t_entered = float(t0_s)
        self._detail = "initial"
        self._blocked_count = 0
        self._beam_blocked: bool | None = None
        self._closure: float | None = None
        self._t_closure: float | None = None
        # Stall detector: the last time the closure moved by more than stall_tolerance, and where to.
        self._moved_t = float(t0_s)
        self._moved_closure: float | None = None

    # ---------------------------------------------------------------- read-only state
    @property
    def state(self) -> GripperState:
        return self._state

    @property
    def detail(self) -> str:
        """Reason of the last transition."""
        return self._detail

    @property
    def command_closure(self) -> float:
        """Finger command: 1.0 closed in CLOSING/HOLDING, else 0.0 open."""
        return 1.0 if self._state in _CLOSED_STATES else 0.0

    @property
    def beam_blocked(self) -> bool | None:
        """Last beam reading; None before the first one."""
        return self._beam_blocked

    @property
    def closure(self) -> float | None:
        """Last finger closure; None before the first reading."""
        return self._closure

    @property
    def blocked_count(self) -> int:
        return self._blocked_count

    # ---------------------------------------------------------------- requests
    def request_arm(self, t_s: float, armed: bool) -> RequestResult:
        """gripper/arm (SetBool). True arms (OPEN/FAULT -> ARMED), False disarms (ARMED/FAULT -> OPEN;
        CLOSING/HOLDING -> RELEASING: an abort opens the fingers, so a failed pick never leaves the gripper
        closed and unable to re-arm)."""
        self._advance_time(t_s)
        s = self._state
        if armed:
            if s == GripperState.ARMED:
                return RequestResult(True, "already armed")
            if s in (GripperState.OPEN, GripperState.FAULT):
                refusal = self._fingers_not_open_reason()
                if refusal is not None:
                    return RequestResult(False, f"cannot arm in {s.name}: {refusal}")
                return self._accept(t_s, GripperState.ARMED, "armed by request")
            return RequestResult(False, f"cannot arm in {s.name}" + (
                ": holding a fruit, release it first" if s == GripperState.HOLDING else ""))
        if s == GripperState.OPEN:
            return RequestResult(True, "already disarmed")
        if s == GripperState.RELEASING:
            return RequestResult(True, "already opening")
        if s == GripperState.ARMED:
            return self._accept(t_s, GripperState.OPEN, "disarmed by request")
        if s == GripperState.CLOSING:
            return self._accept(t_s, GripperState.RELEASING, "disarmed while closing: reopening")
        if s == GripperState.FAULT:
            refusal = self._fingers_not_open_reason()
            if refusal is not None:
                return RequestResult(False, f"cannot clear FAULT: {refusal}")
            return self._accept(t_s, GripperState.OPEN, f"fault acknowledged ({self._detail})")
        return self._accept(t_s, GripperState.RELEASING, "disarmed while holding: opening (fruit let go)")

    def request_release(self, t_s: float) -> RequestResult:
        """gripper/release (Trigger): HOLDING -> RELEASING; refused in every other state."""
        self._advance_time(t_s)
        if self._state != GripperState.HOLDING:
            return RequestResult(False, f"cannot release in {self._state.name}: not holding a fruit")
        return self._accept(t_s, GripperState.RELEASING, "release requested")

    # ---------------------------------------------------------------- sensor inputs
    def on_beam(self, t_s: float, blocked: bool) -> tuple[Transition, ...]:
        """One photoelectric reading (already validated, see beam_from_range)."""
        self._advance_time(t_s)
        self._beam_blocked = bool(blocked)
        if self._state != GripperState.ARMED:
            self._blocked_count = 0
            return ()
        self._blocked_count = self._blocked_count + 1 if blocked else 0
        if self._blocked_count >= self.config.debounce_count:
            return (self._enter(t_s, GripperState.CLOSING,
                                f"beam blocked for {self._blocked_count} consecutive readings"),)
        return ()

    def on_fingers(self, t_s: float, closure: float) -> tuple[Transition, ...]:
        """One finger reading (mean closure, see finger_closure)."""
        if not math.isfinite(closure):
            raise GripperFsmError(f"finger closure must be finite, got {closure}")
        self._advance_time(t_s)
        self._closure = float(closure)
        self._t_closure = t_s
        if self._moved_closure is None or abs(closure - self._moved_closure) > self.config.stall_tolerance:
            self._moved_closure = float(closure)
            self._moved_t = t_s
        return self._evaluate(t_s)

    def tick(self, t_s: float) -> tuple[Transition, ...]:
        """Time passes without a reading: timeouts."""
        self._advance_time(t_s)
        return self._evaluate(t_s)

    def resume(self, t_s: float, closure: float) -> tuple[Transition, ...]:
        """Start-up of a (re)started node from the first finger reading: fingers resting closed on something
        (closure in [contact_closure_min, fruit_closure_max]) hold a fruit: HOLDING, so the fingers stay closed
        (opening them would drop it); anything else stays OPEN."""
        tr = self.on_fingers(t_s, closure)
        c = self.config
        if self._state == GripperState.OPEN and c.contact_closure_min <= closure <= c.fruit_closure_max:
            return (*tr, self._enter(t_s, GripperState.HOLDING,
                                     f"resumed: fingers closed at {closure:.2f} on something (a fruit held)"))
        return tr

    def reset(self, t_s: float, reason: str) -> tuple[Transition, ...]:
        """Back to OPEN after a clock jump or restart (the only way to leave HOLDING without release)."""
        if not math.isfinite(t_s):
            raise GripperFsmError(f"time must be finite, got {t_s}")
        source = self._state
        self._clear(float(t_s))
        self._detail = f"reset: {reason}"
        if source == GripperState.OPEN:
            return ()
        return (Transition(t_s, source, GripperState.OPEN, "reset", self._detail),)

    # ---------------------------------------------------------------- internals
    def _advance_time(self, t_s: float) -> None:
        if not math.isfinite(t_s):
            raise GripperFsmError(f"time must be finite, got {t_s}")
        if t_s < self._t_last - 1e-9:
            raise ClockJumpError(f"time went backwards: {t_s:.6f} s < {self._t_last:.6f} s")
        self._t_last = max(self._t_last, t_s)

    def _fingers_not_open_reason(self) -> str | None:
        if self._closure is None:
            return "no finger position reading yet"
        if self._closure > self.config.open_closure_max:
            return f"fingers not open yet (closure {self._closure:.2f} > {self.config.open_closure_max:.2f})"
        return None

    def _accept(self, t_s: float, target: GripperState, reason: str) -> RequestResult:
        tr = self._enter(t_s, target, reason)
        return RequestResult(True, reason, (tr,))

    def _enter(self, t_s: float, target: GripperState, reason: str) -> Transition:
        kind = EDGE_KINDS.get((self._state, target))
        if kind is None:  # a programming error, never a user input
            raise GripperFsmError(f"illegal transition {self._state.name} -> {target.name}")
        tr = Transition(t_s, self._state, target, kind, reason)
        self._state = target
        self._t_entered = t_s
        self._detail = reason
        self._blocked_count = 0
        # The stall detector restarts on every entry: fingers at rest before a close are not a stall.
        self._moved_t = t_s
        self._moved_closure = self._closure
        return tr

    def _finger_silence(self, t_s: float) -> float:
        """Age of the newest finger reading (s), counted from the state entry when none arrived since."""
        since = self._t_entered if self._t_closure is None else max(self._t_closure, self._t_entered)
        return t_s - since

    def _evaluate(self, t_s: float) -> tuple[Transition, ...]:
        c = self.config
        s = self._state
        closure = self._closure
        in_state = t_s - self._t_entered
        if s == GripperState.CLOSING:
            if closure is not None and closure > c.fruit_closure_max:
                return (self._enter(t_s, GripperState.FAULT,
                                    f"closed on nothing: closure {closure:.2f} > {c.fruit_closure_max:.2f}"),)
            # Stopped = readings (not just the clock) span stall_time_s without moving: silence is no stall.
            stalled = self._t_closure is not None and self._t_closure - self._moved_t >= c.stall_time_s
            if stalled and closure is not None and closure >= c.contact_closure_min:
                return (self._enter(t_s, GripperState.HOLDING,
                                    f"fingers stopped at closure {closure:.2f}: fruit between the fingers"),)
            silence = self._finger_silence(t_s)
            if silence > c.finger_timeout_s:
                return (self._enter(t_s, GripperState.FAULT,
                                    f"no finger position for {silence:.2f} s while closing"),)
            if in_state >= c.close_timeout_s:
                shown = "unknown" if closure is None else f"{closure:.2f}"
                why = "fingers did not move" if closure is None or closure < c.contact_closure_min else (
                    "fingers still moving")
                return (self._enter(t_s, GripperState.FAULT,
                                    f"{why}: closure {shown} after {in_state:.2f} s"),)
        elif s == GripperState.HOLDING:
            if closure is not None and closure > c.fruit_closure_max:
                return (self._enter(t_s, GripperState.FAULT,
                                    f"fruit lost: closure {closure:.2f} > {c.fruit_closure_max:.2f}"),)
        elif s == GripperState.RELEASING:
            if closure is not None and closure <= c.open_closure_max and self._t_closure is not None \
                    and self._t_closure >= self._t_entered:
                return (self._enter(t_s, GripperState.OPEN, f"fingers open (closure {closure:.2f})"),)
            silence = self._finger_silence(t_s)
            if silence > c.finger_timeout_s:
                return (self._enter(t_s, GripperState.FAULT,
                                    f"no finger position for {silence:.2f} s while releasing"),)
            if in_state >= c.release_timeout_s:
                shown = "unknown" if closure is None else f"{closure:.2f}"
                return (self._enter(t_s, GripperState.FAULT,
                                    f"fingers did not open: closure {shown} after {in_state:.2f} s"),)
        return ()
