"""The faults of one seeded harvest of the fault benchmark: which, to whom, and when (pure, no ROS).

`fault_plan(seed, duration_s)` spreads one fault per kind and target over the harvest: SIGKILL and SIGTERM
of each supervised node in turn, a stall (SIGSTOP, SIGCONT `stall_s` later) of each, camera frames dropped
for `drop_s`, and one fuzzing phase. Moments are seeded random within evenly spaced slots (sim seconds from
the start of the harvest), at least `min_gap_s` apart so that one recovery is over before the next fault, and
the targets' order is shuffled per seed. sim_bridge is never a target: it is the world, its death ends the
run. Tests: tests/unit/test_fault_plan.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

TARGETS = ("stereo_ripeness", "chassis_planner", "arm_servo", "gripper", "recorder")
SIGNAL_KINDS = ("sigkill", "sigterm", "stall")
OTHER_KINDS = ("camera_drop", "fuzz")


@dataclass(frozen=True)
class Fault:
    t_s: float  # sim time after the harvest started
    kind: str  # sigkill | sigterm | stall | camera_drop | fuzz
    target: str  # a node of TARGETS, "stereo" for camera_drop, "" for fuzz
    duration_s: float = 0.0  # stall, camera_drop, fuzz: how long it lasts


def fault_plan(seed: int, duration_s: float, *, min_gap_s: float = 12.0, stall_s: float = 3.0,
               drop_s: float = 5.0, fuzz_s: float = 10.0, targets: tuple[str, ...] = TARGETS) -> list[Fault]:
    """Every fault of one run, in time order; ValueError when they do not fit `duration_s` apart."""
    rng = np.random.default_rng(seed)
    todo = [(kind, str(t)) for kind in SIGNAL_KINDS for t in rng.permutation(list(targets))]
    todo += [("camera_drop", "stereo"), ("fuzz", "")]
    order = rng.permutation(len(todo))
    slot = duration_s / len(todo)
    longest = max(stall_s, drop_s, fuzz_s)
    if not (slot >= min_gap_s + longest and duration_s > 0):
        raise ValueError(f"{len(todo)} faults need at least {len(todo) * (min_gap_s + longest):.0f} s of harvest, "
                         f"got {duration_s} s")
    lasting = {"stall": stall_s, "camera_drop": drop_s, "fuzz": fuzz_s}
    faults = []
    for k, i in enumerate(order):
        kind, target = todo[i]
        t = k * slot + float(rng.uniform(0.0, slot - min_gap_s - longest))  # the fault and its recovery fit
        faults.append(Fault(round(t, 3), kind, target, lasting.get(kind, 0.0)))
    return faults
