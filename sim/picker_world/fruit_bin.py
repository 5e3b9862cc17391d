"""The chassis bin and the crate exchange: where a free fruit comes to rest, and when the bin is emptied.

A DETACHED fruit is at rest once it stays within settle_speed_mps x settle_time_s of one point for
settle_time_s (a drift test, not a velocity test: a fruit lying still on the pile can jitter against the
teleported chassis' walls). At rest inside the bin's inner volume it becomes IN_BIN and is fixed to
base_link (it rides along); at rest anywhere else, or free for max_free_time_s, it is DROPPED. The
chassis floor does not carry a loose fruit by friction (the base is teleported), so while the chassis
moves a fruit inside the bin volume for settle_time_s counts as at rest
(tests/unit/test_world_fruit.py::test_release_over_the_bin_while_the_chassis_drives_lands_in_it).

Crate exchange: once `capacity` fruit rest in the bin, or `half_capacity` in one half (left or right of
its centre line: the arm fills the half on its own side), they are unloaded into a crate at once (event
fruit_unloaded, the state stays IN_BIN, the body leaves the simulation; no time is charged)
(tests/unit/test_world_scale.py).
"""

from __future__ import annotations

import math

import numpy as np
from picker_core.transforms import invert

from picker_world.engine import pose_to_T
from picker_world.fruit import DROPPED, IN_BIN, FruitRecord, Fruits
from picker_world.robot import Chassis, RobotBody
from picker_world.urdf import BIN_CENTER_XY, bin_interior_bounds

BIN_HOLD_FORCE_N = 50.0  # a fruit at rest in the bin rides along with the chassis
# The arm releases over one of six slots on its own side of the 0.24 x 0.40 x 0.15 m bin (the waist cannot
# reach across), two layers of 7.5 cm oranges deep: 12 fruit fill it.
BIN_CAPACITY_FRUIT = 12
# Dropped oranges pile up unevenly: one half of the bin holds about 11 before a release rolls over its
# wall, so the crate is exchanged at 10 in one half.
BIN_HALF_CAPACITY_FRUIT = 10


class FruitBin:
    """The bin on the chassis (bin_interior_bounds in base_link) and the crates it is emptied into."""

    def __init__(self, fruits: Fruits, body: RobotBody, chassis: Chassis, chassis_top_z: float) -> None:
        self.fruits, self.body, self.chassis = fruits, body, chassis
        self.lower, self.upper = (np.array(b) for b in bin_interior_bounds(chassis_top_z))
        self.capacity = BIN_CAPACITY_FRUIT
        self.half_capacity = BIN_HALF_CAPACITY_FRUIT
        self.crates_filled = 0

    def settle(self, fr: FruitRecord) -> None:
        """One physics step of a DETACHED fruit: IN_BIN, DROPPED or still falling."""
        fruits, ph = self.fruits, self.fruits.physics
        pos, quat = fruits.engine.p.getBasePositionAndOrientation(fr.body)
        now = fruits.engine.time_s
        drift = ph.settle_speed_mps * ph.settle_time_s
        if fr.rest_anchor is None or math.dist(pos, fr.rest_anchor) > drift:
            fr.rest_anchor, fr.slow_since_s = (float(pos[0]), float(pos[1]), float(pos[2])), now
        base_T_world = invert(self.body.base_T())
        c = base_T_world[:3, :3] @ np.asarray(pos) + base_T_world[:3, 3]
        inside = bool(np.all(c >= self.lower) and np.all(c <= self.upper))
        if not inside:
            fr.inside_since_s = None
        elif fr.inside_since_s is None:
            fr.inside_since_s = now
        rested = fr.slow_since_s is not None and now - fr.slow_since_s >= ph.settle_time_s
        if self.chassis.moving and fr.inside_since_s is not None and now - fr.inside_since_s >= ph.settle_time_s:
            rested = True
        if inside and rested:
            base_T_fruit = base_T_world @ pose_to_T(pos, quat)
            cid = self.body.fix(-1, fr.body, base_T_fruit, BIN_HOLD_FORCE_N)
            fr.bin_cid, fr.bin_base_T_fruit, fr.state = cid, base_T_fruit, IN_BIN
            fruits.emit("fruit_in_bin", fr, "")
            self._exchange_if_full()
        elif rested or now - fr.free_since_s > ph.max_free_time_s:
            fr.state = DROPPED
            fruits.emit("fruit_dropped", fr, f"at ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f})")

    def _exchange_if_full(self) -> None:
        in_bin = [f for f in self.fruits.records.values() if f.state == IN_BIN and f.unloaded_pose is None]
        left = sum(
            1 for f in in_bin if f.bin_base_T_fruit is not None and f.bin_base_T_fruit[1, 3] >= BIN_CENTER_XY[1]
        )
        if len(in_bin) >= self.capacity or max(left, len(in_bin) - left) >= self.half_capacity:
            self.crates_filled += 1
            for f in in_bin:
                self._unload(f)

    def _unload(self, fr: FruitRecord) -> None:
        """Into the crate: the body leaves the simulation, the fruit stays IN_BIN."""
        p = self.fruits.engine.p
        self.fruits.drop_constraints(fr)
        fr.unloaded_pose = p.getBasePositionAndOrientation(fr.body)
        fr.bin_base_T_fruit = None
        p.removeBody(fr.body)
        fr.body = -1
        self.fruits.emit("fruit_unloaded", fr, f"crate {self.crates_filled}")

    def hold(self, fr: FruitRecord) -> None:
        """Fix a fruit at its recorded bin_base_T_fruit (after a restore)."""
        assert fr.bin_base_T_fruit is not None
        fr.bin_cid = self.body.fix(-1, fr.body, fr.bin_base_T_fruit, BIN_HOLD_FORCE_N)
