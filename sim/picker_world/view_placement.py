"""A fruit placed relative to a camera, optionally part-hidden by a leaf (depth_sweep, ranging benches).

The fruit hangs at `distance_m` along the camera's optical axis, offset by `lateral_m` (optical x, y);
the leaf (a thin box, OCCLUDER_HALF_EXTENTS) stands just in front of it with its edge placed so that it
hides `occlusion` (0..0.9) of the fruit's image disk from the left. Unused, the leaf waits far below the
ground, out of every view.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pybullet
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera
from picker_core.transforms import matrix_to_quaternion

from picker_world.cameras import CAMERAS, OPTICAL_FRAMES
from picker_world.engine import Engine
from picker_world.errors import WorldCommandError
from picker_world.frames import Frames
from picker_world.fruit import Fruits
from picker_world.scenarios import ViewPlacement, hsv_to_rgba

OCCLUDER_HALF_EXTENTS = (0.15, 0.15, 0.001)  # m: the depth_sweep leaf
OCCLUDER_HSV = (110, 0.7, 0.4)
OCCLUDER_PARKED_XYZ = (0.0, 0.0, -50.0)  # where the leaf waits when unused
PARK_XYZ = (0.0, 0.0, -100.0)  # where a restore puts the leaf when the snapshot had none
OCCLUDER_GAP_M = 0.01  # between the fruit's front and the leaf
BISECTION_STEPS = 60


def segment_fraction_offset(fraction: float) -> float:
    """t in [-1, 1] such that the part of a unit disk with x <= t has area `fraction` (bisection)."""
    lo, hi = -1.0, 1.0
    for _ in range(BISECTION_STEPS):
        t = 0.5 * (lo + hi)
        covered = 1.0 - (math.acos(t) - t * math.sqrt(max(0.0, 1 - t * t))) / math.pi
        lo, hi = (t, hi) if covered < fraction else (lo, t)
    return 0.5 * (lo + hi)


class ViewPlacer:
    """Places (or moves) fruit in a camera's view and owns the occluding leaf (made on first use)."""

    def __init__(
        self, engine: Engine, fruits: Fruits, frames: Frames, models: dict[str, PinholeCamera], brightness: float
    ) -> None:
        self.engine, self.fruits, self.frames, self.models = engine, fruits, frames, models
        self.brightness = brightness
        self.occluder: int | None = None

    def apply(self, vp: ViewPlacement, fruit_id: str, seed: int) -> None:
        """Hang fruit `fruit_id` as `vp` says (a new fruit when its size or stage changed) and set the leaf."""
        if vp.camera not in CAMERAS:
            raise WorldCommandError(f"unknown camera {vp.camera!r} (known: {CAMERAS})")
        if not (0.05 <= vp.distance_m <= 10.0) or not 0.0 <= vp.occlusion <= 0.9:
            raise WorldCommandError(f"bad view placement distance={vp.distance_m} occlusion={vp.occlusion}")
        w_T_o = self.frames.transform(OPTICAL_FRAMES[vp.camera])
        p_opt = np.array([vp.lateral_m[0], vp.lateral_m[1], vp.distance_m])
        centre = w_T_o[:3, :3] @ p_opt + w_T_o[:3, 3]
        records = self.fruits.records
        old = records.get(fruit_id)
        if old is not None and (tuple(old.spec.axes_m) != tuple(vp.axes_m) or old.spec.stage != vp.stage):
            self.fruits.remove(fruit_id)
        if fruit_id in records:
            self.fruits.move(fruit_id, centre)
        else:
            self.fruits.place(centre, vp.axes_m, vp.stage, None, None, fruit_id, seed)
        self._place_occluder(vp, w_T_o, p_opt)

    def _place_occluder(self, vp: ViewPlacement, w_T_o: NDArray[np.float64], p_opt: NDArray[np.float64]) -> None:
        p = self.engine.p
        far = list(OCCLUDER_PARKED_XYZ)
        if self.occluder is None:
            rgba = list(hsv_to_rgba(OCCLUDER_HSV, self.brightness))
            vis = p.createVisualShape(pybullet.GEOM_BOX, halfExtents=list(OCCLUDER_HALF_EXTENTS), rgbaColor=rgba)
            self.occluder = p.createMultiBody(0, -1, vis, basePosition=far)
        if vp.occlusion <= 0.0:
            p.resetBasePositionAndOrientation(self.occluder, far, [0, 0, 0, 1])
            return
        cam = self.models[vp.camera]
        r = max(vp.axes_m) / 2.0
        z = float(p_opt[2])
        z_leaf = z - r - OCCLUDER_GAP_M
        # Image disk: centre (u_c) and radius rho (px) of the sphere's silhouette, then the leaf edge.
        u_c = cam.fx * p_opt[0] / z + cam.cx
        rho = cam.fx * (float(np.mean(vp.axes_m)) / 2.0) / math.sqrt(max(z * z - r * r, 1e-9))
        t = segment_fraction_offset(vp.occlusion)
        x_edge = (u_c + t * rho - cam.cx) / cam.fx * z_leaf
        y_centre = p_opt[1] / z * z_leaf
        centre_opt = np.array([x_edge - OCCLUDER_HALF_EXTENTS[0], y_centre, z_leaf])
        centre = w_T_o[:3, :3] @ centre_opt + w_T_o[:3, 3]
        quat = matrix_to_quaternion(w_T_o[:3, :3])
        p.resetBasePositionAndOrientation(self.occluder, centre.tolist(), quat.tolist())

    def occluder_pose(self) -> tuple[Any, Any] | None:
        return self.engine.p.getBasePositionAndOrientation(self.occluder) if self.occluder is not None else None

    def restore_occluder(self, pose: tuple[Any, Any] | None) -> None:
        """Put the leaf back at a snapshot's pose (or park it when the snapshot was taken before it existed)."""
        if self.occluder is not None:
            self.engine.p.resetBasePositionAndOrientation(self.occluder, *(pose or (PARK_XYZ, (0, 0, 0, 1))))
