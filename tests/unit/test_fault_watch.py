"""The fault benchmark's live bookkeeping: progress above high-water marks, recovery once a killed node is
back, double picks by track and by place, and deaths no injected fault explains."""

from __future__ import annotations

from picker_eval.bench.fault_summary import RunRecord, deadlocks
from picker_eval.bench.fault_watch import Watch


def status(**kw: object) -> dict[str, object]:
    doc: dict[str, object] = {"stops": 0, "attempts": 0, "picked": 0, "failed": 0, "skipped": 0, "current_fruit": ""}
    doc.update(kw)
    return doc


def test_progress_is_a_counter_above_its_high_water_mark() -> None:
    w = Watch()
    w.status(1.0, status())  # the baseline
    w.status(2.0, status(attempts=1))
    w.status(3.0, status(attempts=1))  # no change
    w.status(4.0, status(attempts=1, picked=1))
    w.status(5.0, status())  # a restarted planner before it reloads: lower counters
    w.status(6.0, status(attempts=1, picked=1))  # it reloaded: no progress
    w.status(7.0, status(attempts=2, picked=1))
    assert w.progress_s == [2.0, 4.0, 7.0]


def test_a_kill_recovers_at_the_first_progress_after_the_node_is_back() -> None:
    w = Watch()
    w.status(0.0, status())
    w.injected(10.0, "sigkill", "arm_servo")
    w.status(11.0, status(stops=1))  # progress while the node is still dead does not count
    w.supervisor_event(10.2, "node_died", "arm_servo: pid 12 killed by SIGKILL; respawn 1 in 0.5 s")
    w.supervisor_event(10.8, "node_respawned", "arm_servo: pid 13 (respawn 1)")
    w.supervisor_event(14.0, "node_ready", "arm_servo: first message on arm/servo_state")
    w.status(16.5, status(stops=1, attempts=1))
    w.injected(20.0, "stall", "gripper", 3.0)
    w.status(24.0, status(stops=1, attempts=2))
    w.injected(30.0, "sigterm", "recorder")  # never died: never recovered
    (kill, stall, term) = w.outcomes()
    assert kill.moving_again_s == 16.5 and stall.moving_again_s == 24.0 and term.moving_again_s is None
    assert w.unexpected_deaths() == []


def test_deaths_nobody_injected_are_counted() -> None:
    w = Watch(expected_s=15.0)
    w.injected(10.0, "sigkill", "gripper")
    w.supervisor_event(10.1, "node_died", "gripper: pid 1 killed by SIGKILL")
    w.supervisor_event(12.0, "node_died", "stereo_ripeness: pid 2 exit 1")  # no fault on it
    w.supervisor_event(40.0, "node_died", "gripper: pid 3 exit 1")  # long after the fault
    assert [(t, n) for t, n, _ in w.unexpected_deaths()] == [(12.0, "stereo_ripeness"), (40.0, "gripper")]


def test_a_picked_fruit_attempted_again_is_a_double_pick() -> None:
    w = Watch()
    w.tracks([{"id": "s1", "xyz": [1.0, 0.5, 1.0], "status": "picked"},
              {"id": "s2", "xyz": [1.01, 0.5, 1.0], "status": "pending"},
              {"id": "s3", "xyz": [2.0, 0.5, 1.0], "status": "pending"}])
    w.status(1.0, status(current_fruit="s3"))
    w.status(2.0, status(current_fruit="s3"))  # the same attempt, once
    w.status(3.0, status(current_fruit="s1"))  # the picked track again
    w.status(4.0, status(current_fruit="s2"))  # another track at the picked fruit's place
    assert w.double_picks == [(3.0, "s1"), (4.0, "s2")]


def test_a_recovery_gap_longer_than_a_minute_is_a_deadlock() -> None:
    run = RunRecord(seed=0, completed=True, ripe_reachable=1, in_bin=1, fruit_lost=0, double_picks=0,
                    unsafe_commands=0, fuzz_messages=0, nodes_crashed_by_fuzz=0, start_s=0.0, end_s=100.0,
                    progress_s=(10.0, 30.0, 95.0))
    assert deadlocks(run) == 1
