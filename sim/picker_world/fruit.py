"""Fruit in the world: their bodies (spheroid meshes, two levels of detail), stems, and their life cycle.

States (= picker_interfaces/Fruit): ATTACHED on the plant, not held; GRASPED held by the gripper
(`on_plant` tells whether the stem still holds it); DETACHED free and falling (released or slipped);
IN_BIN at rest in the chassis bin (rides along); DROPPED at rest anywhere else. A stem is a point-to-point
constraint from the fruit's top to `stem_pivot` with a bounded force (the pedicel); a grasped fruit
detaches when pulled (stem stretch > detach_pull_m) or twisted (> detach_twist_rad), never otherwise.
Settling into the bin and the crate exchange are in fruit_bin.py, the freeze policy in lod.py.
Ground truth (FruitTruth) is for evaluation only, never for a controller or an estimator.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from numpy.typing import NDArray
from picker_core.transforms import invert, quaternion_to_matrix

from picker_world.engine import Engine, pose_to_T
from picker_world.errors import WorldCommandError
from picker_world.meshes import write_spheroid
from picker_world.realism import stream
from picker_world.robot import RobotBody
from picker_world.scenarios import RIPE, FruitSpec, hsv_to_rgba, tomato_colour

# Fruit life-cycle states, numerically equal to picker_interfaces/Fruit.
ATTACHED, GRASPED, DETACHED, IN_BIN, DROPPED = 1, 2, 3, 4, 5
STATE_NAMES = {
    ATTACHED: "ATTACHED",
    GRASPED: "GRASPED",
    DETACHED: "DETACHED",
    IN_BIN: "IN_BIN",
    DROPPED: "DROPPED",
}
# Spheroid tessellation (latitude, longitude segments). Frozen fruit (far from the robot, lod.py) get the
# coarse one: a far fruit is <= 60 px wide in any camera, and the EGL/llvmpipe rasteriser's cost follows
# the vertex count (tests/unit/test_world_scale.py holds that freezing keeps positions and restores).
FINE_SPHEROID = (14, 24)
COARSE_SPHEROID = (8, 12)
# Contact properties of every fruit body.
FRUIT_DYNAMICS: dict[str, float] = {
    "lateralFriction": 0.8,
    "rollingFriction": 0.001,
    "spinningFriction": 0.001,
    "linearDamping": 0.05,
    "angularDamping": 0.05,
    "restitution": 0.1,
}
ZERO_VELOCITY: tuple[tuple[float, float, float], tuple[float, float, float]] = ((0, 0, 0), (0, 0, 0))


@dataclass(frozen=True)
class FruitPhysics:
    """Fruit/stem/grasp constants (SI)."""

    mass_kg: float = 0.12
    stem_max_force_n: float = 12.0  # the pedicel's holding force; pulling harder stretches it
    detach_pull_m: float = 0.02  # stretch of the stem past which it breaks (grasped fruit only)
    detach_twist_rad: float = 1.2  # rotation of a grasped fruit past which it breaks
    grasp_max_force_n: float = 300.0
    settle_speed_mps: float = 0.02  # within this x settle_time_s of one point for settle_time_s: at rest
    settle_time_s: float = 0.3
    max_free_time_s: float = 5.0  # a free fruit is declared DROPPED after this at the latest
    # Realism (plants dials; these defaults are the ideal world): per-fruit detachment forces (mean, sd) in
    # place of stem_max_force_n, the pull the grasp holds before the fruit slips (0 = grasp_max_force_n,
    # no slip check), the pedicel the fruit swings on, the hanging fruit's angular damping.
    detach_force_n: tuple[float, float] = (0.0, 0.0)
    grip_force_n: float = 0.0
    pedicel_m: float = 0.0
    angular_damping: float = 0.05
    slip_m: float = 0.015  # the fruit moved this far in the closed fingers: it slipped out of the grasp


@dataclass(frozen=True)
class FruitTruth:
    id: str
    position: tuple[float, float, float]  # centre in map (m)
    diameter_m: float
    axes_m: tuple[float, float, float]
    stage: int
    ripeness: float
    hsv: tuple[float, float, float]
    state: int
    on_plant: bool


@dataclass(frozen=True)
class WorldEvent:
    time_s: float
    kind: str
    fruit_id: str
    detail: str


@dataclass
class FruitRecord:
    """One fruit's body and life-cycle state. Constraint ids are None while the constraint does not exist."""

    spec: FruitSpec
    body: int  # -1 while unloaded into a crate
    stem_pivot: tuple[float, float, float]  # world point the stem holds (map)
    state: int = ATTACHED
    on_plant: bool = True
    stem_cid: int | None = None
    grasp_cid: int | None = None
    grasp_tool_T_fruit: NDArray[np.float64] | None = None
    grasp_world_R_fruit: NDArray[np.float64] | None = None
    bin_cid: int | None = None
    bin_base_T_fruit: NDArray[np.float64] | None = None
    free_since_s: float = 0.0
    # At rest: within settle_speed * settle_time of rest_anchor (world, m) since slow_since_s (s).
    slow_since_s: float | None = None
    rest_anchor: tuple[float, float, float] | None = None
    inside_since_s: float | None = None  # in the bin's inner volume since (s)
    frozen: bool = False  # static and off its stem while the robot is far (lod.py)
    stem_force_n: float = 0.0  # the pull its stem holds (detach_force_n draw; 0 = stem_max_force_n)
    slipped: bool = False  # slipped out of the fingers: not re-grasped until the gripper opens
    coarse: bool = False  # the body has the coarse mesh (frozen fruit only)
    unloaded_pose: tuple[Any, Any] | None = None  # in a crate: no body, last (position, quaternion)

    @property
    def radius_m(self) -> float:
        return float(np.mean(self.spec.axes_m)) / 2.0


