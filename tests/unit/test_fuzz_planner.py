"""The fuzzer's fruit arrays and arm reports through the planner's conversions into HarvestManager: nothing
raises but PlanningError (which the node logs and drops), and no garbage value reaches the fruit map."""

from __future__ import annotations

import math

import pytest
from picker_core.planning.cruise import Pose2D, aisles_from_layout, cruise_legs
from picker_core.planning.errors import PlanningError
from picker_core.planning.fruit_map import STAGE_NAMES
from picker_core.planning.harvest import HarvestConfig, HarvestManager, Phase
from picker_eval.bench.fuzz import Fuzzer
from picker_planning import messages as m

DT = 0.05


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fuzzed_fruit_arrays_and_arm_reports_never_reach_the_map(seed: int) -> None:
    mgr = HarvestManager(cruise_legs(aisles_from_layout([0.0], -1.2, 3.6)), HarvestConfig())
    pose, fz, t = Pose2D(-1.2, 0.0, 0.0), Fuzzer(seed), 0.0
    mgr.on_odom(t, pose)
    mgr.start(t)
    refused = accepted = 0
    while t < 60.0 and mgr.phase != Phase.DONE:
        mgr.on_odom(t, pose)
        mgr.on_lift(t, 0.35)
        mgr.on_arm_phase(t, "idle")
        mgr.step(t)
        arr, arm = fz.message("fruits", t), fz.message("servo_state", t)
        try:
            accepted += mgr.on_fruits(t, "stereo", m.stamp_s(arr.header.stamp), False, *m.fruit_fields(arr)) > 0
        except PlanningError:
            refused += 1
        try:
            mgr.on_arm_phase(t, str(arm.phase), str(arm.fruit_id))
        except PlanningError:
            refused += 1
        t += DT
    tracks = mgr.fruit_map.tracks()
    assert refused > 100 and accepted > 0 and tracks, (refused, accepted)  # garbage refused, some got in
    for tr in tracks:
        assert all(math.isfinite(v) for v in tr.position) and tr.stage in STAGE_NAMES
        assert 0.0 <= tr.confidence <= 1.0 and math.isfinite(tr.ripeness), tr
        assert math.isnan(tr.diameter) or 0.0 < tr.diameter < 1.0, tr
