"""Laboratory rigs placed relative to the arm base: Shi's hanger (Table 5) and pick-box vertices
(Table 4, eq. 7), and the depth sweep (one fruit in front of a camera, placed by the world)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from picker_core.robot_config import RobotConfig

from picker_world.errors import WorldConfigError
from picker_world.scenarios.common import (
    MAX_PLACEMENT_TRIES,
    arm_base_height,
    around_robot,
    side_sign,
    to_world,
    tomato_colour,
)
from picker_world.scenarios.schema import RIPE, TURNING, UNRIPE, FruitSpec, PropSpec, RobotStart, ViewPlacement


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



HANGER_LAYOUTS: tuple[tuple[tuple[tuple[float, float], ...], int], ...] = (
    # ((x, z) in the arm base frame for the 5 fruit, index of the green one); Shi Table 5 arrangements.
    (((-0.20, 0.30), (-0.10, 0.30), (0.00, 0.30), (0.10, 0.30), (0.20, 0.30)), 2),  # straight row
    (((-0.20, 0.22), (-0.10, 0.38), (0.00, 0.22), (0.10, 0.38), (0.20, 0.22)), 0),  # zig-zag
    (((-0.20, 0.18), (-0.10, 0.24), (0.00, 0.30), (0.10, 0.36), (0.20, 0.42)), 4),  # diagonal
    (((-0.20, 0.40), (-0.10, 0.28), (0.00, 0.18), (0.10, 0.28), (0.20, 0.40)), 1),  # V
)


def generate_hanger(
    name: str, p: HangerParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if not 0 <= p.arrangement <= 4:
        raise WorldConfigError(f"{name}.params.arrangement", f"must be 0..4, got {p.arrangement}")
    sign = side_sign(name, p.side)
    if p.arrangement < 4:
        layout, green = HANGER_LAYOUTS[p.arrangement]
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
    props = [around_robot(start)]
    bar_c = to_world(start, robot, (0.0, sign * p.distance, bar_z))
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
        pos = to_world(start, robot, q)
        d = p.diameter
        top = (pos[0], pos[1], bar_c[2])
        fruits.append(FruitSpec(f"hanger_{k}", pos, (d, d, d * 0.92), stage, ripeness, hsv, top))
    return fruits, props, [], [start.y]


def generate_box(
    name: str, p: BoxParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if not -1 <= p.vertex <= 7:
        raise WorldConfigError(f"{name}.params.vertex", f"must be -1 (all) or 0..7, got {p.vertex}")
    sign = side_sign(name, p.side)
    verts = [(x, sign * y, z) for z in p.box_z for y in p.box_y for x in p.box_x]  # index = 4*iz + 2*iy + ix
    chosen = range(8) if p.vertex < 0 else [p.vertex]
    fruits = []
    props = [around_robot(start)]
    top_z = arm_base_height(robot, start.lift) + max(p.box_z) + 0.25
    for k in chosen:
        ripeness, hsv = tomato_colour(rng, RIPE)
        pos = to_world(start, robot, verts[k])
        d = p.diameter
        fruits.append(
            FruitSpec(f"box_{k}", pos, (d, d, d * 0.92), RIPE, ripeness, hsv, (pos[0], pos[1], top_z))
        )
    return fruits, props, [], [start.y]


def generate_depth_sweep(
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
    return [], [around_robot(start)], [placement], [start.y]

