"""The fault benchmark's seeded plan: every kind on every target once, apart, reproducible, sim never hit."""

from __future__ import annotations

import pytest
from picker_eval.bench.fault_plan import SIGNAL_KINDS, TARGETS, fault_plan


def test_every_fault_once_apart_and_reproducible() -> None:
    plan = fault_plan(3, 600.0)
    assert plan == fault_plan(3, 600.0) and plan != fault_plan(4, 600.0)
    signals = sorted((f.kind, f.target) for f in plan if f.kind in SIGNAL_KINDS)
    assert signals == sorted((k, t) for k in SIGNAL_KINDS for t in TARGETS)
    assert sorted(f.kind for f in plan if f.kind not in SIGNAL_KINDS) == ["camera_drop", "fuzz"]
    assert all("sim_bridge" not in f.target for f in plan)
    times = [f.t_s for f in plan]
    assert times == sorted(times) and 0.0 <= times[0] and times[-1] < 600.0
    ends = [f.t_s + f.duration_s for f in plan]
    assert all(nxt - end >= 12.0 for end, nxt in zip(ends, times[1:])), "a recovery is over before the next"
    assert {f.duration_s for f in plan if f.kind == "stall"} == {3.0}


def test_a_harvest_too_short_for_its_faults_is_refused() -> None:
    with pytest.raises(ValueError, match="17 faults need"):
        fault_plan(0, 100.0)


def test_a_batch_deals_every_signal_fault_once_and_each_run_drops_the_camera() -> None:
    from picker_eval.bench.fault_plan import run_plan

    plans = [run_plan(7, k, 3, 110.0) for k in range(3)]
    assert plans == [run_plan(7, k, 3, 110.0) for k in range(3)]
    signals = sorted((f.kind, f.target) for p in plans for f in p if f.kind in SIGNAL_KINDS)
    assert signals == sorted((k, t) for k in SIGNAL_KINDS for t in TARGETS)
    for p in plans:
        assert [f.kind for f in p].count("camera_drop") == 1 and len(p) == 6
        ends = [f.t_s + f.duration_s for f in p]
        assert all(nxt.t_s - end >= 12.0 for end, nxt in zip(ends, p[1:]))
        assert p[-1].t_s + p[-1].duration_s <= 110.0
    with pytest.raises(ValueError, match="run index"):
        run_plan(7, 3, 3, 110.0)
    with pytest.raises(ValueError, match="6 faults need"):
        run_plan(7, 0, 3, 60.0)
