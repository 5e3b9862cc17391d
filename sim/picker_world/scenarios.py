"""Seeded scenarios: YAML files in config/scenarios/<name>.yaml -> a Scenario (pure data, no PyBullet).

File format (every key optional except `kind`; unknown keys are errors naming the dotted key):

    kind: greenhouse_tomato        # one of KINDS
    description: free text
    params: {...}                  # the kind's parameters (see the *Params dataclasses below)
    robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.4, arm: [waist, shoulder, elbow, wrist]}   # start, map frame
    lighting: {randomize: true}    # per-seed light direction/intensity; false = a fixed default light

The same (file, seed, overrides) always gives the same Scenario. Positions are in the map frame (m),
colours are HSV with hue in degrees 0..360 (OpenCV hue = deg/2), s and v in 0..1.
Fruit stages: UNRIPE = 0, TURNING = 1, RIPE = 2 (as picker_interfaces/Fruit).
"""

from __future__ import annotations

import colorsys
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from picker_world.errors import WorldConfigError
from picker_world.robot_config import RobotConfig

UNRIPE, TURNING, RIPE = 0, 1, 2
STAGE_NAMES = {UNRIPE: "UNRIPE", TURNING: "TURNING", RIPE: "RIPE"}
MAX_PLACEMENT_TRIES = 200  # per fruit, rejection sampling against overlaps


@dataclass(frozen=True)
class FruitSpec:
    """A fruit as generated. `axes_m` = full axes (x, y, z) of the spheroid; `diameter_m` their mean."""

    id: str
    position: tuple[float, float, float]
    axes_m: tuple[float, float, float]
    stage: int
    ripeness: float
    hsv: tuple[float, float, float]
    stem_top: tuple[float, float, float] | None = None  # where the visual pedicel/string ends (None: none)

    @property
    def diameter_m(self) -> float:
        return float(sum(self.axes_m) / 3.0)


@dataclass(frozen=True)
class PropSpec:
    """Static geometry. kind: box (size = full extents) | cylinder (size = (radius, length, 0))."""

    kind: str
    position: tuple[float, float, float]
    rpy: tuple[float, float, float]
    size: tuple[float, float, float]
    rgba: tuple[float, float, float, float]
    collision: bool = False
    group: str = ""  # props with the same non-empty group become one multibody (fewer bodies)


@dataclass(frozen=True)
class ViewPlacement:
    """A fruit placed relative to a camera at build time (depth_sweep)."""

    camera: str
    distance_m: float
    lateral_m: tuple[float, float]
    occlusion: float
    axes_m: tuple[float, float, float]
    stage: int


@dataclass(frozen=True)
class Lighting:
    direction: tuple[float, float, float]
    ambient: float
    diffuse: float
    specular: float
    brightness: float  # multiplies every scene colour's value (the renderer-independent part)


@dataclass(frozen=True)
class RobotStart:
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0
    lift: float = 0.4
    arm: tuple[float, float, float, float] = (0.0, 2.2, -2.2, 0.0)  # folded up, out of the stereo view


@dataclass(frozen=True)
class Scenario:
    name: str
    kind: str
    seed: int
    description: str
    fruits: tuple[FruitSpec, ...]
    props: tuple[PropSpec, ...]
    robot: RobotStart
    lighting: Lighting
    params: Mapping[str, Any]
    view_placements: tuple[ViewPlacement, ...] = ()
    aisle_centres_y: tuple[float, ...] = ()


# ---- parameters of each kind -------------------------------------------------------------------


@dataclass(frozen=True)
class GreenhouseParams:
    aisles: int = 1
    aisle_length: float = 6.0  # m of planted row along x (from x = 0)
    inter_ridge: float = 0.80  # m between plant-row centre lines (Shi Fig. 5)
    plant_thickness: float = 0.15  # m of canopy across the row
    plant_spacing: float = 0.40  # m between plants along a row
    plant_height: float = 1.90  # m
    fruit_density: float = 4.0  # fruit per metre of row
    fruit_height: tuple[float, float] = (0.30, 1.60)
    fruit_diameter: tuple[float, float] = (0.06, 0.08)
    stage_probabilities: tuple[float, float, float] = (0.35, 0.20, 0.45)  # unripe, turning, ripe
    leaves_per_plant: int = 8
    occluding_leaf_fraction: float = 0.25  # fraction of fruit with a leaf partly in front of them


