"""Level of detail by distance: hanging fruit far from the chassis are frozen out of the physics solver.

A frozen fruit is a static body with the coarse mesh and no stem constraint, left where it hung: nothing
but the robot moves a hanging fruit and it hangs still, so freezing changes no position (the solver with
hundreds of fruit on their stems is what made a large scenario slow). A fruit thaws (dynamic, fine mesh,
back on its stem) once the chassis comes within `radius_m` (xy, base_link to the stem pivot) and freezes
again beyond radius_m + FREEZE_HYSTERESIS_M. The arm reaches ~0.6 m from its base, the chassis ~0.4 m,
so no fruit the arm can touch is frozen. Held by tests/unit/test_world_scale.py.
"""

from __future__ import annotations

import math

from picker_world.fruit import ATTACHED, Fruits

FREEZE_RADIUS_M = 1.2
FREEZE_HYSTERESIS_M = 0.2
FREEZE_PERIOD_STEPS = 24  # physics steps between two distance checks


class Freezer:
    """Freezes and thaws hanging fruit by their distance to the chassis; radius_m None: never freeze."""

    def __init__(self, fruits: Fruits, radius_m: float | None = FREEZE_RADIUS_M) -> None:
        self.fruits = fruits
        self.radius_m = radius_m

    def due(self, steps: int) -> bool:
        return self.radius_m is not None and steps % FREEZE_PERIOD_STEPS == 0

    def update(self, x: float, y: float) -> None:
        """Apply the rule for a chassis at (x, y) (m, map)."""
        if self.radius_m is None:
            return
        radius = self.radius_m
        for fr in self.fruits.records.values():
            if fr.state != ATTACHED or not fr.on_plant:
                continue
            d = math.hypot(fr.stem_pivot[0] - x, fr.stem_pivot[1] - y)
            if fr.frozen and d < radius:
                self.fruits.set_frozen(fr, False)
            elif not fr.frozen and d > radius + FREEZE_HYSTERESIS_M:
                self.fruits.set_frozen(fr, True)
