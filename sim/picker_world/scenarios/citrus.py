"""Citrus canopy row (after Mehta & Burks): trees on one side of the aisle, oranges on the aisle-facing
half of each canopy."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from picker_core.robot_config import RobotConfig

from picker_world.errors import WorldConfigError
from picker_world.scenarios.common import MAX_PLACEMENT_TRIES, ground, leaf_rgba, orange_colour
from picker_world.scenarios.schema import FruitSpec, PropSpec, RobotStart, ViewPlacement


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



def generate(
    name: str, p: CitrusParams, rng: np.random.Generator, robot: RobotConfig, start: RobotStart
) -> tuple[list[FruitSpec], list[PropSpec], list[ViewPlacement], list[float]]:
    if not 1 <= p.trees <= 20:
        raise WorldConfigError(f"{name}.params.trees", f"must be 1..20, got {p.trees}")
    if not 0.0 <= p.ripe_fraction <= 1.0:
        raise WorldConfigError(f"{name}.params.ripe_fraction", f"must be 0..1, got {p.ripe_fraction}")
    rx, ry, rz = p.canopy_radii
    props: list[PropSpec] = [
        ground(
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
