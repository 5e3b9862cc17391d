"""Every transition of the gripper state machine, bad sequences, and REP 117 beam parsing."""

from __future__ import annotations

import math

import pytest
from picker_core.gripper_fsm import (
    EDGE_KINDS,
    BeamReadingError,
    ClockJumpError,
    GripperFsm,
    GripperFsmConfig,
    GripperFsmError,
    GripperGeometry,
    GripperState,
    Transition,
    beam_from_range,
    finger_closure,
)
from picker_core.params import ParameterError, validate

S = GripperState
CFG = GripperFsmConfig()  # debounce 3, stall 0.15 s, close timeout 1.5 s
DT = 0.01  # finger/beam reading period (s)


class Rig:
    """Drives a GripperFsm with a simple finger model; records every transition."""

    def __init__(self, config: GripperFsmConfig = CFG) -> None:
        self.fsm = GripperFsm(config, t0_s=0.0)
        self.t = 0.0
        self.closure = 0.0
        self.log: list[Transition] = []

    def fingers(self, closure: float | None = None) -> None:
        self.t += DT
        if closure is not None:
            self.closure = closure
        self.log += self.fsm.on_fingers(self.t, self.closure)

    def beam(self, blocked: bool) -> None:
        self.t += DT
        self.log += self.fsm.on_beam(self.t, blocked)

    def arm(self, armed: bool = True):  # noqa: ANN201
        res = self.fsm.request_arm(self.t, armed)
        self.log += res.transitions
        return res

    def release(self):  # noqa: ANN201
        res = self.fsm.request_release(self.t)
        self.log += res.transitions
        return res

    def move_fingers(self, target: float, seconds: float, speed: float = 3.0) -> None:
        """Fingers move toward `target` at `speed` closure/s, one reading every DT."""
        for _ in range(int(round(seconds / DT))):
            step = max(-speed * DT, min(speed * DT, target - self.closure))
            self.fingers(self.closure + step)

    def to_armed(self) -> None:
        self.fingers(0.0)
        assert self.arm().accepted
        assert self.fsm.state == S.ARMED

    def to_closing(self) -> None:
        self.to_armed()
        for _ in range(CFG.debounce_count):
            self.beam(True)
        assert self.fsm.state == S.CLOSING

    def to_holding(self, fruit_closure: float = 0.3) -> None:
        self.to_closing()
        self.move_fingers(fruit_closure, 0.5)
        assert self.fsm.state == S.HOLDING, self.fsm.detail

    def kinds(self) -> list[str]:
        return [tr.kind for tr in self.log]


# ------------------------------------------------------------------ happy path
def test_initial_state_is_open_with_fingers_commanded_open() -> None:
    fsm = GripperFsm()
    assert fsm.state == S.OPEN
    assert fsm.command_closure == 0.0
    assert fsm.beam_blocked is None and fsm.closure is None


def test_full_cycle_open_armed_closing_holding_releasing_open() -> None:
    r = Rig()
    r.to_holding(0.3)
    assert r.fsm.command_closure == 1.0
    assert "fruit between the fingers" in r.fsm.detail
    res = r.release()
    assert res.accepted and r.fsm.state == S.RELEASING and r.fsm.command_closure == 0.0
    r.move_fingers(0.0, 0.3)
    assert r.fsm.state == S.OPEN
    assert r.kinds() == ["armed", "closing", "grasped", "releasing", "released"]


def test_holding_needs_the_fingers_to_stop_for_the_stall_time() -> None:
    r = Rig()
    r.to_closing()
    r.move_fingers(0.3, 0.1)  # 3 closure/s reaches 0.3 after 0.1 s
    t_reached = r.t
    while r.fsm.state == S.CLOSING and r.t < t_reached + 1.0:
        r.fingers()
    assert r.fsm.state == S.HOLDING
    assert r.t - t_reached == pytest.approx(CFG.stall_time_s, abs=2 * DT)


def test_debounce_needs_n_consecutive_blocked_readings() -> None:
    r = Rig()
    r.to_armed()
    for _ in range(CFG.debounce_count - 1):
        r.beam(True)
    r.beam(False)  # one clear reading restarts the count
    for _ in range(CFG.debounce_count - 1):
        r.beam(True)
    assert r.fsm.state == S.ARMED and r.fsm.blocked_count == CFG.debounce_count - 1
    r.beam(True)
    assert r.fsm.state == S.CLOSING
    assert f"{CFG.debounce_count} consecutive" in r.fsm.detail


