"""The PyBullet world: robot (from config/robot.yaml), seeded scenario, fruit life cycle, four cameras.

Pure Python, no rclpy. `World` is the one API the bridge, benches and tests use; it is a facade over
parts with one job each, all sharing one Engine (BulletClient in DIRECT mode stepped at a fixed rate):

    engine.py          client, time step and count, scratch files, renderer plugin
    robot.py           RobotBody (URDF, links, constraints), Chassis, Arm
    gripper.py         fingers, the grasp rule, the photoelectric switch
    fruit.py           fruit bodies, stems, life cycle, ground truth, events
    fruit_bin.py       settling into the bin, crate exchange
    lod.py             freezing far hanging fruit
    scenery.py         static props, the leaves the gripper sweeps aside
    cameras.py         camera models, mounts, rendering
    frames.py          the frame tree (links, optical frames)
    view_placement.py  a fruit (and a leaf) placed in a camera's view
    state.py           save / restore

Units SI (m, rad, s); frames per docs/ARCHITECTURE.md; `world_T_x` = pose of frame x in map.

Construction and time
    World(scenario: str | Scenario, seed=0, *, config_dir=None, renderer="auto" | "egl" | "tiny",
          time_step=1/240, overrides=None, fruit_physics=None, calibration_dir=None)
      calibration_dir: a calibration overlay's robot.yaml (picker_eval.calibration): camera_info and the
      camera mounts on /tf_static follow it; the rig as built still follows config_dir's robot.yaml
    .step(n=1) ; .time_s ; .time_step ; .renderer_name ; .close()  (also a context manager)
Chassis (kinematic, accel-limited, exact odometry)
    .base_pose() -> (x, y, yaw)            .base_twist() -> (vx, wz)
    .set_base_twist(vx, wz) -> clamped     .teleport_base(x, y, yaw)   (tests / bench set-up)
Arm (lift, waist, shoulder, elbow, wrist; values == Shi's D-H variables; JOINT_NAMES order)
    .joint_positions() / .joint_velocities() -> (5,)   .joint_lower / .joint_upper / .joint_speed_limits
    .command_joint_velocities(qd) -> clamped   velocity mode (speed limits, ranges, accel ramp)
    .command_joint_positions(q) -> clamped     targets approached at the speed/accel limits
    .hold_arm()                                stop where it is (the watchdog)
    .reset_joint_positions(q)                  teleport (tests / bench set-up)
Gripper and sensors
    .command_gripper(closure 0..1) -> clamped  .finger_positions() / .finger_velocities() -> (left, right)
    .gripper_closure() -> 0..1                 .photoelectric_blocked() -> bool  (ray along tool +x, 1 cm)
Cameras (CAMERAS = stereo_left, stereo_right, fixed_camera, hand_camera)
    .camera(name) -> PinholeCamera   the model camera_info is made from; pixels follow it exactly
    .render(name) -> CameraFrame(camera, rgb uint8 HxWx3 row 0 = top, model, world_T_optical, time_s)
    .mount(name) -> (parent frame, parent_T_optical)   static mounts for /tf_static
    .render_fruit_labels(name) -> (labels HxW int32, fruit ids)   ground truth: 1 + index of the fruit seen
    .egl_single_pass   False: PyBullet's default shadow-mapped EGL render (for comparison)
Frames
    .link_transform(frame) -> 4x4   map, odom, LINK_FRAMES, "<camera>_optical_frame"
    .link_transforms(frames) -> {frame: 4x4}  ;  .frame_tree_transforms(static) -> [(parent, child, T)]
Fruit (ground truth: for evaluation only, never for a controller or an estimator)
    .fruits() -> [FruitTruth(id, position, diameter_m, axes_m, stage, ripeness, hsv, state, on_plant)]
    .events() -> [WorldEvent(time_s, kind, fruit_id, detail)], drained; kinds fruit_grasped,
                 fruit_detached, fruit_released, fruit_in_bin, fruit_dropped, fruit_unloaded (crate exchange:
                 .bin_capacity, .bin_half_capacity); .crates_filled
    .freeze_radius_m   far hanging fruit are frozen (FREEZE_RADIUS_M; None = never); .frozen_fruit_ids()
    .place_fruit(position, axes_m, stage, ...) -> id   .move_fruit(id, position)   .remove_fruit(id)
    .place_fruit_in_view(camera, distance_m, lateral_m=(0, 0), occlusion=0.0, axes_m=..., stage=RIPE)
State
    .save_state() -> token ; .restore_state(token) ; .reset()  (back to just after construction)

The parts are attributes too (engine, body, chassis, arm, gripper, fruit_set, fruit_bin, freezer, scenery,
renderer, frames, placer), for tests that look inside; code that drives the world uses the methods.
Simplifications: plants and leaves are visual only (the arm passes through foliage); the fingers do not
collide with fruit (a grasp is a constraint made when both fingers reach the fruit's surface).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from picker_core.camera import PinholeCamera

from picker_world.cameras import (
    CAMERA_PARENT_LINKS,
    CAMERAS,
    EGL_MAX_STRIP_WIDTH,
    NEAR_FAR_M,
    OPTICAL_FRAMES,
    TOOL_R_HAND_OPTICAL,
    CameraFrame,
    Renderer,
    camera_models,
)
from picker_world.engine import Engine, check_settings
from picker_world.errors import WorldCommandError, WorldConfigError
from picker_world.frames import FRAME_TREE, LINK_FRAMES, Frames
from picker_world.fruit import (
    ATTACHED,
    COARSE_SPHEROID,
    DETACHED,
    DROPPED,
    FINE_SPHEROID,
    GRASPED,
    IN_BIN,
    STATE_NAMES,
    FruitPhysics,
    Fruits,
    FruitTruth,
    WorldEvent,
)
from picker_world.fruit_bin import BIN_CAPACITY_FRUIT, BIN_HALF_CAPACITY_FRUIT, BIN_HOLD_FORCE_N, FruitBin
from picker_world.gripper import Gripper
from picker_world.lod import FREEZE_HYSTERESIS_M, FREEZE_PERIOD_STEPS, FREEZE_RADIUS_M, Freezer
from picker_world.realism import Realism, stream
from picker_world.rig import nominal_mounts, true_models, true_mounts
from picker_world.robot import ARM_ACCEL_TIME_S, MAX_ARM_LAG, Arm, Chassis, RobotBody
from picker_world.robot_config import RobotConfig, default_config_dir, load_robot_config
from picker_world.scenarios import RIPE, Scenario, ViewPlacement, load_scenario
from picker_world.scenery import (
    COLOUR_LEVELS,
    LEAF_PUSH_GROUP_PREFIX,
    LEAF_PUSH_HALF_WIDTH_M,
    LEAF_PUSH_PERIOD_STEPS,
    LEAF_PUSH_REACH_M,
    LEAF_PUSH_SHIFT_M,
    Scenery,
    stem_prop,
)
from picker_world.state import StateKeeper, WorldState
from picker_world.view_placement import OCCLUDER_HALF_EXTENTS, PARK_XYZ, ViewPlacer

SWEEP_FRUIT_ID = "sweep_0"  # the fruit of a scenario's view placement (depth_sweep)


def physics_of(real: Realism) -> FruitPhysics:
    """Fruit physics with the realism profile's plant dials (the defaults with the ideal one)."""
    pl = real.plants
    ideal = FruitPhysics()
    if (pl.detach_force_n, pl.grip_force_n, pl.pedicel_length_m, pl.swing_damping) == (
        ideal.detach_force_n, ideal.grip_force_n, ideal.pedicel_m, ideal.angular_damping
    ):
        return ideal
    return FruitPhysics(
        detach_force_n=pl.detach_force_n,
        grip_force_n=pl.grip_force_n,
        pedicel_m=pl.pedicel_length_m,
        angular_damping=pl.swing_damping,
    )


