"""The fuzzer's command streams through the simulator's own callbacks: nothing crashes, garbage is refused,
and the simulator's audit counts no unsafe command executed (the safety invariant, at unit level)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pytest
from picker_core.params import validate
from picker_eval.bench.fuzz import COMMAND_KINDS, KINDS, Fuzzer
from picker_sim.sim_bridge_node import SimBridge
from picker_world.bridge_core import Notice, SimBridgeCore
from picker_world.bridge_params import SimBridgeParams

CALLBACKS = {"cmd_vel": SimBridge.on_cmd_vel, "arm_velocity": SimBridge.on_arm_velocity,
             "trajectory": SimBridge.on_trajectory, "gripper": SimBridge.on_gripper}


@dataclass
class Receiver:
    """What SimBridge's command callbacks use of the node: its core and its report of notices."""

    core: SimBridgeCore
    notices: list[Notice] = field(default_factory=list)

    def report(self, notices: list[Notice]) -> None:
        self.notices += notices


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_fuzzed_commands_are_refused_and_nothing_unsafe_is_executed(seed: int) -> None:
    core = SimBridgeCore(validate(SimBridgeParams, {"scenario": "lab_box", "renderer": "tiny", "rtf": 0.0}))
    try:
        rx, fz = Receiver(core), Fuzzer(seed)
        kinds, q0 = COMMAND_KINDS, core.world.arm.positions().copy()
        for k in range(1500):
            kind = kinds[k % len(kinds)]
            CALLBACKS[kind](rx, fz.message(kind, core.world.time_s))
            if k % 5 == 0:
                rx.report(core.advance(float(k), lambda t: None))
        events = [n.event for n in rx.notices if n.event is not None]
        assert sum(fz.sent.values()) == 1500 and set(fz.sent) == set(COMMAND_KINDS)
        refused = {detail.split(":")[0] for kind, _, detail in events if kind == "command_rejected"}
        assert refused == {KINDS[k][0] for k in COMMAND_KINDS}, refused  # (throttled: at most one per second)
        assert float(np.max(np.abs(core.world.arm.positions() - q0))) > 0.05, "the well-formed ones got through"
        assert all(e[0] != "unsafe_command" for e in events) and core.audit.unsafe_commands == 0, core.audit.log[:3]
        assert core.world.time_s > 1.0  # the simulation ran under the stream
    finally:
        core.world.close()
