"""The supervisor's respawn policy (picker_core.supervision): back-off that doubles and resets after a stable
run, the respawn limit, no respawn for refused parameters or respawn off, required children stop the graph,
heartbeats counted only while the world runs."""

from __future__ import annotations

import signal

import pytest
from picker_core.supervision import Child, ChildState, Policy, SupervisorParams, describe_exit


def test_backoff_doubles_in_a_row_and_resets_after_a_stable_run() -> None:
    pol = Policy(SupervisorParams(backoff_initial_s=0.5, backoff_max_s=4.0, stable_after_s=30.0, max_respawns=100))
    c = Child("arm_servo")
    t = 0.0
    delays = []
    for _ in range(5):
        pol.started(c, t, 100)
        t += 1.0  # dies after 1 s each time
        d = pol.died(c, t, -signal.SIGKILL)
        delays.append(d.delay_s)
        assert d.state == ChildState.BACKOFF and not pol.due(c, t + d.delay_s - 0.01) and pol.due(c, t + d.delay_s)
        t += d.delay_s
    assert delays == [0.5, 1.0, 2.0, 4.0, 4.0]
    pol.started(c, t, 101)
    d = pol.died(c, t + 31.0, 0)  # a clean exit (SIGTERM) after a stable run: respawned, from the start
    assert d.state == ChildState.BACKOFF and d.delay_s == 0.5 and "exit code 0" in d.text
    assert c.starts == 6 and c.respawns == 5


def test_the_limit_gives_a_child_up_within_the_window_only() -> None:
    pol = Policy(SupervisorParams(max_respawns=2, respawn_window_s=100.0, backoff_initial_s=0.0))
    c = Child("gripper")
    for k, t in enumerate((0.0, 10.0, 20.0)):
        pol.started(c, t, k)
        d = pol.died(c, t + 1.0, -9)
    assert d.state == ChildState.FAILED and "given up after 3 deaths" in d.text and not d.shutdown
    c2 = Child("gripper")
    for k, t in enumerate((0.0, 200.0, 400.0, 600.0)):  # deaths far apart: never more than 2 in the window
        pol.started(c2, t, k)
        assert pol.died(c2, t + 1.0, -9).state == ChildState.BACKOFF


def test_refused_parameters_respawn_off_and_required() -> None:
    pol = Policy()
    c = Child("chassis_planner")
    pol.started(c, 0.0, 1)
    assert pol.died(c, 1.0, 2).state == ChildState.FAILED  # exit 2: ParameterError, a respawn cannot help
    sim = Child("sim_bridge", respawn=False, required=True)
    pol.started(sim, 0.0, 2)
    d = pol.died(sim, 5.0, -signal.SIGKILL)
    assert d.state == ChildState.EXITED and d.shutdown and "killed by SIGKILL" in d.text
    rec = Child("recorder")
    pol.started(rec, 0.0, 3)
    rec.state = ChildState.STOPPING  # the supervisor is stopping it: no respawn
    assert pol.died(rec, 1.0, 0).state == ChildState.STOPPED


def test_heartbeat_loss_counts_running_world_time_only() -> None:
    pol = Policy(SupervisorParams(heartbeat_timeout_s=5.0, startup_timeout_s=20.0))
    c = Child("arm_servo", heartbeat="arm/servo_state")
    pol.started(c, 0.0, 1)
    assert c.state == ChildState.STARTING
    for _ in range(150):  # 15 s before its first message: within the start-up allowance
        assert pol.elapse(c, 0.1) is None
    assert pol.heartbeat(c) and c.state == ChildState.RUNNING and not pol.heartbeat(c)
    for _ in range(100):  # the simulation paused (or stalled): silence does not count
        assert pol.elapse(c, 0.0) is None
    for _ in range(49):
        assert pol.elapse(c, 0.1) is None
    lost = [pol.elapse(c, 0.1) for _ in range(3)]
    assert lost[-1] is not None and "no heartbeat on arm/servo_state" in lost[-1]
    plain = Child("recorder")  # no heartbeat topic: alive while the process runs
    pol.started(plain, 0.0, 2)
    assert plain.state == ChildState.RUNNING and pol.elapse(plain, 1e6) is None


@pytest.mark.parametrize("code,text", [(-9, "killed by SIGKILL"), (-15, "killed by SIGTERM"), (1, "exit code 1")])
def test_exits_are_described(code: int, text: str) -> None:
    assert describe_exit(code) == text


def test_params_are_checked() -> None:
    with pytest.raises(ValueError, match="backoff_max_s"):
        SupervisorParams(backoff_initial_s=5.0, backoff_max_s=1.0)