@dataclass(frozen=True)
class CitrusParams:
    trees: int = 3
    tree_spacing: float = 1.4
    row_y: float = -0.75  # canopy row centre line (m, map y); negative = robot's right
    canopy_radii: tuple[float, float, float] = (0.65, 0.35, 0.75)
    canopy_centre_z: float = 1.15
    fruit_per_tree: int = 14
    ripe_fraction: float = 0.7
    fruit_axes: tuple[float, float] = (0.07499, 0.07731)  # Mehta: d_ox, d_oy (m)
    leaves_per_tree: int = 60


@dataclass(frozen=True)
class HangerParams:
    arrangement: int = 0  # 0..3 Shi's four fixed arrangements, 4 = varied (seeded)
    side: str = "right"
    distance: float = 0.40  # m from the arm base across the aisle (pick box 0.30..0.50)
    diameter: float = 0.07


@dataclass(frozen=True)
class BoxParams:
    vertex: int = -1  # -1: fruit at all 8 vertices, 0..7: only that vertex
    side: str = "right"
    diameter: float = 0.07
    box_x: tuple[float, float] = (-0.20, 0.20)  # Shi eq. 7, m in the arm base frame
    box_y: tuple[float, float] = (0.30, 0.50)
    box_z: tuple[float, float] = (0.15, 0.45)


@dataclass(frozen=True)
class DepthSweepParams:
    camera: str = "stereo_left"
    distance: float = 0.5  # m along the optical axis
    lateral: tuple[float, float] = (0.0, 0.0)  # m along optical x, y at that distance
    occlusion: float = 0.0  # fraction of the fruit's disk hidden by a leaf (0..0.9)
    diameter: float = 0.07
    stage: int = RIPE
    citrus: bool = False  # orange (75 x 77 mm axes) instead of a tomato


KINDS: dict[str, type] = {
    "greenhouse_tomato": GreenhouseParams,
    "citrus_tree": CitrusParams,
    "lab_hanger": HangerParams,
    "lab_box": BoxParams,
    "depth_sweep": DepthSweepParams,
}
_TOP_KEYS = {"kind", "description", "params", "robot", "lighting"}


# ---- loading -------------------------------------------------------------------------------------


def _coerce(key: str, value: Any, default: Any) -> Any:
    try:
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise TypeError("expected true/false")
            return value
        if isinstance(default, int):
            if isinstance(value, bool) or float(value) != int(value):
                raise TypeError("expected an integer")
            return int(value)
        if isinstance(default, float):
            if isinstance(value, bool):
                raise TypeError("expected a number")
            v = float(value)
            if not math.isfinite(v):
                raise TypeError("must be finite")
            return v
        if isinstance(default, str):
            if not isinstance(value, str):
                raise TypeError("expected a string")
            return value
        if isinstance(default, tuple):
            seq = tuple(float(v) for v in value)
            if len(seq) != len(default):
                raise TypeError(f"expected {len(default)} numbers")
            if not all(math.isfinite(v) for v in seq):
                raise TypeError("must be finite")
            return seq
    except (TypeError, ValueError) as e:
        raise WorldConfigError(key, f"bad value {value!r}: {e}") from e
    raise WorldConfigError(key, f"unsupported type {type(default).__name__}")


def _dataclass_from(cls: type, data: Any, prefix: str) -> Any:
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise WorldConfigError(prefix, f"expected a mapping, got {type(data).__name__}")
    defaults = cls()
    known = {f.name for f in fields(cls)}
    kwargs = {}
    for k, v in data.items():
        if k not in known:
            raise WorldConfigError(f"{prefix}.{k}", f"unknown key (known: {sorted(known)})")
        kwargs[k] = _coerce(f"{prefix}.{k}", v, getattr(defaults, k))
    return replace(defaults, **kwargs)


def available_scenarios(config_dir: str | Path) -> list[str]:
    return sorted(p.stem for p in (Path(config_dir) / "scenarios").glob("*.yaml"))