@pytest.mark.parametrize("state", ["open", "holding", "fault", "releasing"])
def test_never_closes_unless_armed(state: str) -> None:
    r = Rig()
    r.fingers(0.0)
    if state == "holding":
        r.to_holding()
    elif state == "fault":
        r.to_closing()
        r.move_fingers(1.0, 0.5)
        assert r.fsm.state == S.FAULT
    elif state == "releasing":
        r.to_holding()
        r.release()
    before = r.fsm.state
    n = len(r.log)
    for _ in range(20):
        r.beam(True)
    assert r.fsm.state == before
    assert len(r.log) == n
    assert r.fsm.command_closure == (1.0 if before == S.HOLDING else 0.0)


# ------------------------------------------------------------------ faults
def test_closing_on_nothing_faults_and_reopens() -> None:
    r = Rig()
    r.to_closing()
    r.move_fingers(1.0, 0.5)
    assert r.fsm.state == S.FAULT
    assert r.fsm.command_closure == 0.0
    assert r.fsm.detail.startswith("closed on nothing")
    assert r.kinds()[-1] == "grasp_failed"


def test_fingers_that_do_not_move_fault_at_the_close_timeout() -> None:
    r = Rig()
    r.to_closing()
    t0 = r.t
    while r.fsm.state == S.CLOSING and r.t < t0 + 3.0:
        r.fingers(0.0)
    assert r.fsm.state == S.FAULT
    assert r.fsm.detail.startswith("fingers did not move")
    assert r.t - t0 == pytest.approx(CFG.close_timeout_s, abs=2 * DT)


def test_fingers_still_moving_at_timeout_fault() -> None:
    r = Rig()
    r.to_closing()
    r.move_fingers(0.84, 2.0, speed=0.4)  # 0.4/s: 0.004 per reading > stall tolerance, never stops
    assert r.fsm.state == S.FAULT
    assert r.fsm.detail.startswith("fingers still moving")


def test_finger_silence_is_not_a_stall() -> None:
    r = Rig()
    r.to_closing()
    r.move_fingers(0.3, 0.1)
    t_last = r.t
    # No more finger readings: time passes only through tick.
    out = r.fsm.tick(t_last + CFG.stall_time_s + 0.05)
    assert out == () and r.fsm.state == S.CLOSING
    out = r.fsm.tick(t_last + CFG.finger_timeout_s + 0.01)
    assert [tr.target for tr in out] == [S.FAULT]
    assert "no finger position" in out[0].reason


def test_closing_without_any_finger_reading_since_entry_faults() -> None:
    r = Rig()
    r.to_closing()
    out = r.fsm.tick(r.t + CFG.finger_timeout_s + 0.01)
    assert [tr.kind for tr in out] == ["grasp_failed"]


def test_fruit_slipping_out_while_holding_faults() -> None:
    r = Rig()
    r.to_holding(0.3)
    r.move_fingers(1.0, 0.5)
    assert r.fsm.state == S.FAULT
    assert r.kinds()[-1] == "fruit_lost"
    assert r.fsm.command_closure == 0.0


def test_holding_survives_finger_silence() -> None:
    r = Rig()
    r.to_holding(0.3)
    assert r.fsm.tick(r.t + 10.0) == ()
    assert r.fsm.state == S.HOLDING


def test_release_timeout_faults() -> None:
    r = Rig()
    r.to_holding(0.3)
    r.release()
    t0 = r.t
    while r.fsm.state == S.RELEASING and r.t < t0 + 3.0:
        r.fingers(0.3)  # fingers stuck
    assert r.fsm.state == S.FAULT
    assert r.kinds()[-1] == "release_failed"
    assert r.t - t0 == pytest.approx(CFG.release_timeout_s, abs=2 * DT)


def test_releasing_needs_a_fresh_open_reading() -> None:
    r = Rig()
    r.to_holding(0.3)
    r.release()
    r.fsm.tick(r.t + 0.05)
    assert r.fsm.state == S.RELEASING  # the last reading (0.3) predates the request


def test_releasing_with_silent_fingers_faults() -> None:
    r = Rig()
    r.to_holding(0.3)
    r.release()
    out = r.fsm.tick(r.t + CFG.finger_timeout_s + 0.01)
    assert [tr.kind for tr in out] == ["release_failed"]


# ------------------------------------------------------------------ requests and bad sequences
def test_arm_refused_before_any_finger_reading() -> None:
    fsm = GripperFsm()
    res = fsm.request_arm(0.1, True)
    assert not res.accepted and "no finger position" in res.message
    assert fsm.state == S.OPEN and res.transitions == ()


def test_disarm_from_armed_and_abort_while_closing() -> None:
    r = Rig()
    r.to_armed()
    res = r.arm(False)
    assert res.accepted and r.fsm.state == S.OPEN and r.kinds()[-1] == "disarmed"
    r.to_closing()
    res = r.arm(False)
    assert res.accepted and r.fsm.state == S.RELEASING and r.kinds()[-1] == "aborted"
    r.move_fingers(0.0, 0.3)
    assert r.fsm.state == S.OPEN