def check_calibration(design: RobotConfig, belief: RobotConfig, where: str) -> None:
    """A calibration overlay may differ from the design in its cameras only (the arm and chassis are the
    simulated robot's own geometry)."""
    for section in ("chassis", "lift", "arm", "gripper"):
        if getattr(design, section) != getattr(belief, section):
            raise WorldConfigError("calibration_dir", f"{where}/robot.yaml changes robot.{section}: a calibration "
                                   "overlay may change the cameras only")


class World:
    """See the module docstring for the API."""

    def __init__(
        self,
        scenario: str | Scenario,
        seed: int = 0,
        *,
        config_dir: str | Path | None = None,
        renderer: str = "auto",
        time_step: float = 1.0 / 240.0,
        overrides: dict[str, Any] | None = None,
        fruit_physics: FruitPhysics | None = None,
        calibration_dir: str | Path | None = None,
    ) -> None:
        check_settings(time_step, renderer)
        self.config_dir = Path(config_dir) if config_dir is not None else default_config_dir()
        self.robot_config: RobotConfig = load_robot_config(self.config_dir)
        # What the robot believes of its cameras: robot.yaml's design, or its calibration overlay.
        self.belief: RobotConfig = self.robot_config
        if calibration_dir is not None and str(calibration_dir):
            self.belief = load_robot_config(calibration_dir)
            check_calibration(self.robot_config, self.belief, str(calibration_dir))
        if isinstance(scenario, Scenario):
            self.scenario = scenario
        else:
            self.scenario = load_scenario(scenario, seed, self.config_dir, self.robot_config, overrides)
        self.realism: Realism = self.scenario.realism
        real, seed = self.realism, self.scenario.seed
        self.physics = fruit_physics or physics_of(real)
        self.time_step = float(time_step)
        cfg, sc, bright = self.robot_config, self.scenario, self.scenario.lighting.brightness
        start = sc.robot
        self.engine = Engine(self.time_step, renderer)
        self.renderer_name = self.engine.renderer_name
        # Creation order fixes PyBullet's body and constraint ids, and so the simulation: keep it.
        self.body = RobotBody(self.engine, cfg, start)
        self.chassis = Chassis(self.body, cfg.chassis, self.time_step, start, real.actuators, seed)
        self.arm = Arm(self.body, cfg, self.time_step, [start.lift, *start.arm], real.actuators)
        self.gripper = Gripper(self.body, cfg.gripper)
        self.fruit_set = Fruits(self.engine, self.body, self.physics, bright, seed)
        for spec in sc.fruits:
            self.fruit_set.add(spec)
        stems = [st for st in (stem_prop(f) for f in sc.fruits) if st is not None]
        self.scenery = Scenery(self.engine, bright)
        self.scenery.build(list(sc.props) + stems)
        self.freezer = Freezer(self.fruit_set)
        chassis_top = cfg.chassis.wheel_radius + cfg.chassis.height
        self.fruit_bin = FruitBin(self.fruit_set, self.body, self.chassis, chassis_top)
        nominal = camera_models(cfg)
        built = true_models(nominal, real.calibration, seed)
        mounts = true_mounts(nominal_mounts(cfg, CAMERAS), built, real.calibration, seed)
        self.renderer = Renderer(self.engine, cfg, sc.lighting, real.camera, seed, built, self.belief)
        self.frames = Frames(self.body, cfg, mounts, self.belief)
        self._encoder_rng = stream(seed, "actuators:encoders")
        self.placer = ViewPlacer(self.engine, self.fruit_set, self.frames, self.renderer.models, bright)
        for vp in sc.view_placements:
            self.placer.apply(vp, SWEEP_FRUIT_ID, sc.seed)
        self._states = StateKeeper(
            self.body, self.chassis, self.arm, self.gripper, self.fruit_set, self.fruit_bin, self.scenery, self.placer
        )
        self._initial = self.save_state()

    # ---- settings of the parts -----------------------------------------------------------------------

    @property
    def egl_single_pass(self) -> bool:
        return self.renderer.egl_single_pass

    @egl_single_pass.setter
    def egl_single_pass(self, value: bool) -> None:
        self.renderer.egl_single_pass = bool(value)

    @property
    def freeze_radius_m(self) -> float | None:
        return self.freezer.radius_m

    @freeze_radius_m.setter
    def freeze_radius_m(self, value: float | None) -> None:
        self.freezer.radius_m = value

    @property
    def bin_capacity(self) -> int:
        return self.fruit_bin.capacity

    @bin_capacity.setter
    def bin_capacity(self, value: int) -> None:
        self.fruit_bin.capacity = value

    @property
    def bin_half_capacity(self) -> int:
        return self.fruit_bin.half_capacity

    @bin_half_capacity.setter
    def bin_half_capacity(self, value: int) -> None:
        self.fruit_bin.half_capacity = value

    @property
    def crates_filled(self) -> int:
        return self.fruit_bin.crates_filled

    @property
    def leaves_pushed_total(self) -> int:
        return self.scenery.leaves_pushed_total

    # ---- time ----------------------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        return self.engine.time_s

    def step(self, n: int = 1) -> None:
        """Advance n fixed physics steps (actuators, physics, fruit life cycle, leaves, freezing)."""
        if n < 0:
            raise WorldCommandError(f"step count must be >= 0, got {n}")
        engine = self.engine
        for _ in range(int(n)):
            self.chassis.step()
            self.arm.step()
            self.gripper.step(self.fruit_set)
            engine.p.stepSimulation()
            engine.steps += 1
            self.fruit_set.step(self.fruit_bin.settle)
            if self.scenery.push_due(engine.steps):
                self.scenery.push_leaves(self.body)
            if self.freezer.due(engine.steps):
                x, y, _ = self.chassis.pose()
                self.freezer.update(x, y)

    def close(self) -> None:
        self.engine.close()

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- chassis -------------------------------------------------------------------------------------

    def base_pose(self) -> tuple[float, float, float]:
        return self.chassis.pose()

    def base_twist(self) -> tuple[float, float]:
        return self.chassis.twist()

    def odometry(self) -> tuple[float, float, float]:
        """Wheel odometry's pose (odom frame; equal to base_pose() unless the wheels slip)."""
        return self.chassis.odometry()

    def odometry_twist(self) -> tuple[float, float]:
        """The twist as the wheel encoders measure it."""
        return self.chassis.odometry_twist()

    def set_base_twist(self, vx: float, wz: float) -> tuple[float, float]:
        """Command the chassis twist (m/s, rad/s) in base_link, clamped to the limits; returns it clamped."""
        return self.chassis.set_twist(vx, wz)

    def teleport_base(self, x: float, y: float, yaw: float) -> None:
        self.chassis.teleport(x, y, yaw)

    # ---- arm -----------------------------------------------------------------------------------------

    def joint_positions(self) -> NDArray[np.float64]:
        return self.arm.positions()

    def joint_velocities(self) -> NDArray[np.float64]:
        return self.arm.velocities()

    def measured_joint_positions(self) -> NDArray[np.float64]:
        """What the joint encoders read: the positions with encoder noise, quantised to the resolution
        (the actuator dials; the true positions in the ideal world)."""
        q = self.arm.positions()
        d = self.realism.actuators
        if d.encoder_noise_rad > 0:
            q = q + self._encoder_rng.normal(0.0, d.encoder_noise_rad, q.shape)
        if d.encoder_resolution_rad > 0:
            q = np.round(q / d.encoder_resolution_rad) * d.encoder_resolution_rad
        return q

    @property
    def joint_lower(self) -> NDArray[np.float64]:
        return self.arm.lower.copy()

    @property
    def joint_upper(self) -> NDArray[np.float64]:
        return self.arm.upper.copy()

    @property
    def joint_speed_limits(self) -> NDArray[np.float64]:
        return self.arm.speed_limits.copy()

    def command_joint_velocities(self, qd: ArrayLike) -> NDArray[np.float64]:
        """Velocity mode (m/s, rad/s), clamped to the speed limits; returns the clamped command.
        NaN/inf or a wrong size raise WorldCommandError and leave the previous command in force."""
        return self.arm.command_velocities(qd)

    def command_joint_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """Position target (m, rad), approached at the speed limits. Clamped to the ranges; returns it."""
        return self.arm.command_positions(q)

    def hold_arm(self) -> None:
        """Stop the arm where it is (the arm watchdog)."""
        self.arm.hold()

    def arm_mode(self) -> str:
        return self.arm.state.mode

    def reset_joint_positions(self, q: ArrayLike) -> None:
        """Teleport the arm joints (zero velocity) and hold there. For tests and bench set-up."""
        self.arm.reset_positions(q)

    # ---- gripper and sensors -------------------------------------------------------------------------

    def finger_positions(self) -> tuple[float, float]:
        return self.gripper.finger_positions()

    def finger_velocities(self) -> tuple[float, float]:
        return self.gripper.finger_velocities()

    def gripper_closure(self) -> float:
        return self.gripper.closure()

    def command_gripper(self, closure: float) -> float:
        """0 = open .. 1 = closed (clamped). NaN/inf raise WorldCommandError. Returns the clamped value."""
        return self.gripper.command(closure)

    def photoelectric_blocked(self) -> bool:
        """The palm's photoelectric switch: anything within beam_trigger_distance along the approach axis."""
        return self.gripper.photoelectric_blocked()

    # ---- cameras and frames --------------------------------------------------------------------------

    def camera(self, name: str) -> PinholeCamera:
        return self.renderer.model(name)

    def mount(self, name: str) -> tuple[str, NDArray[np.float64]]:
        """(parent frame, parent_T_optical) of a camera; static, for /tf_static."""
        return self.frames.mount(name)

    def true_camera(self, name: str) -> PinholeCamera:
        """The camera as built (rig.py): what the pixels follow. Equal to camera(name) in the ideal rig."""
        self.renderer.model(name)
        return self.renderer.true_models[name]

    def render(self, name: str) -> CameraFrame:
        """Render a camera: rgb (H, W, 3) uint8 whose pixels follow true_camera(name)'s K (camera(name)'s
        exactly in the ideal world), through the camera dials' lens and sensor effects."""
        self.renderer.model(name)
        world_T_opt = self.frames.transform(OPTICAL_FRAMES[name])
        twist = self.camera_twist(name, world_T_opt) if self.renderer.needs_twist else None
        return self.renderer.render(name, world_T_opt, self.time_s, twist)

    def render_fruit_labels(self, name: str) -> tuple[NDArray[np.int32], tuple[str, ...]]:
        """Ground truth (evaluation only): per pixel of camera `name`'s image, 1 + the index into the
        returned fruit ids of the fruit seen there, 0 where no fruit is (the geometry of render())."""
        seg = self.renderer.segmentation(name, self.frames.transform(OPTICAL_FRAMES[name]))
        records = self.fruit_set.records
        table = np.zeros(max(int(seg.max()), 0) + 2, dtype=np.int32)  # body id + 1 -> label
        for k, fr in enumerate(records.values()):
            if fr.unloaded_pose is None and 0 <= fr.body and fr.body + 1 < len(table):
                table[fr.body + 1] = k + 1
        return table[seg + 1], tuple(records)

    def camera_twist(
        self, name: str, world_T_optical: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(v, w) of a camera in its own optical frame: the chassis' motion plus the arm's."""
        p = self.engine.p
        base = self.body.base_T()
        v_ch, w_ch = self.chassis.twist()
        origin = world_T_optical[:3, 3]
        w_world = np.array([0.0, 0.0, w_ch])
        v_world = v_ch * base[:3, 0] + np.cross(w_world, origin - base[:3, 3])
        link = CAMERA_PARENT_LINKS[name]
        if link != "base_link":  # the base is teleported: PyBullet's link velocities are the joints' part
            ls = p.getLinkState(self.body.id, self.body.link_index[link], computeLinkVelocity=1)
            w_link = np.asarray(ls[7])
            v_world = v_world + np.asarray(ls[6]) + np.cross(w_link, origin - np.asarray(ls[0]))
            w_world = w_world + w_link
        r = world_T_optical[:3, :3]
        return r.T @ v_world, r.T @ w_world

    def link_transform(self, frame: str) -> NDArray[np.float64]:
        """world_T_frame (4x4). Frames: map/odom (identity: exact odometry), LINK_FRAMES, optical frames."""
        return self.frames.transform(frame)

    def link_transforms(self, frames: Sequence[str] = LINK_FRAMES) -> dict[str, NDArray[np.float64]]:
        """Several world_T_frame at once (one batched PyBullet query)."""
        return self.frames.transforms(frames)

    def frame_tree_transforms(self, static: bool) -> list[tuple[str, str, NDArray[np.float64]]]:
        """(parent, child, parent_T_child) for FRAME_TREE edges (static ones or moving ones) plus, when
        static, the camera mounts as robot.yaml describes them; odom -> base_link is the wheel odometry."""
        edges = self.frames.tree(static)
        if not static and self.chassis.slips:
            x, y, yaw = self.chassis.odometry()  # odom -> base_link is what the wheel odometry says
            c, s_ = math.cos(yaw), math.sin(yaw)
            odom_T_base = np.array([[c, -s_, 0.0, x], [s_, c, 0.0, y], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
            edges = [(p, ch, odom_T_base if (p, ch) == ("odom", "base_link") else t) for p, ch, t in edges]
        return edges

    # ---- fruit ---------------------------------------------------------------------------------------

    def fruits(self) -> list[FruitTruth]:
        """Ground truth of every fruit (evaluation only: never feed this to a controller or estimator)."""
        return self.fruit_set.truth()

    def events(self) -> list[WorldEvent]:
        """The events since the last call (drained)."""
        return self.fruit_set.drain_events()

    def frozen_fruit_ids(self) -> set[str]:
        """Hanging fruit currently frozen because the robot is far (see FREEZE_RADIUS_M)."""
        return self.fruit_set.frozen_ids()

    def place_fruit(
        self,
        position: Sequence[float],
        axes_m: Sequence[float] = (0.07, 0.07, 0.065),
        stage: int = RIPE,
        *,
        ripeness: float | None = None,
        hsv: tuple[float, float, float] | None = None,
        fruit_id: str | None = None,
        seed: int = 0,
    ) -> str:
        """Add an attached fruit (stem pivot at its top); colour from `hsv` or seeded for `stage`."""
        return self.fruit_set.place(position, axes_m, stage, ripeness, hsv, fruit_id, seed)

    def move_fruit(self, fruit_id: str, position: Sequence[float]) -> None:
        """Re-hang an attached, not grasped fruit at a new centre (m, map)."""
        self.fruit_set.move(fruit_id, position)

    def remove_fruit(self, fruit_id: str) -> None:
        """Take a fruit out of the world (its body is deleted)."""
        self.fruit_set.remove(fruit_id)

    def place_fruit_in_view(
        self,
        camera: str,
        distance_m: float,
        lateral_m: Sequence[float] = (0.0, 0.0),
        occlusion: float = 0.0,
        *,
        axes_m: Sequence[float] = (0.07, 0.07, 0.07),
        stage: int = RIPE,
        fruit_id: str = SWEEP_FRUIT_ID,
    ) -> str:
        """Put (or move) one fruit at `distance_m` along `camera`'s optical axis, offset by lateral_m
        (optical x, y in m), with a leaf hiding `occlusion` (0..0.9) of its image disk from the left.
        Returns the fruit id."""
        vp = ViewPlacement(
            camera,
            float(distance_m),
            (float(lateral_m[0]), float(lateral_m[1])),
            float(occlusion),
            (float(axes_m[0]), float(axes_m[1]), float(axes_m[2])),
            stage,
        )
        self.placer.apply(vp, fruit_id, self.scenario.seed)
        return fruit_id

    # ---- save / restore ------------------------------------------------------------------------------

    def save_state(self) -> WorldState:
        """Snapshot of everything that evolves (state.py)."""
        return self._states.save()

    def restore_state(self, token: WorldState) -> None:
        """Back to a saved state. Fruit added since are removed; fruit removed since come back."""
        self._states.restore(token)

    def reset(self) -> None:
        """Back to the state right after construction."""
        self.restore_state(self._initial)


__all__ = [
    "ARM_ACCEL_TIME_S",
    "ATTACHED",
    "BIN_CAPACITY_FRUIT",
    "BIN_HALF_CAPACITY_FRUIT",
    "BIN_HOLD_FORCE_N",
    "CAMERAS",
    "COARSE_SPHEROID",
    "COLOUR_LEVELS",
    "DETACHED",
    "DROPPED",
    "EGL_MAX_STRIP_WIDTH",
    "FINE_SPHEROID",
    "FRAME_TREE",
    "FREEZE_HYSTERESIS_M",
    "FREEZE_PERIOD_STEPS",
    "FREEZE_RADIUS_M",
    "GRASPED",
    "IN_BIN",
    "LEAF_PUSH_GROUP_PREFIX",
    "LEAF_PUSH_HALF_WIDTH_M",
    "LEAF_PUSH_PERIOD_STEPS",
    "LEAF_PUSH_REACH_M",
    "LEAF_PUSH_SHIFT_M",
    "LINK_FRAMES",
    "MAX_ARM_LAG",
    "NEAR_FAR_M",
    "OCCLUDER_HALF_EXTENTS",
    "OPTICAL_FRAMES",
    "PARK_XYZ",
    "STATE_NAMES",
    "TOOL_R_HAND_OPTICAL",
    "CameraFrame",
    "FruitPhysics",
    "FruitTruth",
    "World",
    "WorldEvent",
    "WorldState",
]