def stem_top(spec: FruitSpec) -> tuple[float, float, float]:
    """Where a fruit's stem holds it: the top of its spheroid (map)."""
    return (spec.position[0], spec.position[1], spec.position[2] + spec.axes_m[2] / 2.0)


class Fruits:
    """Every fruit of the world by id (insertion order), their bodies and life-cycle transitions, the events."""

    def __init__(
        self, engine: Engine, robot: RobotBody, physics: FruitPhysics, brightness: float, seed: int = 0
    ) -> None:
        self.engine, self.robot, self.physics, self.brightness = engine, robot, physics, brightness
        self._force_rng = stream(seed, "plants:detach_force")
        self.dynamics = dict(FRUIT_DYNAMICS)
        if physics.angular_damping != FRUIT_DYNAMICS["angularDamping"]:
            self.dynamics["angularDamping"] = physics.angular_damping
        self.records: dict[str, FruitRecord] = {}
        self.slipped_ids: set[str] = set()
        self.events: list[WorldEvent] = []
        self._shapes: dict[tuple[Any, ...], tuple[int, int]] = {}  # (id, axes, hsv, coarse) -> shapes

    # ---- bodies --------------------------------------------------------------------------------------

    def _spheroid_file(self, semi_axes: NDArray[np.float64], coarse: bool = False) -> Path:
        """One OBJ per fruit size (0.01 mm resolution) and level of detail, shared by fruit of that size
        (the EGL renderer caches a mesh by file name and ignores meshScale)."""
        key = "_".join(f"{round(v * 1e5):d}" for v in semi_axes)
        n_lat, n_lon = COARSE_SPHEROID if coarse else FINE_SPHEROID
        path = self.engine.scratch / f"spheroid_{key}_{n_lat}x{n_lon}.obj"
        if not path.exists():
            write_spheroid(path, (float(semi_axes[0]), float(semi_axes[1]), float(semi_axes[2])), n_lat, n_lon)
        return path

    def make_body(self, spec: FruitSpec, coarse: bool = False, pose: tuple[Any, Any] | None = None) -> int:
        """A body for the fruit: fine mesh and dynamic, or (frozen) coarse mesh and static. Shapes are made
        once per fruit and level of detail."""
        p = self.engine.p
        key = (spec.id, spec.axes_m, spec.hsv, coarse)
        if key not in self._shapes:
            axes = np.asarray(spec.axes_m)
            rgba = list(hsv_to_rgba(spec.hsv, self.brightness))
            vis = p.createVisualShape(
                pybullet.GEOM_MESH, fileName=str(self._spheroid_file(axes / 2.0, coarse)), rgbaColor=rgba
            )
            col = p.createCollisionShape(pybullet.GEOM_SPHERE, radius=float(axes.mean() / 2.0))
            self._shapes[key] = (vis, col)
        vis, col = self._shapes[key]
        pos, orn = pose if pose is not None else (spec.position, (0.0, 0.0, 0.0, 1.0))
        body = p.createMultiBody(
            0.0 if coarse else self.physics.mass_kg, col, vis, basePosition=pos, baseOrientation=orn
        )
        p.changeDynamics(body, -1, **self.dynamics)
        for link in self.robot.finger_links:  # the fingers pass through fruit (see gripper.py)
            p.setCollisionFilterPair(self.robot.id, body, link, -1, 0)
        return body

    def stem_reach(self, fr: FruitRecord) -> float:
        """From the fruit's centre up to where its stem holds it (the top, plus the pedicel)."""
        return fr.spec.axes_m[2] / 2.0 + self.physics.pedicel_m

    def attach_stem(self, fr: FruitRecord) -> None:
        cid = self.engine.p.createConstraint(
            fr.body, -1, -1, -1, pybullet.JOINT_POINT2POINT, [0, 0, 0], [0, 0, self.stem_reach(fr)],
            list(fr.stem_pivot)
        )
        self.engine.p.changeConstraint(cid, maxForce=fr.stem_force_n or self.physics.stem_max_force_n)
        fr.stem_cid = cid

    def add(self, spec: FruitSpec) -> FruitRecord:
        """A new fruit hanging on its stem at spec.position."""
        if spec.id in self.records:
            raise WorldCommandError(f"fruit id {spec.id!r} already exists")
        pivot = stem_top(spec)
        if self.physics.pedicel_m > 0.0:
            pivot = (pivot[0], pivot[1], pivot[2] + self.physics.pedicel_m)
        fr = FruitRecord(spec=spec, body=self.make_body(spec), stem_pivot=pivot)
        mean, sd = self.physics.detach_force_n
        if mean > 0.0:
            # A per-fruit draw, floored at the fruit's weight x 2 (a stem that cannot carry its fruit breaks).
            fr.stem_force_n = max(2.0 * 9.81 * self.physics.mass_kg, float(self._force_rng.normal(mean, sd)))
        self.attach_stem(fr)
        self.records[spec.id] = fr
        return fr

    def set_frozen(self, fr: FruitRecord, frozen: bool) -> None:
        """Freeze: static coarse body, off its stem, at rest where it hangs. Thaw: dynamic fine body again,
        back on its stem."""
        if fr.frozen == frozen:
            return
        if fr.stem_cid is not None:
            self.engine.p.removeConstraint(fr.stem_cid)
        fr.stem_cid = None
        self.set_detail(fr, coarse=frozen)
        fr.frozen = frozen
        if not frozen and fr.on_plant:
            self.attach_stem(fr)

    def set_detail(self, fr: FruitRecord, coarse: bool) -> None:
        """Swap the body (no constraint may hold it) for the other level of detail, at the same pose."""
        if fr.coarse == coarse:
            return
        pose = self.engine.p.getBasePositionAndOrientation(fr.body)
        self.engine.p.removeBody(fr.body)
        fr.body = self.make_body(fr.spec, coarse, pose)
        fr.coarse = coarse

    def clear_bin_hold(self, fr: FruitRecord) -> None:
        if fr.bin_cid is not None:
            self.engine.p.removeConstraint(fr.bin_cid)
        fr.bin_cid = None
        fr.bin_base_T_fruit = None

    def drop_constraints(self, fr: FruitRecord) -> None:
        for cid in (fr.stem_cid, fr.grasp_cid, fr.bin_cid):
            if cid is not None:
                self.engine.p.removeConstraint(cid)
        fr.stem_cid = fr.grasp_cid = fr.bin_cid = None

    def pose(self, fr: FruitRecord) -> tuple[Any, Any]:
        """(position, quaternion) in map; the last pose for a fruit unloaded into a crate."""
        if fr.unloaded_pose is not None:
            return fr.unloaded_pose
        return self.engine.p.getBasePositionAndOrientation(fr.body)

    def velocity(self, fr: FruitRecord) -> tuple[Any, Any]:
        if fr.unloaded_pose is not None:
            return ZERO_VELOCITY
        return self.engine.p.getBaseVelocity(fr.body)

    # ---- life cycle ----------------------------------------------------------------------------------

    def emit(self, kind: str, fr: FruitRecord, detail: str) -> None:
        self.events.append(WorldEvent(self.engine.time_s, kind, fr.spec.id, detail))

    def drain_events(self) -> list[WorldEvent]:
        out, self.events = self.events, []
        return out

    def held(self) -> FruitRecord | None:
        """The fruit the gripper holds (at most one)."""
        return next((f for f in self.records.values() if f.grasp_cid is not None), None)

    def graspable(self) -> Iterator[FruitRecord]:
        """Fruit the closing fingers may take: not held, not in the bin, not just slipped out of them."""
        return (f for f in self.records.values() if f.state in (ATTACHED, DETACHED, DROPPED) and not f.slipped)

    def grasp(self, fr: FruitRecord) -> None:
        """Fix the fruit to tool_link where it is now."""
        world_T_tool = self.robot.tool_T()
        pos, quat = self.engine.p.getBasePositionAndOrientation(fr.body)
        world_T_fruit = pose_to_T(pos, quat)
        tool_T_fruit = invert(world_T_tool) @ world_T_fruit
        fr.grasp_cid = self.robot.fix(self.robot.tool, fr.body, tool_T_fruit, self.grasp_force())
        fr.grasp_tool_T_fruit = tool_T_fruit
        fr.grasp_world_R_fruit = world_T_fruit[:3, :3]
        self.clear_bin_hold(fr)
        fr.state = GRASPED
        self.emit("fruit_grasped", fr, f"on_plant={fr.on_plant}")

    def grasp_force(self) -> float:
        """The most the grasp constraint pulls: the fingers' friction hold, or the ideal rigid grasp."""
        return self.physics.grip_force_n or self.physics.grasp_max_force_n

    def check_slip(self, fr: FruitRecord) -> bool:
        """A held fruit pulled out of the fingers (its stem holds harder than they do): let it go. True
        when it slipped."""
        if self.physics.grip_force_n <= 0.0 or fr.grasp_tool_T_fruit is None:
            return False
        pos, _ = self.engine.p.getBasePositionAndOrientation(fr.body)
        tool_T_world = invert(self.robot.tool_T())
        c = tool_T_world[:3, :3] @ np.asarray(pos) + tool_T_world[:3, 3]
        moved = float(np.linalg.norm(c - fr.grasp_tool_T_fruit[:3, 3]))
        if moved <= self.physics.slip_m:
            return False
        self.emit("fruit_slipped", fr, f"moved {moved * 100:.1f} cm in the fingers, stem holds "
                  f"{fr.stem_force_n or self.physics.stem_max_force_n:.0f} N > grip {self.physics.grip_force_n:.0f} N")
        self.release(fr)
        fr.slipped = True
        self.slipped_ids.add(fr.spec.id)
        return True

    def clear_slipped(self) -> None:
        """The gripper opened: fruit that slipped out of it may be grasped again."""
        for fid in self.slipped_ids:
            if fid in self.records:
                self.records[fid].slipped = False
        self.slipped_ids.clear()

    def release(self, fr: FruitRecord) -> None:
        """Let go: back to ATTACHED if the stem still holds it, else DETACHED (falling) from now."""
        if fr.grasp_cid is not None:
            self.engine.p.removeConstraint(fr.grasp_cid)
        fr.grasp_cid = None
        fr.grasp_tool_T_fruit = None
        fr.grasp_world_R_fruit = None
        if fr.on_plant:
            fr.state = ATTACHED
            self.emit("fruit_released", fr, "still on the plant")
        else:
            fr.state = DETACHED
            fr.free_since_s = self.engine.time_s
            fr.slow_since_s = None
            fr.rest_anchor = None
            fr.inside_since_s = None
            self.emit("fruit_released", fr, "falling")

    def _check_stem(self, fr: FruitRecord) -> None:
        """A grasped fruit still on its stem: break the stem when pulled or twisted past the limits."""
        p, ph = self.engine.p, self.physics
        pos, quat = p.getBasePositionAndOrientation(fr.body)
        world_R = quaternion_to_matrix(quat)
        anchor = np.asarray(pos) + world_R @ np.array([0.0, 0.0, self.stem_reach(fr)])
        stretch = float(np.linalg.norm(anchor - np.asarray(fr.stem_pivot)))
        assert fr.grasp_world_R_fruit is not None
        rel = fr.grasp_world_R_fruit.T @ world_R
        twist = float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
        if stretch > ph.detach_pull_m or twist > ph.detach_twist_rad:
            if fr.stem_cid is not None:
                p.removeConstraint(fr.stem_cid)
            fr.stem_cid = None
            fr.on_plant = False
            how = f"pull {stretch * 100:.1f} cm" if stretch > ph.detach_pull_m else f"twist {twist:.2f} rad"
            self.emit("fruit_detached", fr, how)

    def step(self, settle: Callable[[FruitRecord], None]) -> None:
        """After a physics step: stems of grasped fruit may break; free fruit may come to rest (`settle`)."""
        for fr in self.records.values():
            if fr.state == GRASPED and fr.on_plant:
                if self.check_slip(fr):
                    continue
                self._check_stem(fr)
            elif fr.state == DETACHED:
                settle(fr)

    # ---- queries and edits ---------------------------------------------------------------------------

    def get(self, fruit_id: str) -> FruitRecord:
        try:
            return self.records[fruit_id]
        except KeyError:
            raise WorldCommandError(f"unknown fruit {fruit_id!r} (known: {sorted(self.records)[:10]}...)") from None

    def frozen_ids(self) -> set[str]:
        return {fid for fid, fr in self.records.items() if fr.frozen}

    def truth(self) -> list[FruitTruth]:
        out = []
        for fr in self.records.values():
            pos, _ = self.pose(fr)
            s = fr.spec
            position = (float(pos[0]), float(pos[1]), float(pos[2]))
            out.append(
                FruitTruth(s.id, position, s.diameter_m, s.axes_m, s.stage, s.ripeness, s.hsv, fr.state, fr.on_plant)
            )
        return out

    def place(
        self,
        position: Sequence[float],
        axes_m: Sequence[float],
        stage: int,
        ripeness: float | None,
        hsv: tuple[float, float, float] | None,
        fruit_id: str | None,
        seed: int,
    ) -> str:
        """Add an attached fruit (stem pivot at its top); colour from `hsv` or seeded for `stage`."""
        pos = tuple(float(v) for v in position)
        ax = tuple(float(v) for v in axes_m)
        if len(pos) != 3 or len(ax) != 3 or not all(map(math.isfinite, pos + ax)) or min(ax) <= 0:
            raise WorldCommandError(f"bad fruit placement position={position!r} axes={axes_m!r}")
        if stage not in (0, 1, 2):
            raise WorldCommandError(f"stage must be 0, 1 or 2, got {stage}")
        r_s, hsv_s = tomato_colour(np.random.default_rng(seed), stage)
        fid = fruit_id or f"placed_{len(self.records):03d}"
        spec = FruitSpec(
            fid,
            pos,  # type: ignore[arg-type]
            ax,  # type: ignore[arg-type]
            stage,
            r_s if ripeness is None else float(ripeness),
            hsv or hsv_s,
            None,
        )
        self.add(spec)
        return fid

    def move(self, fruit_id: str, position: Sequence[float]) -> None:
        """Re-hang an attached, not grasped fruit at a new centre (m, map)."""
        fr = self.get(fruit_id)
        self.set_frozen(fr, False)
        if fr.state != ATTACHED or fr.stem_cid is None:
            raise WorldCommandError(f"fruit {fruit_id!r} is {STATE_NAMES[fr.state]}, only ATTACHED fruit can move")
        pos = [float(v) for v in position]
        if len(pos) != 3 or not all(map(math.isfinite, pos)):
            raise WorldCommandError(f"bad position {position!r} for fruit {fruit_id!r}")
        p = self.engine.p
        p.resetBasePositionAndOrientation(fr.body, pos, [0, 0, 0, 1])
        p.resetBaseVelocity(fr.body, [0, 0, 0], [0, 0, 0])
        fr.stem_pivot = (pos[0], pos[1], pos[2] + self.stem_reach(fr))
        p.changeConstraint(fr.stem_cid, list(fr.stem_pivot), maxForce=fr.stem_force_n or self.physics.stem_max_force_n)

    def remove(self, fruit_id: str) -> None:
        """Take a fruit out of the world (its body is deleted)."""
        fr = self.get(fruit_id)
        self.drop_constraints(fr)
        if fr.unloaded_pose is None:
            self.engine.p.removeBody(fr.body)
        del self.records[fruit_id]


__all__ = [
    "ATTACHED",
    "COARSE_SPHEROID",
    "DETACHED",
    "DROPPED",
    "FINE_SPHEROID",
    "GRASPED",
    "IN_BIN",
    "RIPE",
    "STATE_NAMES",
    "FruitPhysics",
    "FruitRecord",
    "FruitTruth",
    "Fruits",
    "WorldEvent",
    "stem_top",
]