def test_disarm_while_holding_aborts_by_opening() -> None:
    r = Rig()
    r.to_holding()
    res = r.arm(False)
    assert res.accepted and r.fsm.state == S.RELEASING and r.fsm.command_closure == 0.0
    assert "disarmed while holding" in r.fsm.detail
    r.move_fingers(0.0, 0.3)
    assert r.fsm.state == S.OPEN and r.arm(True).accepted


def test_fault_is_cleared_by_arm_request_only_when_fingers_are_open() -> None:
    r = Rig()
    r.to_closing()
    r.move_fingers(1.0, 0.4)
    assert r.fsm.state == S.FAULT
    res = r.arm(True)
    assert not res.accepted and "fingers not open" in res.message and r.fsm.state == S.FAULT
    res = r.arm(False)
    assert not res.accepted and r.fsm.state == S.FAULT
    r.move_fingers(0.0, 0.5)
    assert r.fsm.state == S.FAULT  # FAULT is sticky until acknowledged
    res = r.arm(True)
    assert res.accepted and r.fsm.state == S.ARMED


def test_fault_acknowledged_by_disarm_goes_open() -> None:
    r = Rig()
    r.to_closing()
    r.move_fingers(1.0, 0.4)
    r.move_fingers(0.0, 0.5)
    res = r.arm(False)
    assert res.accepted and r.fsm.state == S.OPEN and r.kinds()[-1] == "fault_cleared"


def test_satisfied_requests_are_noops() -> None:
    r = Rig()
    r.fingers(0.0)
    res = r.arm(False)
    assert res.accepted and res.transitions == () and r.fsm.state == S.OPEN
    r.to_armed()
    res = r.arm(True)
    assert res.accepted and res.transitions == () and res.message == "already armed"
    r.to_holding()
    r.release()
    res = r.arm(False)
    assert res.accepted and res.transitions == () and r.fsm.state == S.RELEASING


@pytest.mark.parametrize(
    ("setup", "request_name", "fragment"),
    [
        ("open", "release", "not holding"),
        ("armed", "release", "not holding"),
        ("closing", "release", "not holding"),
        ("releasing", "release", "not holding"),
        ("fault", "release", "not holding"),
        ("holding", "arm", "release it first"),
        ("closing", "arm", "cannot arm in CLOSING"),
        ("releasing", "arm", "cannot arm in RELEASING"),
    ],
)
def test_bad_sequences_are_refused_and_leave_the_state_unchanged(
    setup: str, request_name: str, fragment: str
) -> None:
    r = Rig()
    r.fingers(0.0)
    if setup == "armed":
        r.to_armed()
    elif setup == "closing":
        r.to_closing()
    elif setup == "holding":
        r.to_holding()
    elif setup == "releasing":
        r.to_holding()
        r.release()
    elif setup == "fault":
        r.to_closing()
        r.move_fingers(1.0, 0.5)
    before, command, detail = r.fsm.state, r.fsm.command_closure, r.fsm.detail
    if request_name == "release":
        res = r.release()
    else:
        res = r.arm(request_name == "arm")
    assert not res.accepted
    assert fragment in res.message
    assert res.transitions == ()
    assert (r.fsm.state, r.fsm.command_closure, r.fsm.detail) == (before, command, detail)


def test_every_legal_edge_is_reachable() -> None:
    edges: set[tuple[S, S]] = set()
    scenarios = [
        lambda r: (r.to_holding(), r.release(), r.move_fingers(0.0, 0.3)),
        lambda r: (r.to_armed(), r.arm(False)),
        lambda r: (r.to_closing(), r.arm(False)),
        lambda r: (r.to_closing(), r.move_fingers(1.0, 0.4), r.move_fingers(0.0, 0.4), r.arm(False)),
        lambda r: (r.to_closing(), r.move_fingers(1.0, 0.4), r.move_fingers(0.0, 0.4), r.arm(True)),
        lambda r: (r.to_holding(), r.move_fingers(1.0, 0.4)),
        lambda r: (r.to_holding(), r.release(), r.move_fingers(0.3, 2.0)),
    ]
    for run in scenarios:
        r = Rig()
        run(r)
        edges |= {(tr.source, tr.target) for tr in r.log}
        assert all(tr.kind == EDGE_KINDS[(tr.source, tr.target)] for tr in r.log)
    assert edges == set(EDGE_KINDS)


def test_a_leaf_crossing_the_beam_briefly_does_not_close() -> None:
    r = Rig()
    r.to_armed()
    for blocked in [False, True, True, False, False, True, False]:
        r.beam(blocked)
    assert r.fsm.state == S.ARMED


