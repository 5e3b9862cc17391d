"""The faults of one seeded harvest of the fault benchmark: which, to whom, and when (pure, no ROS).

`fault_plan(seed, duration_s)` spreads one fault per kind and target over the harvest: SIGKILL and SIGTERM
of each supervised node in turn, a stall (SIGSTOP, SIGCONT `stall_s` later) of each, camera frames dropped
for `drop_s`, and one fuzzing phase. Moments are seeded random within evenly spaced slots (sim seconds from
the start of the harvest), at least `min_gap_s` apart so that one recovery is over before the next fault, and
the targets' order is shuffled per seed. sim_bridge is never a target: it is the world, its death ends the
run.
`run_plan(seed, k, runs, duration_s)` is one run's share of a batch of `runs` harvests, for harvests too short
to ride out every fault: the 15 signal faults are shuffled once by `seed` and dealt round-robin, run `k`
takes every `runs`-th from the `k`-th on (the batch hits every node with every signal once), plus a camera
drop in every run; the fuzzing of the live benchmark runs through the whole harvest instead of in a phase.
Tests: tests/unit/test_fault_plan.py.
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
    return _place(rng, todo, duration_s, min_gap_s, {"stall": stall_s, "camera_drop": drop_s, "fuzz": fuzz_s})


def run_plan(seed: int, k: int, runs: int, duration_s: float, *, min_gap_s: float = 12.0, stall_s: float = 3.0,
             drop_s: float = 5.0, targets: tuple[str, ...] = TARGETS, drop_target: str = "hand_camera") -> list[Fault]:
    """Run `k`'s (0 <= k < runs) share of the batch's signal faults and a camera drop, in time order."""
    if not 0 <= k < runs:
        raise ValueError(f"run index {k} outside 0..{runs - 1}")
    rng = np.random.default_rng(seed)
    signals = [(kind, str(t)) for kind in SIGNAL_KINDS for t in targets]
    dealt = [signals[i] for i in rng.permutation(len(signals))][k::runs]
    todo = [*dealt, ("camera_drop", drop_target)]
    run_rng = np.random.default_rng([seed, k])
    return _place(run_rng, todo, duration_s, min_gap_s, {"stall": stall_s, "camera_drop": drop_s})


def _place(rng: np.random.Generator, todo: list[tuple[str, str]], duration_s: float, min_gap_s: float,
           lasting: dict[str, float]) -> list[Fault]:
    """`todo` in a seeded order, one per evenly spaced slot at a seeded moment, `min_gap_s` after the last
    one's end."""
    order = rng.permutation(len(todo))
    slot = duration_s / len(todo)
    longest = max((lasting.get(kind, 0.0) for kind, _ in todo), default=0.0)
    if not (slot >= min_gap_s + longest and duration_s > 0):
        raise ValueError(f"{len(todo)} faults need at least {len(todo) * (min_gap_s + longest):.0f} s of harvest, "
                         f"got {duration_s} s")
    faults = []
    for k, i in enumerate(order):
        kind, target = todo[i]
        t = k * slot + float(rng.uniform(0.0, slot - min_gap_s - longest))  # the fault and its recovery fit
        faults.append(Fault(round(t, 3), kind, target, lasting.get(kind, 0.0)))
    return faults
