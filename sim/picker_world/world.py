"""The PyBullet world: robot (from config/robot.yaml), seeded scenario, fruit life cycle, four cameras.

Pure Python, no rclpy. One `World` owns one BulletClient (DIRECT) and steps physics at a fixed rate.
Units SI (m, rad, s); frames per docs/ARCHITECTURE.md; `world_T_x` = pose of frame x in map.

Construction and time
    World(scenario: str | Scenario, seed=0, *, config_dir=None, renderer="auto" | "egl" | "tiny",
          time_step=1/240, overrides=None, fruit_physics=None)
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
Frames
    .link_transform(frame) -> 4x4   map, odom, LINK_FRAMES, "<camera>_optical_frame"
    .link_transforms(frames) -> {frame: 4x4}  ;  .frame_tree_transforms(static) -> [(parent, child, T)]
Fruit (ground truth: for evaluation only, never for a controller or an estimator)
    .fruits() -> [FruitTruth(id, position, diameter_m, axes_m, stage, ripeness, hsv, state, on_plant)]
    .events() -> [WorldEvent(time_s, kind, fruit_id, detail)], drained; kinds fruit_grasped,
                 fruit_detached, fruit_released, fruit_in_bin, fruit_dropped, fruit_unloaded (crate exchange,
                 BIN_CAPACITY_FRUIT); .crates_filled
    .freeze_radius_m   far hanging fruit are frozen (FREEZE_RADIUS_M; None = never); .frozen_fruit_ids()
    .place_fruit(position, axes_m, stage, ...) -> id   .move_fruit(id, position)   .remove_fruit(id)
    .place_fruit_in_view(camera, distance_m, lateral_m=(0, 0), occlusion=0.0, axes_m=..., stage=RIPE)
State
    .save_state() -> token ; .restore_state(token) ; .reset()  (back to just after construction)

Fruit states (= picker_interfaces/Fruit): ATTACHED on the plant, not held; GRASPED held by the gripper
(`on_plant` tells whether the stem still holds it); DETACHED free and falling (released or slipped);
IN_BIN at rest in the chassis bin (rides along); DROPPED at rest anywhere else. A fruit is grasped only if
its centre is between the fingers when they close on it; it detaches only while grasped, when pulled (stem
stretch > detach_pull_m) or twisted (> detach_twist_rad). Simplifications: plants and leaves are visual
only (the arm passes through foliage); the fingers do not collide with fruit (a grasp is a constraint
made when both fingers reach the fruit's surface, where they then stall).

Renderers (measured on this 2-core machine): EGL (Mesa llvmpipe) is the default when it loads. It renders
in one projective-texture pass: PyBullet's default EGL path first draws a 4096 x 4096 shadow map, a fixed
~35 ms per image even at 8 x 8 px; without it images keep their colours and lighting, not cast shadows
(as TinyRenderer with shadow=0). Its quirks are handled here: it caches a mesh by file name ignoring
meshScale (one OBJ per fruit size), and it resamples images wider than ~1100 px (wide images are rendered
in strips). TinyRenderer (fallback) is
sampled half a pixel off (compensated) and, with geometry whose vertices come within millimetres of the
camera plane (the hand camera inside foliage or next to the fixed camera's mast), one image can take
seconds or practically forever: prefer EGL for the hand camera.
"""

from __future__ import annotations

import contextlib
import copy
import ctypes
import math
import os
import pkgutil
import sys
import tempfile
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pybullet
from numpy.typing import ArrayLike, NDArray
from picker_core.camera import PinholeCamera
from picker_core.transforms import (
    BODY_R_OPTICAL,
    invert,
    make_transform,
    matrix_to_quaternion,
    quaternion_to_matrix,
    rpy_to_matrix,
)
from pybullet_utils import bullet_client

from picker_world.errors import WorldCommandError, WorldConfigError
from picker_world.meshes import Triangles, box_triangles, cylinder_triangles, write_obj, write_spheroid
from picker_world.robot_config import (
    FINGER_JOINT_NAMES,
    JOINT_NAMES,
    RobotConfig,
    default_config_dir,
    load_robot_config,
)
from picker_world.scenarios import (
    RIPE,
    FruitSpec,
    PropSpec,
    Scenario,
    ViewPlacement,
    hsv_to_rgba,
    load_scenario,
    tomato_colour,
)
from picker_world.urdf import BIN_CENTER_XY, FINGER_HEIGHT, FINGER_LENGTH, bin_interior_bounds, robot_urdf

CAMERAS: tuple[str, ...] = ("stereo_left", "stereo_right", "fixed_camera", "hand_camera")
OPTICAL_FRAMES: dict[str, str] = {c: f"{c}_optical_frame" for c in CAMERAS}
LINK_FRAMES: tuple[str, ...] = (
    "base_link",
    "lift_link",
    "arm_base_link",
    "waist_link",
    "shoulder_link",
    "elbow_link",
    "wrist_link",
    "tool_link",
    "finger_left_link",
    "finger_right_link",
)
# The robot's frame tree (parent, child, static?) as the bridge publishes it on /tf and /tf_static.
FRAME_TREE: tuple[tuple[str, str, bool], ...] = (
    ("odom", "base_link", False),
    ("base_link", "lift_link", False),
    ("lift_link", "arm_base_link", True),
    ("arm_base_link", "waist_link", False),
    ("waist_link", "shoulder_link", False),
    ("shoulder_link", "elbow_link", False),
    ("elbow_link", "wrist_link", False),
    ("wrist_link", "tool_link", True),
    ("tool_link", "finger_left_link", False),
    ("tool_link", "finger_right_link", False),
)
# Fruit life-cycle states, numerically equal to picker_interfaces/Fruit.
ATTACHED, GRASPED, DETACHED, IN_BIN, DROPPED = 1, 2, 3, 4, 5
STATE_NAMES = {
    ATTACHED: "ATTACHED",
    GRASPED: "GRASPED",
    DETACHED: "DETACHED",
    IN_BIN: "IN_BIN",
    DROPPED: "DROPPED",
}
# Hand camera optical frame in tool_link: z_opt = approach (x4), x_opt = finger axis (z4), y_opt = -y4.
TOOL_R_HAND_OPTICAL = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
# Clip planes (m). Farther geometry costs raster time and no consumer needs it: the global cameras range
# fruit to ~2.2 m, the hand camera servos within ~0.6 m (background colour beyond).
NEAR_FAR_M = {
    "stereo_left": (0.05, 6.0),
    "stereo_right": (0.05, 6.0),
    "fixed_camera": (0.05, 6.0),
    "hand_camera": (0.005, 2.0),
}
COLOUR_LEVELS = 12  # scenery colours are quantised to 1/12 steps to merge meshes
EGL_MAX_STRIP_WIDTH = 1024  # px; wider EGL renders come back resampled (measured)
ARM_ACCEL_TIME_S = 0.15  # s from rest to the speed limit (setpoint acceleration limit)
BIN_HOLD_FORCE_N = 50.0  # a fruit at rest in the bin rides along with the chassis
OCCLUDER_HALF_EXTENTS = (0.15, 0.15, 0.001)  # m: the depth_sweep leaf
PARK_XYZ = (0.0, 0.0, -100.0)  # the unused occluder waits here, out of every view
# Leaves in front of fruit (scenario prop groups "occluders*") are visual only, but a real gripper sweeps
# them aside: a leaf whose centre comes inside the finger envelope (ahead of the palm up to the finger tips
# plus a margin, within LEAF_PUSH_HALF_WIDTH_M of the approach axis) is moved LEAF_PUSH_SHIFT_M sideways,
# away from the axis, and stays there. Checked every LEAF_PUSH_PERIOD_STEPS physics steps.
LEAF_PUSH_GROUP_PREFIX = "occluders"
LEAF_PUSH_REACH_M = FINGER_LENGTH + 0.03
LEAF_PUSH_HALF_WIDTH_M = 0.10
LEAF_PUSH_SHIFT_M = 0.12
LEAF_PUSH_PERIOD_STEPS = 12
# Far-away hanging fruit are frozen (static, stem constraint removed) while the robot is away: with 600
# fruit on their stems the solver alone ran the world at 0.3x real time. Nothing but the robot moves a
# hanging fruit and it hangs still (measured drift 0.0), so it stays where it was (drawn coarser, below).
# A fruit thaws once the chassis comes within FREEZE_RADIUS_M (xy, base_link to fruit), freezes again beyond
# FREEZE_RADIUS_M + FREEZE_HYSTERESIS_M; the arm reaches ~0.6 m from its base, the chassis ~0.4 m.
FREEZE_RADIUS_M = 1.2
FREEZE_HYSTERESIS_M = 0.2
# Frozen fruit are drawn with a coarser spheroid (a far fruit is <= 60 px wide in any camera; the EGL/llvmpipe
# rasteriser's cost follows the vertex count: 600 fruit took the hand image from 22 to 64 ms).
FINE_SPHEROID = (14, 24)  # (latitude, longitude) segments
COARSE_SPHEROID = (8, 12)
FREEZE_PERIOD_STEPS = 24
# Crate exchange: once BIN_CAPACITY_FRUIT fruit rest in the bin they are unloaded into a crate at once
# (event fruit_unloaded, state stays IN_BIN, the body leaves the simulation). No time is charged for the
# exchange. 12: the arm releases a fruit over one of six slots on its own side of the 0.24 x 0.40 x 0.15 m
# bin (the waist cannot reach across), two layers of 7.5 cm oranges deep; a row on one side only (citrus)
# fills one half: with 15, in 9 citrus runs (2026-12-17) 7 fruit came to rest on the pile above the walls
# (z 0.45-0.48 m, counted as dropped), 6 of them at the 11th-16th release.
BIN_CAPACITY_FRUIT = 12
# ... or once BIN_HALF_CAPACITY_FRUIT rest in one half (left or right of the bin's centre line): the crate
# is exchanged when the half the arm fills is full. In the citrus runs of 2026-12-17/18 (rows on one side,
# bins exchanged at 15 or 12 fruit), the 13th-14th release since an exchange was lost 10 times in 22, the
# 9th-12th 3 times in 138: a half holds ~11 dropped oranges, not 12.
BIN_HALF_CAPACITY_FRUIT = 10
MAX_ARM_LAG = np.array([0.05, 0.15, 0.15, 0.15, 0.15])  # setpoint may lead the joint by this much (m, rad)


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