def test_a_leaf_blocking_long_enough_closes_then_faults_and_can_rearm() -> None:
    r = Rig()
    r.to_armed()
    for _ in range(5):
        r.beam(True)
    assert r.fsm.state == S.CLOSING
    r.move_fingers(1.0, 0.5)  # a thin leaf does not stop the fingers
    assert r.fsm.state == S.FAULT and r.fsm.detail.startswith("closed on nothing")
    r.move_fingers(0.0, 0.5)
    assert r.arm(True).accepted and r.fsm.state == S.ARMED


# ------------------------------------------------------------------ time, reset, config
def test_time_going_backwards_raises_and_reset_recovers() -> None:
    r = Rig()
    r.to_holding()
    with pytest.raises(ClockJumpError, match="backwards"):  # the node resets on exactly this error
        r.fsm.on_beam(r.t - 1.0, True)
    out = r.fsm.reset(0.0, "sim reset")
    assert [(tr.source, tr.target, tr.kind) for tr in out] == [(S.HOLDING, S.OPEN, "reset")]
    assert r.fsm.state == S.OPEN and r.fsm.closure is None
    assert r.fsm.reset(0.0, "again") == ()


def test_nan_inputs_raise() -> None:
    fsm = GripperFsm()
    with pytest.raises(GripperFsmError, match="finite"):
        fsm.on_fingers(0.1, math.nan)
    with pytest.raises(GripperFsmError, match="time"):
        fsm.tick(math.nan)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"debounce_count": 0},
        {"open_closure_max": 0.1, "contact_closure_min": 0.08},
        {"fruit_closure_max": 1.0},
        {"stall_time_s": 0.0},
        {"close_timeout_s": math.inf},
        {"stall_time_s": 2.0, "close_timeout_s": 1.0},
    ],
)
def test_bad_config_is_rejected(kwargs: dict) -> None:
    with pytest.raises(GripperFsmError):
        GripperFsmConfig(**kwargs)


# ------------------------------------------------------------------ sensor conversions
def test_beam_from_range_follows_rep117_fixed_distance() -> None:
    kw = {"expected_distance_m": 0.01}
    assert beam_from_range(-math.inf, 0.01, 0.01, 1, **kw) is True
    assert beam_from_range(math.inf, 0.01, 0.01, 1, **kw) is False


@pytest.mark.parametrize(
    ("rng", "lo", "hi", "rad", "fragment"),
    [
        (math.nan, 0.01, 0.01, 1, "NaN"),
        (0.01, 0.01, 0.01, 1, "finite"),
        (-math.inf, 0.01, 0.01, 0, "INFRARED"),
        (-math.inf, 0.0, 0.01, 1, "min_range"),
        (-math.inf, 0.01, 0.5, 1, "max_range"),
        (-math.inf, math.nan, 0.01, 1, "min_range"),
    ],
)
def test_beam_from_range_rejects_bad_readings(
    rng: float, lo: float, hi: float, rad: int, fragment: str
) -> None:
    with pytest.raises(BeamReadingError, match=fragment):
        beam_from_range(rng, lo, hi, rad, expected_distance_m=0.01)


def test_finger_closure_is_mean_fraction_of_travel() -> None:
    assert finger_closure(0.0, 0.0, 0.045) == 0.0
    assert finger_closure(0.045, 0.045, 0.045) == pytest.approx(1.0)
    assert finger_closure(0.01, 0.02, 0.045) == pytest.approx(0.015 / 0.045)
    with pytest.raises(GripperFsmError):
        finger_closure(math.nan, 0.0, 0.045)
    with pytest.raises(GripperFsmError):
        finger_closure(0.0, 0.0, 0.0)


# ------------------------------------------------------------------ parameters
def test_the_thresholds_are_the_node_parameters_with_their_defaults() -> None:
    assert validate(GripperFsmConfig, {}) == CFG
    with pytest.raises(ParameterError, match="'debounce_count'"):
        validate(GripperFsmConfig, {"debounce_count": 0})
    with pytest.raises(GripperFsmError, match="stall_time_s"):  # a cross-field rule, on construction
        validate(GripperFsmConfig, {"stall_time_s": 2.0})


def test_gripper_geometry_takes_robot_yaml_only_for_nan() -> None:
    calls: list[int] = []

    def robot() -> tuple[float, float]:
        calls.append(1)
        return 0.045, 0.01

    assert GripperGeometry(0.05, 0.012).resolved(robot) == GripperGeometry(0.05, 0.012) and not calls
    assert GripperGeometry(beam_trigger_distance_m=0.02).resolved(robot) == GripperGeometry(0.045, 0.02)
    assert GripperGeometry().resolved(robot) == GripperGeometry(0.045, 0.01) and len(calls) == 2
    with pytest.raises(ParameterError, match="'finger_travel_m': must be > 0"):
        GripperGeometry(-1.0).resolved(robot)
    assert validate(GripperGeometry, {}).finger_travel_m != validate(GripperGeometry, {}).finger_travel_m  # NaN
