"""Greenhouse tomato aisles (Shi 2020, Figs. 4-5): plant rows either side of each aisle, fruit in the
canopy, some leaves in front of fruit (prop group "occluders_<row>", pushable by the gripper)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from picker_core.robot_config import RobotConfig

from picker_world.errors import WorldConfigError
from picker_world.scenarios.common import MAX_PLACEMENT_TRIES, ground, hsv_to_rgba, leaf_rgba, tomato_colour
from picker_world.scenarios.schema import FruitSpec, PropSpec, RobotStart, ViewPlacement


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



def generate(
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
        ground(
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