@dataclass(frozen=True)
class CameraFrame:
    camera: str
    rgb: NDArray[np.uint8]  # (H, W, 3), row 0 = top, column 0 = left (ROS optical convention)
    model: PinholeCamera
    world_T_optical: NDArray[np.float64]
    time_s: float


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
class _Fruit:
    spec: FruitSpec
    body: int
    state: int = ATTACHED
    on_plant: bool = True
    stem_pivot: tuple[float, float, float] = (0.0, 0.0, 0.0)  # world point the stem holds (map)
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
    frozen: bool = False  # static and off its stem while the robot is far (see FREEZE_RADIUS_M)
    coarse: bool = False  # the body has the coarse mesh (frozen fruit only)
    unloaded_pose: tuple[Any, Any] | None = None  # in a crate: no body, last (position, quaternion)


@dataclass
class _RobotState:
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    v_cmd: float = 0.0
    w_cmd: float = 0.0
    v: float = 0.0
    w: float = 0.0
    arm_mode: str = "hold"  # hold | velocity | position
    q_sp: NDArray[np.float64] = field(default_factory=lambda: np.zeros(5))
    qd_cmd: NDArray[np.float64] = field(default_factory=lambda: np.zeros(5))
    q_target: NDArray[np.float64] = field(default_factory=lambda: np.zeros(5))
    qd_sp: NDArray[np.float64] = field(default_factory=lambda: np.zeros(5))
    closure_cmd: float = 0.0


@dataclass(frozen=True)
class _Token:
    """An opaque World.save_state() snapshot."""

    time_s: float
    robot: _RobotState
    fruits: dict[str, dict[str, Any]]
    events: tuple[WorldEvent, ...]
    joints: tuple[tuple[float, float], ...]
    occluder: tuple[Any, Any] | None
    leaves: tuple[tuple[bool, tuple[float, ...]], ...] = ()  # (pushed, position) per pushable leaf
    crates_filled: int = 0