def _deep_merge(base: dict[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


def load_scenario(
    name: str,
    seed: int,
    config_dir: str | Path,
    robot: RobotConfig,
    overrides: Mapping[str, Any] | None = None,
) -> Scenario:
    """Read config/scenarios/<name>.yaml, apply `overrides` (same layout, e.g. {"params": {"aisles": 2}})."""
    path = Path(config_dir) / "scenarios" / f"{name}.yaml"
    if not path.is_file():
        raise WorldConfigError(
            name, f"unknown scenario (no {path}; known: {available_scenarios(config_dir)})"
        )
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise WorldConfigError(name, f"invalid YAML in {path}: {e}") from e
    if not isinstance(data, dict):
        raise WorldConfigError(name, f"{path} must hold a mapping")
    if overrides:
        data = _deep_merge(data, overrides)
    return build_scenario(name, data, seed, robot)


def build_scenario(name: str, data: Mapping[str, Any], seed: int, robot: RobotConfig) -> Scenario:
    for k in data:
        if k not in _TOP_KEYS:
            raise WorldConfigError(f"{name}.{k}", f"unknown key (known: {sorted(_TOP_KEYS)})")
    kind = data.get("kind")
    if kind not in KINDS:
        raise WorldConfigError(f"{name}.kind", f"unknown scenario kind {kind!r} (known: {sorted(KINDS)})")
    params = _dataclass_from(KINDS[kind], data.get("params"), f"{name}.params")
    rdata = dict(data.get("robot") or {})
    if "arm" in rdata:
        rdata["arm"] = tuple(rdata["arm"]) if isinstance(rdata["arm"], list) else rdata["arm"]
    start = _dataclass_from(RobotStart, rdata, f"{name}.robot")
    lo, hi = robot.lift.range
    if not lo <= start.lift <= hi:
        raise WorldConfigError(f"{name}.robot.lift", f"{start.lift} outside the lift range [{lo}, {hi}]")
    ldata = data.get("lighting") or {}
    if not isinstance(ldata, Mapping) or any(k != "randomize" for k in ldata):
        bad = next((k for k in ldata if k != "randomize"), "") if isinstance(ldata, Mapping) else ""
        raise WorldConfigError(f"{name}.lighting.{bad}".rstrip("."), "only 'randomize' is known")
    randomize = bool(ldata.get("randomize", True))
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise WorldConfigError("seed", f"seed must be a non-negative integer, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    lighting = _lighting(rng, randomize)
    gen = _GENERATORS[kind]
    fruits, props, placements, aisles = gen(name, params, rng, robot, start)
    return Scenario(
        name=name,
        kind=kind,
        seed=int(seed),
        description=str(data.get("description", "")),
        fruits=tuple(fruits),
        props=tuple(props),
        robot=start,
        lighting=lighting,
        params={f.name: getattr(params, f.name) for f in fields(params)},
        view_placements=tuple(placements),
        aisle_centres_y=tuple(aisles),
    )


# ---- helpers -------------------------------------------------------------------------------------


def _lighting(rng: np.random.Generator, randomize: bool) -> Lighting:
    if not randomize:
        return Lighting((0.4, -0.3, 1.0), 0.6, 0.45, 0.05, 1.0)
    az = rng.uniform(-math.pi, math.pi)
    el = rng.uniform(math.radians(35), math.radians(85))
    d = (math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el))
    return Lighting(
        d,
        float(rng.uniform(0.5, 0.7)),
        float(rng.uniform(0.3, 0.5)),
        float(rng.uniform(0.0, 0.1)),
        float(rng.uniform(0.85, 1.1)),
    )


def hsv_to_rgba(
    hsv: tuple[float, float, float], brightness: float = 1.0
) -> tuple[float, float, float, float]:
    h, s, v = hsv
    r, g, b = colorsys.hsv_to_rgb(
        (h % 360.0) / 360.0, min(max(s, 0.0), 1.0), min(max(v * brightness, 0.0), 1.0)
    )
    return (r, g, b, 1.0)


def tomato_colour(rng: np.random.Generator, stage: int) -> tuple[float, tuple[float, float, float]]:
    """(ripeness 0..1, hsv). Ripe hue 343-359 deg = OpenCV 171.5-179.5 (inside Shi's 160-180 band)."""
    if stage == RIPE:
        return float(rng.uniform(0.8, 1.0)), (
            float(rng.uniform(343, 359)),
            float(rng.uniform(0.75, 0.95)),
            float(rng.uniform(0.65, 0.9)),
        )
    if stage == TURNING:
        return float(rng.uniform(0.35, 0.7)), (
            float(rng.uniform(14, 40)),
            float(rng.uniform(0.7, 0.9)),
            float(rng.uniform(0.7, 0.9)),
        )
    return float(rng.uniform(0.0, 0.3)), (
        float(rng.uniform(80, 110)),
        float(rng.uniform(0.55, 0.8)),
        float(rng.uniform(0.45, 0.7)),
    )


def orange_colour(rng: np.random.Generator, ripe: bool) -> tuple[int, float, tuple[float, float, float]]:
    if ripe:
        return (
            RIPE,
            float(rng.uniform(0.8, 1.0)),
            (float(rng.uniform(22, 34)), float(rng.uniform(0.85, 1.0)), float(rng.uniform(0.8, 0.95))),
        )
    return (
        UNRIPE,
        float(rng.uniform(0.0, 0.3)),
        (float(rng.uniform(75, 100)), float(rng.uniform(0.6, 0.85)), float(rng.uniform(0.45, 0.7))),
    )


def leaf_rgba(rng: np.random.Generator, brightness: float) -> tuple[float, float, float, float]:
    return hsv_to_rgba(
        (float(rng.uniform(95, 130)), float(rng.uniform(0.55, 0.8)), float(rng.uniform(0.25, 0.5))),
        brightness,
    )


GROUND_MARGIN_M = 2.5  # floor beyond the scene's content on every side


def _ground(x_range: tuple[float, float], y_range: tuple[float, float]) -> PropSpec:
    """Floor covering the content plus a margin. Kept small on purpose: with the EGL renderer every
    camera image costs CPU in proportion to the floor's area (measured: a 60 m floor added ~60 ms CPU
    per image, a 6 m one nothing)."""
    x0, x1 = x_range[0] - GROUND_MARGIN_M, x_range[1] + GROUND_MARGIN_M
    y0, y1 = y_range[0] - GROUND_MARGIN_M, y_range[1] + GROUND_MARGIN_M
    return PropSpec(
        "box",
        ((x0 + x1) / 2, (y0 + y1) / 2, -0.05),
        (0, 0, 0),
        (x1 - x0, y1 - y0, 0.1),
        (0.42, 0.38, 0.33, 1.0),
        True,
    )


def _around_robot(start: RobotStart) -> PropSpec:
    return _ground((start.x - 0.5, start.x + 0.5), (start.y - 0.5, start.y + 0.5))


def arm_base_height(robot: RobotConfig, lift: float) -> float:
    """Arm base height above the ground (m) at a lift position."""
    return robot.lift.origin_xyz[2] + lift + robot.arm.base_offset_xyz[2]


def _side_sign(name: str, side: str) -> float:
    if side not in ("right", "left"):
        raise WorldConfigError(f"{name}.params.side", f"must be 'right' or 'left', got {side!r}")
    return -1.0 if side == "right" else 1.0


def _arm_base_xy(robot: RobotConfig, start: RobotStart) -> tuple[float, float]:
    ox = robot.lift.origin_xyz[0] + robot.arm.base_offset_xyz[0]
    oy = robot.lift.origin_xyz[1] + robot.arm.base_offset_xyz[1]
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    return start.x + c * ox - s * oy, start.y + s * ox + c * oy


def _to_world(
    start: RobotStart, robot: RobotConfig, p_arm: tuple[float, float, float]
) -> tuple[float, float, float]:
    """A point in the arm base frame at the start pose -> map (the arm base is aligned with base_link)."""
    ax, ay = _arm_base_xy(robot, start)
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    return (
        ax + c * p_arm[0] - s * p_arm[1],
        ay + s * p_arm[0] + c * p_arm[1],
        arm_base_height(robot, start.lift) + p_arm[2],
    )


# ---- generators: (name, params, rng, robot, start) -> (fruits, props, view placements, aisle centres)


def _greenhouse(
    name: str, p: GreenhouseParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if p.aisles < 1 or p.aisles > 8:
        raise WorldConfigError(f"{name}.params.aisles", f"must be 1..8, got {p.aisles}")
    if not 0.5 <= p.aisle_length <= 60:
        raise WorldConfigError(f"{name}.params.aisle_length", f"must be 0.5..60 m, got {p.aisle_length}")
    if not 0.0 <= p.fruit_density <= 40:
        raise WorldConfigError(f"{name}.params.fruit_density", f"must be 0..40 per m, got {p.fruit_density}")
    probs = np.asarray(p.stage_probabilities)
    if np.any(probs < 0) or probs.sum() <= 0:
        raise WorldConfigError(f"{name}.params.stage_probabilities", "must be >= 0 with a positive sum")
    probs = probs / probs.sum()
    bright = 1.0  # colours get the lighting brightness in the world, not here
    fruits: list[FruitSpec] = []
    # Aisle k centre at y = k * inter_ridge; rows at the aisle centres +- inter_ridge / 2.
    aisles = [k * p.inter_ridge for k in range(p.aisles)]
    rows = [-p.inter_ridge / 2 + j * p.inter_ridge for j in range(p.aisles + 1)]
    props: list[PropSpec] = [
        _ground(
            (min(0.0, start.x), max(p.aisle_length, start.x)), (min(rows[0], start.y), max(rows[-1], start.y))
        )
    ]
    half_t = p.plant_thickness / 2
    n_plants = max(1, int(round(p.aisle_length / p.plant_spacing)))
    for j, y_row in enumerate(rows):
        for i in range(n_plants):
            x = (i + 0.5) * p.plant_spacing + rng.uniform(-0.05, 0.05)
            y = y_row + rng.uniform(-0.02, 0.02)
            grp = f"plant_{j}_{i}"
            props.append(
                PropSpec(
                    "cylinder",
                    (x, y, p.plant_height / 2),
                    (0, 0, 0),
                    (0.008, p.plant_height, 0),
                    hsv_to_rgba((85, 0.5, 0.35), bright),
                    False,
                    grp,
                )
            )
            for _ in range(p.leaves_per_plant):
                z = rng.uniform(0.25, p.plant_height)
                props.append(
                    PropSpec(
                        "box",
                        (x + rng.uniform(-0.15, 0.15), y + rng.uniform(-half_t, half_t), z),
                        (rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5), rng.uniform(-math.pi, math.pi)),
                        (rng.uniform(0.12, 0.22), rng.uniform(0.06, 0.10), 0.002),
                        leaf_rgba(rng, bright),
                        False,
                        grp,
                    )
                )
        n_fruit = int(round(p.fruit_density * p.aisle_length))
        placed: list[tuple[np.ndarray, float]] = []
        for _ in range(n_fruit):
            d = float(rng.uniform(*p.fruit_diameter))
            r = d / 2
            pos = None
            for _try in range(MAX_PLACEMENT_TRIES):
                c = np.array(
                    [
                        rng.uniform(0.1, p.aisle_length - 0.1),
                        y_row + rng.uniform(-half_t + r, half_t - r),
                        rng.uniform(*p.fruit_height),
                    ]
                )
                if all(np.linalg.norm(c - q) > r + rq + 0.005 for q, rq in placed):
                    pos = c
                    break
            if pos is None:
                continue  # row full: density too high for the canopy; fewer fruit than asked
            placed.append((pos, r))
            stage = int(rng.choice(3, p=probs))
            ripeness, hsv = tomato_colour(rng, stage)
            axes = (d * rng.uniform(1.0, 1.08), d * rng.uniform(1.0, 1.08), d * rng.uniform(0.88, 0.96))
            fid = f"tomato_{len(fruits):03d}"
            stem_top = (float(pos[0]), float(pos[1]), float(pos[2] + r + 0.04))
            fruits.append(
                FruitSpec(
                    fid,
                    (float(pos[0]), float(pos[1]), float(pos[2])),
                    (float(axes[0]), float(axes[1]), float(axes[2])),
                    stage,
                    ripeness,
                    hsv,
                    stem_top,
                )
            )
            if rng.uniform() < p.occluding_leaf_fraction:
                # A leaf on the aisle side of the fruit, shifted so it hides part of it.
                toward = -1.0 if pos[1] > y_row or j == len(rows) - 1 else 1.0
                if j == 0:
                    toward = 1.0
                off = rng.uniform(-0.6, 0.6) * d
                props.append(
                    PropSpec(
                        "box",
                        (
                            float(pos[0] + off),
                            float(pos[1] + toward * (r + 0.012)),
                            float(pos[2] + rng.uniform(-r, r)),
                        ),
                        (math.pi / 2 + rng.uniform(-0.3, 0.3), 0.0, rng.uniform(-0.3, 0.3)),
                        (rng.uniform(0.08, 0.14), rng.uniform(0.05, 0.08), 0.002),
                        leaf_rgba(rng, bright),
                        False,
                        f"occluders_{j}",
                    )
                )
    return fruits, props, [], aisles


def _citrus(
    name: str, p: CitrusParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if not 1 <= p.trees <= 20:
        raise WorldConfigError(f"{name}.params.trees", f"must be 1..20, got {p.trees}")
    if not 0.0 <= p.ripe_fraction <= 1.0:
        raise WorldConfigError(f"{name}.params.ripe_fraction", f"must be 0..1, got {p.ripe_fraction}")
    rx, ry, rz = p.canopy_radii
    props: list[PropSpec] = [
        _ground(
            (min(0.0, start.x), max(p.trees * p.tree_spacing, start.x)),
            (min(p.row_y - ry, start.y), max(p.row_y + ry, start.y)),
        )
    ]
    fruits: list[FruitSpec] = []
    toward = 1.0 if p.row_y < 0 else -1.0  # the aisle (robot) side of the canopy
    for t in range(p.trees):
        cx = (t + 0.5) * p.tree_spacing
        grp = f"tree_{t}"
        props.append(
            PropSpec(
                "cylinder",
                (cx, p.row_y, (p.canopy_centre_z - rz * 0.5) / 2),
                (0, 0, 0),
                (0.04, p.canopy_centre_z - rz * 0.5, 0),
                (0.35, 0.25, 0.15, 1.0),
                False,
                grp,
            )
        )
        for _ in range(p.leaves_per_tree):
            u = rng.normal(size=3)
            u /= np.linalg.norm(u)
            s = rng.uniform(0.55, 1.0)
            props.append(
                PropSpec(
                    "box",
                    (cx + rx * s * u[0], p.row_y + ry * s * u[1], p.canopy_centre_z + rz * s * u[2]),
                    tuple(float(a) for a in rng.uniform(-math.pi, math.pi, 3)),  # type: ignore[arg-type]
                    (rng.uniform(0.10, 0.16), rng.uniform(0.05, 0.08), 0.002),
                    leaf_rgba(rng, 1.0),
                    False,
                    grp,
                )
            )
        placed: list[np.ndarray] = []
        for _ in range(p.fruit_per_tree):
            pos = None
            for _try in range(MAX_PLACEMENT_TRIES):
                # On the aisle-facing half of the canopy surface, slightly inside it.
                phi = rng.uniform(-1.1, 1.1)
                el = rng.uniform(-0.9, 0.9)
                s = rng.uniform(0.85, 1.0)
                c = np.array(
                    [
                        cx + rx * s * math.sin(phi) * math.cos(el),
                        p.row_y + toward * ry * s * math.cos(phi) * math.cos(el),
                        p.canopy_centre_z + rz * s * math.sin(el),
                    ]
                )
                if c[2] > 0.3 and all(np.linalg.norm(c - q) > 0.085 for q in placed):
                    pos = c
                    break
            if pos is None:
                continue
            placed.append(pos)
            stage, ripeness, hsv = orange_colour(rng, bool(rng.uniform() < p.ripe_fraction))
            dx, dy = p.fruit_axes
            fid = f"orange_{len(fruits):03d}"
            fruits.append(
                FruitSpec(
                    fid,
                    (float(pos[0]), float(pos[1]), float(pos[2])),
                    (dx, dx, dy),
                    stage,
                    ripeness,
                    hsv,
                    (float(pos[0]), float(pos[1]), float(pos[2] + dy / 2 + 0.02)),
                )
            )
    return fruits, props, [], [start.y]


_HANGER_LAYOUTS: tuple[tuple[tuple[tuple[float, float], ...], int], ...] = (
    # ((x, z) in the arm base frame for the 5 fruit, index of the green one); Shi Table 5 arrangements.
    (((-0.20, 0.30), (-0.10, 0.30), (0.00, 0.30), (0.10, 0.30), (0.20, 0.30)), 2),  # straight row
    (((-0.20, 0.22), (-0.10, 0.38), (0.00, 0.22), (0.10, 0.38), (0.20, 0.22)), 0),  # zig-zag
    (((-0.20, 0.18), (-0.10, 0.24), (0.00, 0.30), (0.10, 0.36), (0.20, 0.42)), 4),  # diagonal
    (((-0.20, 0.40), (-0.10, 0.28), (0.00, 0.18), (0.10, 0.28), (0.20, 0.40)), 1),  # V
)


def _hanger(
    name: str, p: HangerParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if not 0 <= p.arrangement <= 4:
        raise WorldConfigError(f"{name}.params.arrangement", f"must be 0..4, got {p.arrangement}")
    sign = _side_sign(name, p.side)
    if p.arrangement < 4:
        layout, green = _HANGER_LAYOUTS[p.arrangement]
        pts = [(x, sign * p.distance, z) for x, z in layout]
    else:  # varied: seeded positions inside the pick box, >= 9 cm apart
        pts = []
        for _ in range(5):
            for _try in range(MAX_PLACEMENT_TRIES):
                q = (
                    float(rng.uniform(-0.18, 0.18)),
                    sign * float(rng.uniform(0.34, 0.46)),
                    float(rng.uniform(0.18, 0.42)),
                )
                if all(math.dist(q, o) > 0.09 for o in pts):
                    pts.append(q)
                    break
        green = int(rng.integers(0, len(pts)))
    bar_z = 0.55
    props = [_around_robot(start)]
    bar_c = _to_world(start, robot, (0.0, sign * p.distance, bar_z))
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    props.append(
        PropSpec("box", bar_c, (0, 0, start.yaw), (0.6, 0.02, 0.02), (0.7, 0.7, 0.7, 1.0), False, "hanger")
    )
    for leg in (-0.32, 0.32):
        lx, ly = bar_c[0] + c * leg, bar_c[1] + s * leg
        props.append(
            PropSpec(
                "box",
                (lx, ly, bar_c[2] / 2),
                (0, 0, start.yaw),
                (0.02, 0.02, bar_c[2]),
                (0.7, 0.7, 0.7, 1.0),
                False,
                "hanger",
            )
        )
    fruits = []
    for k, q in enumerate(pts):
        stage = UNRIPE if k == green else RIPE
        ripeness, hsv = tomato_colour(rng, stage)
        pos = _to_world(start, robot, q)
        d = p.diameter
        top = (pos[0], pos[1], bar_c[2])
        fruits.append(FruitSpec(f"hanger_{k}", pos, (d, d, d * 0.92), stage, ripeness, hsv, top))
    return fruits, props, [], [start.y]


def _box(
    name: str, p: BoxParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if not -1 <= p.vertex <= 7:
        raise WorldConfigError(f"{name}.params.vertex", f"must be -1 (all) or 0..7, got {p.vertex}")
    sign = _side_sign(name, p.side)
    verts = [(x, sign * y, z) for z in p.box_z for y in p.box_y for x in p.box_x]  # index = 4*iz + 2*iy + ix
    chosen = range(8) if p.vertex < 0 else [p.vertex]
    fruits = []
    props = [_around_robot(start)]
    top_z = arm_base_height(robot, start.lift) + max(p.box_z) + 0.25
    for k in chosen:
        ripeness, hsv = tomato_colour(rng, RIPE)
        pos = _to_world(start, robot, verts[k])
        d = p.diameter
        fruits.append(
            FruitSpec(f"box_{k}", pos, (d, d, d * 0.92), RIPE, ripeness, hsv, (pos[0], pos[1], top_z))
        )
    return fruits, props, [], [start.y]


def _depth_sweep(
    name: str, p: DepthSweepParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if p.camera not in ("stereo_left", "stereo_right", "fixed_camera", "hand_camera"):
        raise WorldConfigError(f"{name}.params.camera", f"unknown camera {p.camera!r}")
    if not 0.0 <= p.occlusion <= 0.9:
        raise WorldConfigError(f"{name}.params.occlusion", f"must be 0..0.9, got {p.occlusion}")
    if p.stage not in (UNRIPE, TURNING, RIPE):
        raise WorldConfigError(f"{name}.params.stage", f"must be 0, 1 or 2, got {p.stage}")
    axes = (0.07499, 0.07499, 0.07731) if p.citrus else (p.diameter, p.diameter, p.diameter)
    placement = ViewPlacement(p.camera, p.distance, p.lateral, p.occlusion, axes, p.stage)
    return [], [_around_robot(start)], [placement], [start.y]


_GENERATORS: dict[str, Any] = {
    "greenhouse_tomato": _greenhouse,
    "citrus_tree": _citrus,
    "lab_hanger": _hanger,
    "lab_box": _box,
    "depth_sweep": _depth_sweep,
}

__all__ = [
    "KINDS",
    "RIPE",
    "TURNING",
    "UNRIPE",
    "STAGE_NAMES",
    "FruitSpec",
    "PropSpec",
    "ViewPlacement",
    "Lighting",
    "RobotStart",
    "Scenario",
    "load_scenario",
    "build_scenario",
    "available_scenarios",
    "hsv_to_rgba",
    "tomato_colour",
    "orange_colour",
    "arm_base_height",
    "field",
]