@dataclass
class _Leaf:
    """A pushable leaf: its own visual-only body at `home` until the gripper sweeps it aside."""

    body: int
    home_xyz: tuple[float, float, float]
    home_quat: tuple[float, float, float, float]
    pushed: bool = False


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence the C-level stdout chatter of the EGL plugin (keeps benches' last-line JSON clean)."""
    try:
        fd = os.dup(1)
    except OSError:
        yield
        return
    sys.stdout.flush()
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        _LIBC.fflush(None)  # what C printed into its stdio buffer goes to /dev/null, not after our output
        os.dup2(fd, 1)
        os.close(fd)


_LIBC = ctypes.CDLL(None)


def _pose_to_T(pos: Sequence[float], quat: Sequence[float]) -> NDArray[np.float64]:
    return make_transform(pos, quaternion_to_matrix(quat))


def _segment_fraction_offset(fraction: float) -> float:
    """t in [-1, 1] such that the part of a unit disk with x <= t has area `fraction` (bisection)."""
    lo, hi = -1.0, 1.0
    for _ in range(60):
        t = 0.5 * (lo + hi)
        covered = 1.0 - (math.acos(t) - t * math.sqrt(max(0.0, 1 - t * t))) / math.pi
        lo, hi = (t, hi) if covered < fraction else (lo, t)
    return 0.5 * (lo + hi)


def _stem_prop(spec: FruitSpec) -> PropSpec | None:
    """The visual pedicel / string from a fruit's top up to spec.stem_top (None if it has none)."""
    top_z = spec.position[2] + spec.axes_m[2] / 2.0
    if spec.stem_top is None or spec.stem_top[2] <= top_z + 1e-3:
        return None
    length = spec.stem_top[2] - top_z
    x, y = spec.position[0], spec.position[1]
    return PropSpec(
        "cylinder", (x, y, top_z + length / 2), (0, 0, 0), (0.0025, length, 0), (0.3, 0.45, 0.2, 1.0)
    )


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
    ) -> None:
        if not (np.isfinite(time_step) and 1e-4 <= time_step <= 0.05):
            raise WorldConfigError("time_step", f"must be in [1e-4, 0.05] s, got {time_step}")
        if renderer not in ("auto", "egl", "tiny"):
            raise WorldConfigError("renderer", f"must be auto, egl or tiny, got {renderer!r}")
        self.config_dir = Path(config_dir) if config_dir is not None else default_config_dir()
        self.robot_config: RobotConfig = load_robot_config(self.config_dir)
        if isinstance(scenario, Scenario):
            self.scenario = scenario
        else:
            self.scenario = load_scenario(scenario, seed, self.config_dir, self.robot_config, overrides)
        self.physics = fruit_physics or FruitPhysics()
        self.time_step = float(time_step)
        self._steps = 0
        self._events: list[WorldEvent] = []
        self._tmp = tempfile.TemporaryDirectory(prefix="picker_world_")
        self._p = bullet_client.BulletClient(connection_mode=pybullet.DIRECT)
        p = self._p
        p.setGravity(0, 0, -9.81)
        p.setTimeStep(self.time_step)
        p.setPhysicsEngineParameter(deterministicOverlappingPairs=1, numSolverIterations=50)
        self.renderer_name = self._init_renderer(renderer)
        self._rendered = False
        # EGL: single projective-texture pass (no cast shadows, ~2x faster); False = PyBullet's default
        # two-pass shadow-mapped render (kept for comparison in the sim benchmark).
        self.egl_single_pass = True
        self._mesh_count = 0
        self._bright = self.scenario.lighting.brightness
        self._build_robot()
        self._fruits: dict[str, _Fruit] = {}
        self._fruit_shapes: dict[tuple[Any, ...], tuple[int, int]] = {}  # (id, axes, hsv, coarse) -> shapes
        for spec in self.scenario.fruits:
            self._add_fruit(spec)
        stems = [st for st in (_stem_prop(f) for f in self.scenario.fruits) if st is not None]
        self._leaves: list[_Leaf] = []
        self.leaves_pushed_total = 0
        self._build_props(list(self.scenario.props) + stems)
        self._occluder: int | None = None
        self.freeze_radius_m: float | None = FREEZE_RADIUS_M  # None: every fruit stays dynamic
        self.bin_capacity = BIN_CAPACITY_FRUIT
        self.bin_half_capacity = BIN_HALF_CAPACITY_FRUIT
        self.crates_filled = 0
        self._cameras = self._make_cameras()
        for vp in self.scenario.view_placements:
            self._apply_view_placement(vp, "sweep_0")
        self._initial = self.save_state()

    # ---- construction --------------------------------------------------------------------------------

    def _init_renderer(self, choice: str) -> str:
        if choice in ("auto", "egl"):
            loader = pkgutil.get_loader("eglRenderer")
            plugin = -1
            if loader is not None:
                with _quiet_stdout():
                    plugin = self._p.loadPlugin(loader.get_filename(), "_eglRendererPlugin")  # type: ignore[attr-defined]
            if plugin >= 0:
                self._render_flag = pybullet.ER_BULLET_HARDWARE_OPENGL
                return "egl"
            if choice == "egl":
                raise WorldConfigError("renderer", "the EGL plugin did not load (no libEGL / Mesa?)")
        self._render_flag = pybullet.ER_TINY_RENDERER
        return "tiny"

    def _build_robot(self) -> None:
        p, cfg = self._p, self.robot_config
        urdf_path = Path(self._tmp.name) / "picker.urdf"
        urdf_path.write_text(robot_urdf(cfg))
        start = self.scenario.robot
        self._robot = p.loadURDF(
            str(urdf_path),
            basePosition=[start.x, start.y, 0.0],
            baseOrientation=p.getQuaternionFromEuler([0, 0, start.yaw]),
            useFixedBase=True,
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
        )
        self._joint_index: dict[str, int] = {}
        self._link_index: dict[str, int] = {"base_link": -1}
        for j in range(p.getNumJoints(self._robot)):
            info = p.getJointInfo(self._robot, j)
            self._joint_index[info[1].decode()] = j
            self._link_index[info[12].decode()] = j
            p.changeDynamics(self._robot, j, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0)
        self._arm_j = [self._joint_index[n] for n in JOINT_NAMES]
        self._finger_j = [self._joint_index[n] for n in FINGER_JOINT_NAMES]
        self._q_lo = np.array(cfg.joint_lower)
        self._q_hi = np.array(cfg.joint_upper)
        self._qd_max = np.array(cfg.arm.max_joint_speed)
        self._forces = np.array([3000.0, 300.0, 300.0, 300.0, 150.0])
        self._state = _RobotState(x=start.x, y=start.y, yaw=start.yaw)
        q0 = np.array([start.lift, *start.arm])
        self._check_joint_vector(q0, "scenario robot start")
        q0 = np.clip(q0, self._q_lo, self._q_hi)
        self.reset_joint_positions(q0)
        for j in self._finger_j:
            p.resetJointState(self._robot, j, 0.0)
        self._chassis_top = cfg.chassis.wheel_radius + cfg.chassis.height
        self._bin_lo, self._bin_hi = (np.array(b) for b in bin_interior_bounds(self._chassis_top))
        self._finger_links = [self._link_index["finger_left_link"], self._link_index["finger_right_link"]]
        self._tool = self._link_index["tool_link"]

    def _visual(self, prop: PropSpec) -> int:
        rgba = list(prop.rgba)
        rgba[:3] = [min(1.0, c * self._bright) for c in rgba[:3]]
        if prop.kind == "box":
            return self._p.createVisualShape(
                pybullet.GEOM_BOX, halfExtents=[s / 2 for s in prop.size], rgbaColor=rgba
            )
        if prop.kind == "cylinder":
            return self._p.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=prop.size[0], length=prop.size[1], rgbaColor=rgba
            )
        raise WorldConfigError(f"prop.kind={prop.kind}", "unknown prop kind (box | cylinder)")

    def _collision(self, prop: PropSpec) -> int:
        if not prop.collision:
            return -1
        if prop.kind == "box":
            return self._p.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[s / 2 for s in prop.size])
        return self._p.createCollisionShape(pybullet.GEOM_CYLINDER, radius=prop.size[0], height=prop.size[1])

    def _build_props(self, props: Sequence[PropSpec]) -> None:
        """Static props: colliding ones as primitive bodies, visual-only ones merged into one mesh per
        (quantised) colour, which keeps draw calls, and so render time, low."""
        p = self._p
        buckets: dict[tuple[float, ...], list[Triangles]] = {}
        for pr in props:
            if not pr.collision and pr.group.startswith(LEAF_PUSH_GROUP_PREFIX):
                quat = p.getQuaternionFromEuler(pr.rpy)
                body = p.createMultiBody(0, -1, self._visual(pr), basePosition=pr.position, baseOrientation=quat)
                self._leaves.append(_Leaf(body, tuple(pr.position), tuple(quat)))  # type: ignore[arg-type]
                continue
            if pr.collision:
                p.createMultiBody(
                    0,
                    self._collision(pr),
                    self._visual(pr),
                    basePosition=pr.position,
                    baseOrientation=p.getQuaternionFromEuler(pr.rpy),
                )
                continue
            world_T_prop = make_transform(pr.position, rpy_to_matrix(*pr.rpy))
            if pr.kind == "box":
                tris = box_triangles(pr.size, world_T_prop)
            elif pr.kind == "cylinder":
                tris = cylinder_triangles(pr.size[0], pr.size[1], world_T_prop)
            else:
                raise WorldConfigError(f"prop.kind={pr.kind}", "unknown prop kind (box | cylinder)")
            key = tuple(round(c * COLOUR_LEVELS) / COLOUR_LEVELS for c in pr.rgba)
            buckets.setdefault(key, []).append(tris)
        for key, parts in buckets.items():
            self._mesh_count += 1
            path = Path(self._tmp.name) / f"scenery_{self._mesh_count}.obj"
            write_obj(path, parts)
            rgba = [min(1.0, c * self._bright) for c in key[:3]] + [key[3]]
            vis = p.createVisualShape(pybullet.GEOM_MESH, fileName=str(path), rgbaColor=rgba)
            p.createMultiBody(0, -1, vis, basePosition=[0, 0, 0])

    def _add_fruit(self, spec: FruitSpec) -> _Fruit:
        if spec.id in getattr(self, "_fruits", {}):
            raise WorldCommandError(f"fruit id {spec.id!r} already exists")
        fr = _Fruit(spec=spec, body=self._fruit_body(spec))
        top = (spec.position[0], spec.position[1], spec.position[2] + spec.axes_m[2] / 2.0)
        fr.stem_pivot = top
        self._attach_stem(fr)
        self._fruits[spec.id] = fr
        return fr

    def _fruit_body(
        self,
        spec: FruitSpec,
        coarse: bool = False,
        pose: tuple[Any, Any] | None = None,
    ) -> int:
        """A body for the fruit: fine mesh and dynamic, or (frozen) coarse mesh and static. Shapes are made
        once per fruit and level of detail."""
        p = self._p
        key = (spec.id, spec.axes_m, spec.hsv, coarse)
        if key not in self._fruit_shapes:
            axes = np.asarray(spec.axes_m)
            rgba = list(hsv_to_rgba(spec.hsv, self._bright))
            vis = p.createVisualShape(
                pybullet.GEOM_MESH, fileName=str(self._spheroid_file(axes / 2.0, coarse)), rgbaColor=rgba
            )
            col = p.createCollisionShape(pybullet.GEOM_SPHERE, radius=float(axes.mean() / 2.0))
            self._fruit_shapes[key] = (vis, col)
        vis, col = self._fruit_shapes[key]
        pos, orn = pose if pose is not None else (spec.position, (0.0, 0.0, 0.0, 1.0))
        body = p.createMultiBody(
            0.0 if coarse else self.physics.mass_kg, col, vis, basePosition=pos, baseOrientation=orn
        )
        p.changeDynamics(
            body,
            -1,
            lateralFriction=0.8,
            rollingFriction=0.001,
            spinningFriction=0.001,
            linearDamping=0.05,
            angularDamping=0.05,
            restitution=0.1,
        )
        for link in self._finger_links:
            p.setCollisionFilterPair(self._robot, body, link, -1, 0)
        return body

    def _spheroid_file(self, semi_axes: NDArray[np.float64], coarse: bool = False) -> Path:
        """One OBJ per fruit size (0.01 mm resolution) and level of detail, shared by fruit of that size."""
        key = "_".join(f"{round(v * 1e5):d}" for v in semi_axes)
        n_lat, n_lon = COARSE_SPHEROID if coarse else FINE_SPHEROID
        path = Path(self._tmp.name) / f"spheroid_{key}_{n_lat}x{n_lon}.obj"
        if not path.exists():
            write_spheroid(path, (float(semi_axes[0]), float(semi_axes[1]), float(semi_axes[2])), n_lat, n_lon)
        return path

    def _attach_stem(self, fr: _Fruit) -> None:
        half_h = fr.spec.axes_m[2] / 2.0
        cid = self._p.createConstraint(
            fr.body, -1, -1, -1, pybullet.JOINT_POINT2POINT, [0, 0, 0], [0, 0, half_h], list(fr.stem_pivot)
        )
        self._p.changeConstraint(cid, maxForce=self.physics.stem_max_force_n)
        fr.stem_cid = cid

    def _make_cameras(self) -> dict[str, PinholeCamera]:
        cfg = self.robot_config
        st, fc, hc = cfg.stereo, cfg.fixed_camera, cfg.hand_camera
        cx, cy = (st.width - 1) / 2.0, (st.height - 1) / 2.0
        left = PinholeCamera(st.width, st.height, st.fx, st.fy, cx, cy)
        right = PinholeCamera(st.width, st.height, st.fx, st.fy, cx, cy, tx=-st.fx * st.baseline)
        fixed = PinholeCamera(fc.width, fc.height, fc.fx, fc.fy, (fc.width - 1) / 2.0, (fc.height - 1) / 2.0)
        hand = PinholeCamera.from_fov(hc.width, hc.height, math.radians(hc.hfov_deg))
        return {"stereo_left": left, "stereo_right": right, "fixed_camera": fixed, "hand_camera": hand}

    # ---- time ----------------------------------------------------------------------------------------

    @property
    def time_s(self) -> float:
        return self._steps * self.time_step

    def step(self, n: int = 1) -> None:
        """Advance n fixed physics steps (actuators, physics, fruit life cycle)."""
        if n < 0:
            raise WorldCommandError(f"step count must be >= 0, got {n}")
        for _ in range(int(n)):
            self._step_chassis()
            self._step_arm()
            self._step_gripper()
            self._p.stepSimulation()
            self._steps += 1
            self._step_fruits()
            if self._leaves and self._steps % LEAF_PUSH_PERIOD_STEPS == 0:
                self._push_leaves()
            if self.freeze_radius_m is not None and self._steps % FREEZE_PERIOD_STEPS == 0:
                self._freeze_far_fruit(self.freeze_radius_m)

    def _freeze_far_fruit(self, radius_m: float) -> None:
        s = self._state
        for fr in self._fruits.values():
            if fr.state != ATTACHED or not fr.on_plant:
                continue
            d = math.hypot(fr.stem_pivot[0] - s.x, fr.stem_pivot[1] - s.y)
            if fr.frozen and d < radius_m:
                self._set_frozen(fr, False)
            elif not fr.frozen and d > radius_m + FREEZE_HYSTERESIS_M:
                self._set_frozen(fr, True)

    def _set_frozen(self, fr: _Fruit, frozen: bool) -> None:
        """Freeze: static coarse body, off its stem, at rest where it hangs. Thaw: dynamic fine body again,
        back on its stem."""
        if fr.frozen == frozen:
            return
        if fr.stem_cid is not None:
            self._p.removeConstraint(fr.stem_cid)
        fr.stem_cid = None
        self._set_detail(fr, coarse=frozen)
        fr.frozen = frozen
        if not frozen and fr.on_plant:
            self._attach_stem(fr)

    def _set_detail(self, fr: _Fruit, coarse: bool) -> None:
        """Swap the body (no constraint may hold it) for the other level of detail, at the same pose."""
        if fr.coarse == coarse:
            return
        pose = self._p.getBasePositionAndOrientation(fr.body)
        self._p.removeBody(fr.body)
        fr.body = self._fruit_body(fr.spec, coarse, pose)
        fr.coarse = coarse

    def _push_leaves(self) -> None:
        """Sweep aside the leaves inside the finger envelope (see LEAF_PUSH_*)."""
        world_T_tool = self.link_transform("tool_link")
        tool_T_world = invert(world_T_tool)
        axis, origin = world_T_tool[:3, 0], world_T_tool[:3, 3]  # approach = tool +x
        for leaf in self._leaves:
            if leaf.pushed:
                continue
            c = np.asarray(leaf.home_xyz)
            rel = tool_T_world[:3, :3] @ c + tool_T_world[:3, 3]
            if not (-0.02 <= rel[0] <= LEAF_PUSH_REACH_M and math.hypot(rel[1], rel[2]) <= LEAF_PUSH_HALF_WIDTH_M):
                continue
            off = c - origin - float((c - origin) @ axis) * axis
            n = float(np.linalg.norm(off))
            side = off / n if n > 1e-6 else world_T_tool[:3, 2]
            self._p.resetBasePositionAndOrientation(
                leaf.body, (c + LEAF_PUSH_SHIFT_M * side).tolist(), list(leaf.home_quat)
            )
            leaf.pushed = True
            self.leaves_pushed_total += 1

    def close(self) -> None:
        if self._p is not None:
            with _quiet_stdout():
                self._p.disconnect()
            self._p = None  # type: ignore[assignment]
            self._tmp.cleanup()

    def __enter__(self) -> World:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- chassis -------------------------------------------------------------------------------------

    def base_pose(self) -> tuple[float, float, float]:
        s = self._state
        return (s.x, s.y, s.yaw)

    def base_twist(self) -> tuple[float, float]:
        return (self._state.v, self._state.w)

    def set_base_twist(self, vx: float, wz: float) -> tuple[float, float]:
        """Command the chassis twist (m/s, rad/s) in base_link, clamped to the limits; returns it clamped."""
        if not (math.isfinite(vx) and math.isfinite(wz)):
            raise WorldCommandError(f"chassis twist must be finite, got vx={vx} wz={wz}")
        ch = self.robot_config.chassis
        self._state.v_cmd = float(np.clip(vx, -ch.max_linear_speed, ch.max_linear_speed))
        self._state.w_cmd = float(np.clip(wz, -ch.max_angular_speed, ch.max_angular_speed))
        return (self._state.v_cmd, self._state.w_cmd)

    def teleport_base(self, x: float, y: float, yaw: float) -> None:
        s = self._state
        s.x, s.y, s.yaw, s.v, s.w, s.v_cmd, s.w_cmd = float(x), float(y), float(yaw), 0.0, 0.0, 0.0, 0.0
        self._p.resetBasePositionAndOrientation(
            self._robot, [s.x, s.y, 0.0], self._p.getQuaternionFromEuler([0, 0, s.yaw])
        )

    def _step_chassis(self) -> None:
        s, ch, dt = self._state, self.robot_config.chassis, self.time_step
        if s.v == 0.0 and s.w == 0.0 and s.v_cmd == 0.0 and s.w_cmd == 0.0:
            return
        dv = ch.max_linear_accel * dt
        # No angular acceleration limit in robot.yaml: use the wheels' linear limit at the chassis half-width.
        dw = ch.max_linear_accel / (ch.width / 2.0) * dt
        s.v += float(np.clip(s.v_cmd - s.v, -dv, dv))
        s.w += float(np.clip(s.w_cmd - s.w, -dw, dw))
        s.x += s.v * math.cos(s.yaw + 0.5 * s.w * dt) * dt
        s.y += s.v * math.sin(s.yaw + 0.5 * s.w * dt) * dt
        s.yaw = math.atan2(math.sin(s.yaw + s.w * dt), math.cos(s.yaw + s.w * dt))
        self._p.resetBasePositionAndOrientation(
            self._robot, [s.x, s.y, 0.0], self._p.getQuaternionFromEuler([0, 0, s.yaw])
        )

    # ---- arm -----------------------------------------------------------------------------------------

    def _check_joint_vector(self, q: NDArray[np.float64], what: str) -> None:
        if q.shape != (5,):
            raise WorldCommandError(
                f"{what}: expected 5 values (lift, waist, shoulder, elbow, wrist), got {q.shape}"
            )
        if not np.all(np.isfinite(q)):
            raise WorldCommandError(f"{what}: non-finite value in {q.tolist()}")

    def joint_positions(self) -> NDArray[np.float64]:
        return np.array([s[0] for s in self._p.getJointStates(self._robot, self._arm_j)])

    def joint_velocities(self) -> NDArray[np.float64]:
        return np.array([s[1] for s in self._p.getJointStates(self._robot, self._arm_j)])

    @property
    def joint_lower(self) -> NDArray[np.float64]:
        return self._q_lo.copy()

    @property
    def joint_upper(self) -> NDArray[np.float64]:
        return self._q_hi.copy()

    @property
    def joint_speed_limits(self) -> NDArray[np.float64]:
        return self._qd_max.copy()

    def command_joint_velocities(self, qd: ArrayLike) -> NDArray[np.float64]:
        """Velocity mode (m/s, rad/s). Clamped to the speed limits; returns the clamped command.

        NaN/inf or a wrong size raise WorldCommandError and leave the previous command in force.
        At a joint range limit the joint stops (the setpoint is clamped to the range).
        """
        v = np.asarray(qd, dtype=float).reshape(-1)
        self._check_joint_vector(v, "joint velocity command")
        clamped = np.clip(v, -self._qd_max, self._qd_max)
        s = self._state
        if s.arm_mode != "velocity":
            s.q_sp = self.joint_positions()
        s.arm_mode = "velocity"
        s.qd_cmd = clamped
        return clamped.copy()

    def command_joint_positions(self, q: ArrayLike) -> NDArray[np.float64]:
        """Position target (m, rad), approached at the speed limits. Clamped to the ranges; returns it."""
        t = np.asarray(q, dtype=float).reshape(-1)
        self._check_joint_vector(t, "joint position command")
        clamped = np.clip(t, self._q_lo, self._q_hi)
        s = self._state
        if s.arm_mode != "position":
            s.q_sp = self.joint_positions()
        s.arm_mode = "position"
        s.q_target = clamped
        return clamped.copy()

    def hold_arm(self) -> None:
        """Stop the arm where it is (the arm watchdog)."""
        s = self._state
        if s.arm_mode != "hold":
            s.q_sp = self.joint_positions()
        s.arm_mode = "hold"
        s.qd_cmd = np.zeros(5)

    def arm_mode(self) -> str:
        return self._state.arm_mode

    def reset_joint_positions(self, q: ArrayLike) -> None:
        """Teleport the arm joints (zero velocity) and hold there. For tests and bench set-up."""
        qv = np.asarray(q, dtype=float).reshape(-1)
        self._check_joint_vector(qv, "joint reset")
        qv = np.clip(qv, self._q_lo, self._q_hi)
        for j, v in zip(self._arm_j, qv):
            self._p.resetJointState(self._robot, j, float(v), 0.0)
        self._state.q_sp = qv.copy()
        self._state.qd_sp = np.zeros(5)
        self._state.qd_cmd = np.zeros(5)
        self._state.arm_mode = "hold"

    def _step_arm(self) -> None:
        """Setpoint generator (speed- and acceleration-limited) + the joints' PD motors tracking it."""
        s, dt = self._state, self.time_step
        acc = self._qd_max / ARM_ACCEL_TIME_S
        if s.arm_mode == "velocity":
            want = s.qd_cmd
        elif s.arm_mode == "position":
            err = s.q_target - s.q_sp
            # Time-optimal braking: never faster than what still stops at the target.
            want = np.sign(err) * np.minimum(self._qd_max, np.sqrt(2.0 * acc * np.abs(err)))
        else:
            want = np.zeros(5)
        qd = np.clip(want, s.qd_sp - acc * dt, s.qd_sp + acc * dt)
        q_new = s.q_sp + qd * dt
        if s.arm_mode == "position":
            # Snap onto the target once within one step (no limit cycle around it).
            close = np.abs(s.q_target - s.q_sp) <= np.abs(qd) * dt + 1e-9
            q_new = np.where(close, s.q_target, q_new)
            qd = np.where(close, 0.0, qd)
        q_new = np.clip(q_new, self._q_lo, self._q_hi)
        # Anti wind-up: a blocked joint must not accumulate a setpoint far ahead of it.
        q_now = self.joint_positions()
        q_new = np.clip(q_new, q_now - MAX_ARM_LAG, q_now + MAX_ARM_LAG)
        qd = np.where(q_new == s.q_sp + qd * dt, qd, (q_new - s.q_sp) / dt)
        s.q_sp, s.qd_sp = q_new, qd
        self._p.setJointMotorControlArray(
            self._robot,
            self._arm_j,
            pybullet.POSITION_CONTROL,
            targetPositions=q_new.tolist(),
            targetVelocities=qd.tolist(),
            forces=self._forces.tolist(),
            positionGains=[0.3] * 5,
            velocityGains=[1.0] * 5,
        )

    # ---- gripper -------------------------------------------------------------------------------------

    def finger_positions(self) -> tuple[float, float]:
        st = self._p.getJointStates(self._robot, self._finger_j)
        return (float(st[0][0]), float(st[1][0]))

    def finger_velocities(self) -> tuple[float, float]:
        st = self._p.getJointStates(self._robot, self._finger_j)
        return (float(st[0][1]), float(st[1][1]))

    def gripper_closure(self) -> float:
        left, right = self.finger_positions()
        return float(np.clip((left + right) / (2 * self.robot_config.gripper.finger_travel), 0.0, 1.0))

    def command_gripper(self, closure: float) -> float:
        """0 = open .. 1 = closed (clamped). NaN/inf raise WorldCommandError. Returns the clamped value."""
        if not math.isfinite(closure):
            raise WorldCommandError(f"gripper closure must be finite, got {closure}")
        self._state.closure_cmd = float(np.clip(closure, 0.0, 1.0))
        return self._state.closure_cmd

    def _tool_T(self) -> NDArray[np.float64]:
        ls = self._p.getLinkState(self._robot, self._tool, computeForwardKinematics=True)
        return _pose_to_T(ls[4], ls[5])

    def _between_fingers(self, tool_T_world: NDArray[np.float64], fr: _Fruit) -> tuple[float, float] | None:
        """Finger contact positions (left, right) (m) for a fruit whose centre is between the fingers."""
        pos, _ = self._p.getBasePositionAndOrientation(fr.body)
        c = tool_T_world[:3, :3] @ np.asarray(pos) + tool_T_world[:3, 3]
        r = float(np.mean(fr.spec.axes_m)) / 2.0
        gap = self.robot_config.gripper.open_gap
        if not (0.0 <= c[0] <= FINGER_LENGTH and abs(c[1]) <= FINGER_HEIGHT / 2 + 0.6 * r):
            return None
        q_left, q_right = gap / 2 + c[2] - r, gap / 2 - c[2] - r
        if q_left < 0.0 or q_right < 0.0:
            return None
        return (q_left, q_right)

    def _step_gripper(self) -> None:
        g = self.robot_config.gripper
        target = self._state.closure_cmd * g.finger_travel
        targets = [target, target]
        held = next((f for f in self._fruits.values() if f.grasp_cid is not None), None)
        if held is not None:
            contact = self._contact_of(held)
            if target + 1e-4 < min(contact):  # opening: let go
                self._release(held)
            else:
                targets = [min(target, contact[0] + 0.001), min(target, contact[1] + 0.001)]
        elif target > 0.0:
            tool_T_world = invert(self._tool_T())
            q_now = self.finger_positions()
            for fr in self._fruits.values():
                if fr.state not in (ATTACHED, DETACHED, DROPPED):
                    continue
                between = self._between_fingers(tool_T_world, fr)
                if between is None:
                    continue
                targets = [min(target, between[0]), min(target, between[1])]
                if target >= max(between) and all(abs(q - c) < 1.5e-3 for q, c in zip(q_now, between)):
                    self._grasp(fr, between)
                break
        for j, t in zip(self._finger_j, targets):
            self._p.setJointMotorControl2(
                self._robot,
                j,
                pybullet.POSITION_CONTROL,
                targetPosition=t,
                force=100.0,
                maxVelocity=g.finger_speed,
            )

    def _contact_of(self, fr: _Fruit) -> tuple[float, float]:
        assert fr.grasp_tool_T_fruit is not None
        c = fr.grasp_tool_T_fruit[:3, 3]
        r = float(np.mean(fr.spec.axes_m)) / 2.0
        gap = self.robot_config.gripper.open_gap
        return (gap / 2 + c[2] - r, gap / 2 - c[2] - r)

    def _grasp(self, fr: _Fruit, contact: tuple[float, float]) -> None:
        p = self._p
        world_T_tool = self._tool_T()
        pos, quat = p.getBasePositionAndOrientation(fr.body)
        world_T_fruit = _pose_to_T(pos, quat)
        tool_T_fruit = invert(world_T_tool) @ world_T_fruit
        cid = self._fix(self._tool, fr.body, tool_T_fruit, self.physics.grasp_max_force_n)
        fr.grasp_cid = cid
        fr.grasp_tool_T_fruit = tool_T_fruit
        fr.grasp_world_R_fruit = world_T_fruit[:3, :3]
        self._clear_bin(fr)
        fr.state = GRASPED
        self._event("fruit_grasped", fr, f"on_plant={fr.on_plant}")

    def _release(self, fr: _Fruit) -> None:
        if fr.grasp_cid is not None:
            self._p.removeConstraint(fr.grasp_cid)
        fr.grasp_cid = None
        fr.grasp_tool_T_fruit = None
        fr.grasp_world_R_fruit = None
        if fr.on_plant:
            fr.state = ATTACHED
            self._event("fruit_released", fr, "still on the plant")
        else:
            fr.state = DETACHED
            fr.free_since_s = self.time_s
            fr.slow_since_s = None
            fr.rest_anchor = None
            fr.inside_since_s = None
            self._event("fruit_released", fr, "falling")

    # ---- fruit life cycle ----------------------------------------------------------------------------

    def _event(self, kind: str, fr: _Fruit, detail: str) -> None:
        self._events.append(WorldEvent(self.time_s, kind, fr.spec.id, detail))

    def _clear_bin(self, fr: _Fruit) -> None:
        if fr.bin_cid is not None:
            self._p.removeConstraint(fr.bin_cid)
        fr.bin_cid = None
        fr.bin_base_T_fruit = None

    def _step_fruits(self) -> None:
        p = self._p
        for fr in self._fruits.values():
            if fr.state == GRASPED and fr.on_plant:
                pos, quat = p.getBasePositionAndOrientation(fr.body)
                world_R = quaternion_to_matrix(quat)
                anchor = np.asarray(pos) + world_R @ np.array([0.0, 0.0, fr.spec.axes_m[2] / 2.0])
                stretch = float(np.linalg.norm(anchor - np.asarray(fr.stem_pivot)))
                assert fr.grasp_world_R_fruit is not None
                rel = fr.grasp_world_R_fruit.T @ world_R
                twist = float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
                if stretch > self.physics.detach_pull_m or twist > self.physics.detach_twist_rad:
                    if fr.stem_cid is not None:
                        p.removeConstraint(fr.stem_cid)
                    fr.stem_cid = None
                    fr.on_plant = False
                    how = (
                        f"pull {stretch * 100:.1f} cm"
                        if stretch > self.physics.detach_pull_m
                        else f"twist {twist:.2f} rad"
                    )
                    self._event("fruit_detached", fr, how)
            elif fr.state == DETACHED:
                self._settle(fr)

    def _settle(self, fr: _Fruit) -> None:
        p = self._p
        pos, quat = p.getBasePositionAndOrientation(fr.body)
        now = self.time_s
        # At rest = within settle_speed * settle_time of one point for settle_time, not a velocity test:
        # citrus seed 2 (2026-12-18) had a fruit lying still (to the mm, 5 s) on the pile against the wall,
        # inside the bin, counted dropped after max_free_time_s; the velocity was the only test it could fail
        # (presumably the solver's jitter against the teleported chassis).
        drift = self.physics.settle_speed_mps * self.physics.settle_time_s
        if fr.rest_anchor is None or math.dist(pos, fr.rest_anchor) > drift:
            fr.rest_anchor, fr.slow_since_s = (float(pos[0]), float(pos[1]), float(pos[2])), now
        base_T_world = invert(self.link_transform("base_link"))
        c = base_T_world[:3, :3] @ np.asarray(pos) + base_T_world[:3, 3]
        inside = bool(np.all(c >= self._bin_lo) and np.all(c <= self._bin_hi))
        if not inside:
            fr.inside_since_s = None
        elif fr.inside_since_s is None:
            fr.inside_since_s = now
        rested = fr.slow_since_s is not None and now - fr.slow_since_s >= self.physics.settle_time_s
        # The chassis is teleported (a fixed base): its floor does not carry a loose fruit by friction, its
        # walls push it along, so a fruit riding a driving chassis never comes to rest (it used to be declared
        # DROPPED after max_free_time_s). Inside the bin's volume for settle_time_s while it moves counts.
        moving = self._state.v != 0.0 or self._state.w != 0.0
        if moving and fr.inside_since_s is not None and now - fr.inside_since_s >= self.physics.settle_time_s:
            rested = True
        if inside and rested:
            world_T_fruit = _pose_to_T(pos, quat)
            base_T_fruit = base_T_world @ world_T_fruit
            cid = self._fix(-1, fr.body, base_T_fruit, BIN_HOLD_FORCE_N)
            fr.bin_cid, fr.bin_base_T_fruit, fr.state = cid, base_T_fruit, IN_BIN
            self._event("fruit_in_bin", fr, "")
            in_bin = [f for f in self._fruits.values() if f.state == IN_BIN and f.unloaded_pose is None]
            left = sum(1 for f in in_bin if f.bin_base_T_fruit is not None
                       and f.bin_base_T_fruit[1, 3] >= BIN_CENTER_XY[1])
            if len(in_bin) >= self.bin_capacity or max(left, len(in_bin) - left) >= self.bin_half_capacity:
                self.crates_filled += 1
                for f in in_bin:
                    self._unload(f)
        elif rested or now - fr.free_since_s > self.physics.max_free_time_s:
            fr.state = DROPPED
            self._event("fruit_dropped", fr, f"at ({pos[0]:.2f}, {pos[1]:.2f}, {pos[2]:.2f})")

    def _unload(self, fr: _Fruit) -> None:
        """Into the crate: the body leaves the simulation, the fruit stays IN_BIN."""
        self._drop_constraints(fr)
        fr.unloaded_pose = self._p.getBasePositionAndOrientation(fr.body)
        fr.bin_base_T_fruit = None
        self._p.removeBody(fr.body)
        fr.body = -1
        self._event("fruit_unloaded", fr, f"crate {self.crates_filled}")

    def _fruit_pose(self, fr: _Fruit) -> tuple[Any, Any]:
        if fr.unloaded_pose is not None:
            return fr.unloaded_pose
        return self._p.getBasePositionAndOrientation(fr.body)

    def frozen_fruit_ids(self) -> set[str]:
        """Hanging fruit currently frozen because the robot is far (see FREEZE_RADIUS_M)."""
        return {fid for fid, fr in self._fruits.items() if fr.frozen}

    def fruits(self) -> list[FruitTruth]:
        """Ground truth of every fruit (evaluation only: never feed this to a controller or estimator)."""
        out = []
        for fr in self._fruits.values():
            pos, _ = self._fruit_pose(fr)
            s = fr.spec
            out.append(
                FruitTruth(
                    s.id,
                    (float(pos[0]), float(pos[1]), float(pos[2])),
                    s.diameter_m,
                    s.axes_m,
                    s.stage,
                    s.ripeness,
                    s.hsv,
                    fr.state,
                    fr.on_plant,
                )
            )
        return out

    def events(self) -> list[WorldEvent]:
        out, self._events = self._events, []
        return out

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
        pos = tuple(float(v) for v in position)
        ax = tuple(float(v) for v in axes_m)
        if len(pos) != 3 or len(ax) != 3 or not all(map(math.isfinite, pos + ax)) or min(ax) <= 0:
            raise WorldCommandError(f"bad fruit placement position={position!r} axes={axes_m!r}")
        if stage not in (0, 1, 2):
            raise WorldCommandError(f"stage must be 0, 1 or 2, got {stage}")
        r_s, hsv_s = tomato_colour(np.random.default_rng(seed), stage)
        fid = fruit_id or f"placed_{len(self._fruits):03d}"
        spec = FruitSpec(
            fid,
            pos,
            ax,
            stage,
            r_s if ripeness is None else float(ripeness),  # type: ignore[arg-type]
            hsv or hsv_s,
            None,
        )
        self._add_fruit(spec)
        return fid

    def move_fruit(self, fruit_id: str, position: Sequence[float]) -> None:
        """Re-hang an attached, not grasped fruit at a new centre (m, map)."""
        fr = self._fruit(fruit_id)
        self._set_frozen(fr, False)
        if fr.state != ATTACHED or fr.stem_cid is None:
            raise WorldCommandError(
                f"fruit {fruit_id!r} is {STATE_NAMES[fr.state]}, only ATTACHED fruit can move"
            )
        pos = [float(v) for v in position]
        if len(pos) != 3 or not all(map(math.isfinite, pos)):
            raise WorldCommandError(f"bad position {position!r} for fruit {fruit_id!r}")
        self._p.resetBasePositionAndOrientation(fr.body, pos, [0, 0, 0, 1])
        self._p.resetBaseVelocity(fr.body, [0, 0, 0], [0, 0, 0])
        fr.stem_pivot = (pos[0], pos[1], pos[2] + fr.spec.axes_m[2] / 2.0)
        self._p.changeConstraint(fr.stem_cid, list(fr.stem_pivot), maxForce=self.physics.stem_max_force_n)

    def remove_fruit(self, fruit_id: str) -> None:
        """Take a fruit out of the world (its body is deleted)."""
        fr = self._fruit(fruit_id)
        self._drop_constraints(fr)
        if fr.unloaded_pose is None:
            self._p.removeBody(fr.body)
        del self._fruits[fruit_id]

    def _drop_constraints(self, fr: _Fruit) -> None:
        for cid in (fr.stem_cid, fr.grasp_cid, fr.bin_cid):
            if cid is not None:
                self._p.removeConstraint(cid)
        fr.stem_cid = fr.grasp_cid = fr.bin_cid = None

    def _fix(
        self, parent_link: int, child: int, parent_T_child: NDArray[np.float64], max_force: float
    ) -> int:
        """A fixed constraint holding body `child` at parent_T_child relative to a robot link (-1 = base)."""
        cid = self._p.createConstraint(
            self._robot,
            parent_link,
            child,
            -1,
            pybullet.JOINT_FIXED,
            [0, 0, 0],
            parent_T_child[:3, 3].tolist(),
            [0, 0, 0],
            parentFrameOrientation=matrix_to_quaternion(parent_T_child[:3, :3]).tolist(),
        )
        self._p.changeConstraint(cid, maxForce=max_force)
        return cid

    def _fruit(self, fruit_id: str) -> _Fruit:
        try:
            return self._fruits[fruit_id]
        except KeyError:
            raise WorldCommandError(
                f"unknown fruit {fruit_id!r} (known: {sorted(self._fruits)[:10]}...)"
            ) from None

    def place_fruit_in_view(
        self,
        camera: str,
        distance_m: float,
        lateral_m: Sequence[float] = (0.0, 0.0),
        occlusion: float = 0.0,
        *,
        axes_m: Sequence[float] = (0.07, 0.07, 0.07),
        stage: int = RIPE,
        fruit_id: str = "sweep_0",
    ) -> str:
        """Put (or move) one fruit at `distance_m` along `camera`'s optical axis, offset by lateral_m
        (optical x, y in m), with a leaf hiding `occlusion` (0..0.9) of its image disk from the left.
        Returns the fruit id."""
        self._apply_view_placement(
            ViewPlacement(
                camera,
                float(distance_m),
                (float(lateral_m[0]), float(lateral_m[1])),
                float(occlusion),
                (float(axes_m[0]), float(axes_m[1]), float(axes_m[2])),
                stage,
            ),
            fruit_id,
        )
        return fruit_id

    def _apply_view_placement(self, vp: ViewPlacement, fruit_id: str) -> None:
        if vp.camera not in CAMERAS:
            raise WorldCommandError(f"unknown camera {vp.camera!r} (known: {CAMERAS})")
        if not (0.05 <= vp.distance_m <= 10.0) or not 0.0 <= vp.occlusion <= 0.9:
            raise WorldCommandError(f"bad view placement distance={vp.distance_m} occlusion={vp.occlusion}")
        w_T_o = self.link_transform(OPTICAL_FRAMES[vp.camera])
        p_opt = np.array([vp.lateral_m[0], vp.lateral_m[1], vp.distance_m])
        centre = w_T_o[:3, :3] @ p_opt + w_T_o[:3, 3]
        old = self._fruits.get(fruit_id)
        if old is not None and (tuple(old.spec.axes_m) != tuple(vp.axes_m) or old.spec.stage != vp.stage):
            self.remove_fruit(fruit_id)
        if fruit_id in self._fruits:
            self.move_fruit(fruit_id, centre)
        else:
            self.place_fruit(centre, vp.axes_m, vp.stage, fruit_id=fruit_id, seed=self.scenario.seed)
        self._place_occluder(vp, w_T_o, p_opt)

    def _place_occluder(
        self, vp: ViewPlacement, w_T_o: NDArray[np.float64], p_opt: NDArray[np.float64]
    ) -> None:
        p = self._p
        far = [0.0, 0.0, -50.0]  # parked below the ground when unused
        if self._occluder is None:
            rgba = list(hsv_to_rgba((110, 0.7, 0.4), self._bright))
            vis = p.createVisualShape(
                pybullet.GEOM_BOX, halfExtents=list(OCCLUDER_HALF_EXTENTS), rgbaColor=rgba
            )
            self._occluder = p.createMultiBody(0, -1, vis, basePosition=far)
        if vp.occlusion <= 0.0:
            p.resetBasePositionAndOrientation(self._occluder, far, [0, 0, 0, 1])
            return
        cam = self._cameras[vp.camera]
        r = max(vp.axes_m) / 2.0
        z = float(p_opt[2])
        z_leaf = z - r - 0.01
        # Image disk: centre (u_c) and radius rho (px) of the sphere's silhouette, then the leaf edge.
        u_c = cam.fx * p_opt[0] / z + cam.cx
        rho = cam.fx * (float(np.mean(vp.axes_m)) / 2.0) / math.sqrt(max(z * z - r * r, 1e-9))
        t = _segment_fraction_offset(vp.occlusion)
        x_edge = (u_c + t * rho - cam.cx) / cam.fx * z_leaf
        y_centre = p_opt[1] / z * z_leaf
        centre_opt = np.array([x_edge - OCCLUDER_HALF_EXTENTS[0], y_centre, z_leaf])
        centre = w_T_o[:3, :3] @ centre_opt + w_T_o[:3, 3]
        quat = matrix_to_quaternion(w_T_o[:3, :3])
        p.resetBasePositionAndOrientation(self._occluder, centre.tolist(), quat.tolist())

    # ---- sensors -------------------------------------------------------------------------------------

    def photoelectric_blocked(self) -> bool:
        """The palm's photoelectric switch: anything within beam_trigger_distance along the approach axis."""
        t = self._tool_T()
        axis = t[:3, 0]
        start = t[:3, 3] + 1e-3 * axis
        end = t[:3, 3] + self.robot_config.gripper.beam_trigger_distance * axis
        hit = self._p.rayTest(start.tolist(), end.tolist())[0]
        return bool(hit[0] >= 0 and hit[0] != self._robot)

    def camera(self, name: str) -> PinholeCamera:
        try:
            return self._cameras[name]
        except KeyError:
            raise WorldCommandError(f"unknown camera {name!r} (known: {CAMERAS})") from None

    def mount(self, name: str) -> tuple[str, NDArray[np.float64]]:
        """(parent frame, parent_T_optical) of a camera; static, for /tf_static."""
        cfg = self.robot_config
        if name in ("stereo_left", "stereo_right"):
            side = 0.5 if name == "stereo_left" else -0.5
            # Shi: the pair's centre is the camera origin, 0.20 m ahead of the arm base, axes aligned with it;
            # the right camera sits +B along the left optical x (= -y of the arm base).
            off = np.asarray(cfg.stereo.offset_from_arm_base_xyz) + np.array(
                [0.0, side * cfg.stereo.baseline, 0.0]
            )
            return "arm_base_link", make_transform(off, BODY_R_OPTICAL)
        if name == "fixed_camera":
            fc = cfg.fixed_camera
            return "base_link", make_transform(
                fc.xyz_in_base_link, rpy_to_matrix(*fc.rpy_in_base_link) @ BODY_R_OPTICAL
            )
        if name == "hand_camera":
            return "tool_link", make_transform((0.0, 0.0, 0.0), TOOL_R_HAND_OPTICAL)
        raise WorldCommandError(f"unknown camera {name!r} (known: {CAMERAS})")

    def link_transform(self, frame: str) -> NDArray[np.float64]:
        """world_T_frame (4x4). Frames: map/odom (identity: exact odometry), LINK_FRAMES, optical frames."""
        if frame in ("map", "odom"):
            return np.eye(4)
        if frame == "base_link":
            pos, quat = self._p.getBasePositionAndOrientation(self._robot)
            return _pose_to_T(pos, quat)
        if frame in self._link_index:
            ls = self._p.getLinkState(self._robot, self._link_index[frame], computeForwardKinematics=True)
            return _pose_to_T(ls[4], ls[5])
        for cam, opt in OPTICAL_FRAMES.items():
            if frame == opt:
                parent, parent_T_opt = self.mount(cam)
                return self.link_transform(parent) @ parent_T_opt
        raise WorldCommandError(
            f"unknown frame {frame!r} (known: map, odom, {LINK_FRAMES}, {tuple(OPTICAL_FRAMES.values())})"
        )

    def link_transforms(self, frames: Sequence[str] = LINK_FRAMES) -> dict[str, NDArray[np.float64]]:
        """Several world_T_frame at once (one batched PyBullet query)."""
        idx = [self._link_index[f] for f in frames if f != "base_link" and f in self._link_index]
        states = self._p.getLinkStates(self._robot, idx, computeForwardKinematics=True) if idx else []
        by_idx = {i: _pose_to_T(s[4], s[5]) for i, s in zip(idx, states)}
        out: dict[str, NDArray[np.float64]] = {}
        for f in frames:
            t = by_idx.get(self._link_index.get(f, -2)) if f != "base_link" else None
            out[f] = t if t is not None else self.link_transform(f)
        return out

    def frame_tree_transforms(self, static: bool) -> list[tuple[str, str, NDArray[np.float64]]]:
        """(parent, child, parent_T_child) for FRAME_TREE edges (static ones or moving ones) plus, when
        static, the camera mounts. odom -> base_link is the chassis pose (odometry is exact in the sim)."""
        world_T = self.link_transforms(LINK_FRAMES)
        world_T["odom"] = np.eye(4)
        out = [(p, c, invert(world_T[p]) @ world_T[c]) for p, c, st in FRAME_TREE if st == static]
        if static:
            out += [(parent, OPTICAL_FRAMES[cam], t) for cam in CAMERAS for parent, t in [self.mount(cam)]]
        return out

    def render(self, name: str) -> CameraFrame:
        """Render a camera: rgb (H, W, 3) uint8 whose pixels follow camera(name)'s K exactly."""
        cam = self.camera(name)
        w_T_o = self.link_transform(OPTICAL_FRAMES[name])
        # OpenGL eye frame: x right, y up, looking down -z = optical frame rotated pi about x.
        w_T_gl = w_T_o @ np.diag([1.0, -1.0, -1.0, 1.0])
        view = invert(w_T_gl)
        near, far = NEAR_FAR_M[name]
        if self._rendered:
            rgb = self._render_pixels(cam, view, near, far)
        else:
            with _quiet_stdout():  # the EGL plugin prints its GL vendor on the first image
                rgb = self._render_pixels(cam, view, near, far)
            self._rendered = True
        return CameraFrame(name, rgb, cam, w_T_o, self.time_s)

    def render_fruit_labels(self, name: str) -> tuple[NDArray[np.int32], tuple[str, ...]]:
        """Ground truth (evaluation only): per pixel of camera `name`'s image, 1 + the index into the
        returned fruit ids of the fruit seen there, 0 where no fruit is (same geometry as render())."""
        cam = self.camera(name)
        w_T_gl = self.link_transform(OPTICAL_FRAMES[name]) @ np.diag([1.0, -1.0, -1.0, 1.0])
        near, far = NEAR_FAR_M[name]
        with _quiet_stdout():
            _, seg = self._rasterise(cam, invert(w_T_gl), near, far, labels=True)
        if seg is None:
            raise WorldCommandError("the renderer returned no segmentation mask")
        ids = tuple(self._fruits)
        table = np.zeros(max(int(seg.max()), 0) + 2, dtype=np.int32)  # body id + 1 -> label
        for k, fr in enumerate(self._fruits.values()):
            if fr.unloaded_pose is None and fr.body + 1 < len(table):
                table[fr.body + 1] = k + 1
        return table[seg + 1], ids

    def _render_pixels(
        self, cam: PinholeCamera, view: NDArray[np.float64], near: float, far: float
    ) -> NDArray[np.uint8]:
        return self._rasterise(cam, view, near, far, labels=False)[0]

    def _rasterise(
        self, cam: PinholeCamera, view: NDArray[np.float64], near: float, far: float, labels: bool
    ) -> tuple[NDArray[np.uint8], NDArray[np.int32] | None]:
        """Rasterise so that pixel (u, v) (OpenCV centres) is exactly where `cam` projects; with `labels`
        also PyBullet's segmentation mask (body id per pixel, -1 for none).

        Measured quirks (tests/unit/test_world_camera.py): TinyRenderer samples half a pixel off (+0.5 in u,
        -0.5 in v), compensated in the principal point; the EGL plugin resamples images wider than
        ~1100 px, so wide images are rendered as vertical strips and stitched.
        """
        lt = self.scenario.lighting
        kwargs: dict[str, Any] = {}
        du, dv = 0.0, 0.0
        max_w = cam.width
        if self._render_flag == pybullet.ER_TINY_RENDERER:
            du, dv = -0.5, 0.5
            kwargs = {
                "shadow": 0,
                "lightDirection": list(lt.direction),
                "lightAmbientCoeff": lt.ambient,
                "lightDiffuseCoeff": lt.diffuse,
                "lightSpecularCoeff": lt.specular,
            }
        else:
            max_w = EGL_MAX_STRIP_WIDTH
        flags = 0 if labels else pybullet.ER_NO_SEGMENTATION_MASK
        if self._render_flag != pybullet.ER_TINY_RENDERER and self.egl_single_pass:
            # The projective-texture pass is a single pass without the 4096^2 shadow map: half the time of
            # the default EGL path (measured, see benches), the same colours and lighting minus cast shadows
            # (TinyRenderer runs with shadow=0 too). Untextured bodies sample the default white texture.
            flags |= pybullet.ER_USE_PROJECTIVE_TEXTURE
        n_strips = -(-cam.width // max_w)
        edges = [round(k * cam.width / n_strips) for k in range(n_strips + 1)]
        out = np.empty((cam.height, cam.width, 3), dtype=np.uint8)
        seg_out = np.full((cam.height, cam.width), -1, dtype=np.int32) if labels else None
        view_l = view.T.reshape(-1).tolist()
        for u0, u1 in zip(edges[:-1], edges[1:]):
            strip = PinholeCamera(u1 - u0, cam.height, cam.fx, cam.fy, cam.cx - u0 + du, cam.cy + dv)
            proj = strip.gl_projection_matrix(near, far).T.reshape(-1).tolist()
            if flags & pybullet.ER_USE_PROJECTIVE_TEXTURE:
                kwargs["projectiveTextureView"] = view_l
                kwargs["projectiveTextureProj"] = proj
            _, _, px, _, seg = self._p.getCameraImage(
                strip.width,
                strip.height,
                viewMatrix=view_l,
                projectionMatrix=proj,
                renderer=self._render_flag,
                flags=flags,
                **kwargs,
            )
            out[:, u0:u1] = np.reshape(np.asarray(px, dtype=np.uint8), (strip.height, strip.width, 4))[
                :, :, :3
            ]
            if seg_out is not None:
                seg_out[:, u0:u1] = np.reshape(np.asarray(seg, dtype=np.int32), (strip.height, strip.width))
        return out, seg_out

    # ---- save / restore ------------------------------------------------------------------------------

    _SAVED_FIELDS = (
        "state",
        "on_plant",
        "stem_pivot",
        "grasp_tool_T_fruit",
        "grasp_world_R_fruit",
        "bin_base_T_fruit",
        "free_since_s",
        "slow_since_s",
        "rest_anchor",
        "inside_since_s",
        "frozen",
        "unloaded_pose",
    )

    def save_state(self) -> _Token:
        """Snapshot of everything that evolves: bodies' poses and velocities, joints, fruit life cycle,
        chassis and commands, pending events. (Own snapshot, not PyBullet's saveState, which cannot
        restore after bodies were added; contact warm-starting is not part of it.)"""
        p = self._p
        fruits = {}
        for fid, fr in self._fruits.items():
            pos, orn = self._fruit_pose(fr)
            lin, ang = ((0, 0, 0), (0, 0, 0)) if fr.unloaded_pose is not None else p.getBaseVelocity(fr.body)
            rec = {k: copy.deepcopy(getattr(fr, k)) for k in self._SAVED_FIELDS}
            rec.update(spec=fr.spec, pose=(pos, orn), velocity=(lin, ang))
            fruits[fid] = rec
        joints = [p.getJointState(self._robot, j)[:2] for j in range(p.getNumJoints(self._robot))]
        occ = p.getBasePositionAndOrientation(self._occluder) if self._occluder is not None else None
        return _Token(
            self.time_s,
            copy.deepcopy(self._state),
            fruits,
            tuple(self._events),
            tuple(joints),
            occ,
            tuple((leaf.pushed, tuple(p.getBasePositionAndOrientation(leaf.body)[0])) for leaf in self._leaves),
            self.crates_filled,
        )

    def restore_state(self, token: _Token) -> None:
        """Back to a saved state. Fruit added since are removed; fruit removed since come back."""
        p = self._p
        for fid in [f for f in self._fruits if f not in token.fruits]:
            self.remove_fruit(fid)
        for fr in self._fruits.values():
            self._drop_constraints(fr)
        for fid, saved in token.fruits.items():
            current = self._fruits.get(fid)
            if current is not None and current.spec != saved["spec"]:
                self.remove_fruit(fid)
                current = None
            fr = current if current is not None else self._add_fruit(saved["spec"])
            self._drop_constraints(fr)
            if fr.unloaded_pose is not None:  # back out of the crate
                fr.body, fr.unloaded_pose, fr.coarse = self._fruit_body(fr.spec), None, False
            for k in self._SAVED_FIELDS:
                setattr(fr, k, copy.deepcopy(saved[k]))
            if fr.unloaded_pose is not None:
                self._p.removeBody(fr.body)
                fr.body = -1
                continue
            self._set_detail(fr, coarse=fr.frozen)
            p.resetBasePositionAndOrientation(fr.body, *saved["pose"])
            p.resetBaseVelocity(fr.body, *saved["velocity"])
            if fr.on_plant and not fr.frozen:
                self._attach_stem(fr)
            if fr.grasp_tool_T_fruit is not None:
                fr.grasp_cid = self._fix(
                    self._tool, fr.body, fr.grasp_tool_T_fruit, self.physics.grasp_max_force_n
                )
            if fr.bin_base_T_fruit is not None:
                fr.bin_cid = self._fix(-1, fr.body, fr.bin_base_T_fruit, BIN_HOLD_FORCE_N)
        for j, (q, qd) in enumerate(token.joints):
            p.resetJointState(self._robot, j, q, qd)
        self._steps = int(round(token.time_s / self.time_step))
        self._state = copy.deepcopy(token.robot)
        self._events = list(token.events)
        self.crates_filled = token.crates_filled
        if self._occluder is not None:
            p.resetBasePositionAndOrientation(self._occluder, *(token.occluder or (PARK_XYZ, (0, 0, 0, 1))))
        for leaf, (pushed, xyz) in zip(self._leaves, token.leaves):
            leaf.pushed = pushed
            p.resetBasePositionAndOrientation(leaf.body, list(xyz), list(leaf.home_quat))
        s = self._state
        p.resetBasePositionAndOrientation(
            self._robot, [s.x, s.y, 0.0], p.getQuaternionFromEuler([0, 0, s.yaw])
        )

    def reset(self) -> None:
        """Back to the state right after construction."""
        self.restore_state(self._initial)
