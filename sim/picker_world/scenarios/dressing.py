"""The realism profile's scene and plant dials applied to a generated scene (fruit and props).

Runs after a scenario's generator with random streams of its own (realism.stream), so the plants, rows
and canopy of a seed stay where the ideal scene has them. In order:
- trusses (greenhouse): the row's fruit regrouped into trusses of truss_size fruit hanging from a rachis
  on the aisle side of the row, ripest nearest the stem (tomato trusses ripen from the base outwards);
- fruit colour and size spread within a stage; extra leaves (leaf_density);
- occluders: leaves (occluding_fraction) and stems or petioles (stem_occluders) in front of fruit, in
  prop groups "occluders_*" that the gripper sweeps aside (scenery.py);
- leaf shapes: box leaves become "leaf_tomato" (compound leaf of leaflets) or "leaf_citrus" (ovate)
  props with a colour spread (scenery builds their meshes);
- greenhouse: posts, heating-pipe rails along each aisle, a glass roof and background_rows more plant
  rows (with visual fruit) beyond the aisle's.
Held by tests/unit/test_realism_scene.py.
"""

from __future__ import annotations

import colorsys
import math
from dataclasses import replace
from typing import Any

import numpy as np
from picker_core.robot_config import RobotConfig

from picker_world.realism import Realism, stream
from picker_world.scenarios.common import leaf_rgba, tomato_colour
from picker_world.scenarios.schema import RIPE, TURNING, UNRIPE, FruitSpec, PropSpec, RobotStart

LEAF_THICKNESS_M = 0.002  # box props this thin are leaves
RACHIS_RGBA = (0.32, 0.45, 0.2, 1.0)
POST_RGBA = (0.75, 0.76, 0.78, 1.0)  # galvanised steel
PIPE_RGBA = (0.85, 0.85, 0.82, 1.0)  # painted heating pipe
GLASS_RGBA = (0.72, 0.8, 0.85, 1.0)  # the roof against the sky
POST_SPACING_M = 4.0
PIPE_RADIUS_M = 0.0255  # 51 mm heating pipe
PIPE_HALF_GAP_M = 0.275  # pipes 0.55 m apart, centred on the aisle
PIPE_HEIGHT_M = 0.10
ROOF_HEIGHT_M = 4.5


def _jitter_hsv(
    rng: np.random.Generator, hsv: tuple[float, float, float], sd: float, hue_deg: float
) -> tuple[float, float, float]:
    h, s, v = hsv
    return (
        float((h + rng.normal(0.0, sd * hue_deg)) % 360.0),
        float(np.clip(s * (1.0 + rng.normal(0.0, sd)), 0.05, 1.0)),
        float(np.clip(v * (1.0 + rng.normal(0.0, sd)), 0.05, 1.0)),
    )


def _rgba_jitter(rng: np.random.Generator, rgba: tuple[float, ...], sd: float) -> tuple[float, float, float, float]:
    h, s, v = colorsys.rgb_to_hsv(*rgba[:3])
    h2, s2, v2 = _jitter_hsv(rng, (h * 360.0, s, v), sd, 60.0)
    r, g, b = colorsys.hsv_to_rgb(h2 / 360.0, s2, v2)
    return (r, g, b, rgba[3])


def _trusses(
    p: Any, real: Realism, rng: np.random.Generator, fruits: list[FruitSpec], rows: list[float], aisles: list[float]
) -> tuple[list[FruitSpec], list[PropSpec]]:
    """Each row's fruit count regrouped into trusses (greenhouse_tomato)."""
    lo, hi = (int(round(v)) for v in real.plants.truss_size)
    probs = np.asarray(p.stage_probabilities, dtype=float)
    probs = probs / probs.sum()
    out: list[FruitSpec] = []
    props: list[PropSpec] = []
    placed: list[tuple[np.ndarray, float]] = []
    for j, y_row in enumerate(rows):
        n_row = sum(1 for f in fruits if abs(f.position[1] - y_row) < p.inter_ridge / 4)
        toward = 1.0 if j == 0 else -1.0 if j == len(rows) - 1 else (1.0 if rng.uniform() < 0.5 else -1.0)
        made = 0
        for _try in range(200):
            if made >= n_row:
                break
            n = int(rng.integers(lo, hi + 1))
            d0 = float(rng.uniform(*p.fruit_diameter))
            x0 = float(rng.uniform(0.15, p.aisle_length - 0.15 - n * d0))
            z0 = float(rng.uniform(p.fruit_height[0] + 0.05, p.fruit_height[1]))
            side = toward if len(rows) > 2 or j in (0, len(rows) - 1) else toward
            y0 = y_row + side * (p.plant_thickness / 2 - d0 / 2)
            # Ripeness falls along the truss: the base (x0 end) first.
            u = rng.choice(3, p=probs) / 2.0
            truss: list[FruitSpec] = []
            for k in range(n):
                d = d0 * float(rng.uniform(0.9, 1.05))
                r = d / 2
                c = np.array([x0 + k * d0 * 1.02, y0 + side * rng.uniform(-0.3, 0.3) * d, z0 - 0.012 * k])
                if any(np.linalg.norm(c - q) < r + rq + 0.003 for q, rq in placed):
                    continue
                score = u - 0.5 * k / max(n - 1, 1) + rng.normal(0.0, 0.12)
                stage = RIPE if score > 0.55 else TURNING if score > 0.3 else UNRIPE
                ripeness, hsv = tomato_colour(rng, stage)
                axes = (d * rng.uniform(1.0, 1.08), d * rng.uniform(1.0, 1.08), d * rng.uniform(0.88, 0.96))
                top = (float(c[0]), float(c[1]), float(z0 + d0 / 2 + 0.03))
                truss.append(FruitSpec("", (float(c[0]), float(c[1]), float(c[2])), axes, stage, ripeness, hsv, top))
                placed.append((c, r))
            if not truss:
                continue
            made += len(truss)
            out += truss
            xs = [f.position[0] for f in truss]
            zt = z0 + d0 / 2 + 0.03
            length = max(xs) - min(xs) + 0.06
            props.append(
                PropSpec(
                    "cylinder",
                    ((max(xs) + min(xs)) / 2 - 0.03, y0, zt),
                    (0.0, math.pi / 2, 0.0),
                    (0.004, length, 0.0),
                    RACHIS_RGBA,
                )
            )
    renamed = [replace(f, id=f"tomato_{k:03d}") for k, f in enumerate(out)]
    return renamed, props


def _occluders(
    real: Realism, rng: np.random.Generator, fruits: list[FruitSpec], toward_of: Any, default_fraction: float
) -> list[PropSpec]:
    """Leaves and stems in front of fruit (pushable groups occluders_*)."""
    frac = real.plants.occluding_fraction if real.plants.occluding_fraction >= 0 else default_fraction
    props: list[PropSpec] = []
    for f in fruits:
        d = f.diameter_m
        r = d / 2
        ty, grp = toward_of(f)
        x, y, z = f.position
        if rng.uniform() < frac:
            off = rng.uniform(-0.6, 0.6) * d
            props.append(
                PropSpec(
                    "box",
                    (float(x + off), float(y + ty * (r + 0.012)), float(z + rng.uniform(-r, r))),
                    (math.pi / 2 + rng.uniform(-0.3, 0.3), 0.0, rng.uniform(-0.3, 0.3)),
                    (rng.uniform(0.08, 0.14), rng.uniform(0.05, 0.08), LEAF_THICKNESS_M),
                    leaf_rgba(rng, 1.0),
                    False,
                    grp,
                )
            )
        if rng.uniform() < real.plants.stem_occluders:
            props.append(
                PropSpec(
                    "cylinder",
                    (float(x + rng.uniform(-0.5, 0.5) * r), float(y + ty * (r + 0.01)), float(z)),
                    (rng.uniform(-0.3, 0.3), 0.0, 0.0),
                    (0.004, 0.25, 0.0),
                    RACHIS_RGBA,
                    False,
                    grp + "_stems",
                )
            )
    return props


def _extra_leaves(real: Realism, rng: np.random.Generator, props: list[PropSpec]) -> list[PropSpec]:
    """More leaves near the existing ones (leaf_density - 1 per leaf, on average)."""
    extra = real.plants.leaf_density - 1.0
    if extra <= 0:
        return []
    out = []
    leaves = [pr for pr in props if _is_leaf(pr) and not pr.group.startswith("occluders")]
    for pr in leaves:
        n = int(extra) + (1 if rng.uniform() < extra - int(extra) else 0)
        for _ in range(n):
            x, y, z = pr.position
            pos = (x + rng.normal(0, 0.06), y + rng.normal(0, 0.03), z + rng.normal(0, 0.08))
            rpy = tuple(float(a + rng.normal(0, 0.4)) for a in pr.rpy)
            out.append(replace(pr, position=pos, rpy=rpy))  # type: ignore[arg-type]
    return out


def _is_leaf(pr: PropSpec) -> bool:
    return pr.kind == "box" and not pr.collision and abs(pr.size[2] - LEAF_THICKNESS_M) < 1e-9


def _greenhouse(
    p: Any, real: Realism, rng: np.random.Generator, rows: list[float], aisles: list[float]
) -> list[PropSpec]:
    """Posts, heating pipes, roof and background rows around the aisles."""
    props: list[PropSpec] = []
    length = p.aisle_length
    x_lo, x_hi = -1.5, length + 1.5
    for y in rows:
        for x in np.arange(0.0, length + 1e-6, POST_SPACING_M):
            props.append(
                PropSpec("box", (float(x), y, ROOF_HEIGHT_M / 2), (0, 0, 0), (0.06, 0.06, ROOF_HEIGHT_M), POST_RGBA)
            )
    for ya in aisles:
        for side in (-1.0, 1.0):
            props.append(
                PropSpec(
                    "cylinder",
                    ((x_lo + x_hi) / 2, ya + side * PIPE_HALF_GAP_M, PIPE_HEIGHT_M),
                    (0.0, math.pi / 2, 0.0),
                    (PIPE_RADIUS_M, x_hi - x_lo, 0.0),
                    PIPE_RGBA,
                )
            )
    y_lo = rows[0] - (real.scene.background_rows + 0.5) * p.inter_ridge
    y_hi = rows[-1] + (real.scene.background_rows + 0.5) * p.inter_ridge
    props.append(
        PropSpec(
            "box",
            ((x_lo + x_hi) / 2, (y_lo + y_hi) / 2, ROOF_HEIGHT_M),
            (0, 0, 0),
            (x_hi - x_lo, y_hi - y_lo, 0.01),
            GLASS_RGBA,
        )
    )
    for k in range(1, real.scene.background_rows + 1):
        for y_row in (rows[0] - k * p.inter_ridge, rows[-1] + k * p.inter_ridge):
            for i in range(int(round(length / p.plant_spacing))):
                x = (i + 0.5) * p.plant_spacing + rng.uniform(-0.05, 0.05)
                props.append(
                    PropSpec(
                        "cylinder",
                        (x, y_row, p.plant_height / 2),
                        (0, 0, 0),
                        (0.008, p.plant_height, 0),
                        (0.3, 0.42, 0.2, 1.0),
                    )
                )
                for _ in range(max(1, p.leaves_per_plant // 2)):
                    props.append(
                        PropSpec(
                            "box",
                            (
                                x + rng.uniform(-0.15, 0.15),
                                y_row + rng.uniform(-0.07, 0.07),
                                rng.uniform(0.25, p.plant_height),
                            ),
                            (rng.uniform(-0.6, 0.6), rng.uniform(-0.5, 0.5), rng.uniform(-math.pi, math.pi)),
                            (rng.uniform(0.12, 0.22), rng.uniform(0.06, 0.10), LEAF_THICKNESS_M),
                            leaf_rgba(rng, 1.0),
                        )
                    )
                if rng.uniform() < 0.8:  # a truss of the next row, seen through the gaps
                    z = rng.uniform(*p.fruit_height)
                    stage = int(rng.choice(3, p=np.asarray(p.stage_probabilities) / sum(p.stage_probabilities)))
                    _, hsv = tomato_colour(rng, stage)
                    r, g, b = colorsys.hsv_to_rgb(hsv[0] / 360.0, hsv[1], hsv[2])
                    for k2 in range(int(rng.integers(2, 5))):
                        d = rng.uniform(*p.fruit_diameter)
                        props.append(
                            PropSpec(
                                "sphere", (x + 0.07 * k2, y_row, z - 0.01 * k2), (0, 0, 0), (d, d, d), (r, g, b, 1.0)
                            )
                        )
    return props


def dress(
    kind: str,
    params: Any,
    real: Realism,
    seed: int,
    fruits: list[FruitSpec],
    props: list[PropSpec],
    robot: RobotConfig,
    start: RobotStart,
) -> tuple[list[FruitSpec], list[PropSpec]]:
    """The scene and plant dials applied to a generated scene (see the module docstring)."""
    sc, pl = real.scene, real.plants
    rng = stream(seed, "scene")
    fruits, props = list(fruits), list(props)
    greenhouse = kind == "greenhouse_tomato"
    rows: list[float] = []
    aisles: list[float] = []
    if greenhouse:
        aisles = [k * params.inter_ridge for k in range(params.aisles)]
        rows = [-params.inter_ridge / 2 + j * params.inter_ridge for j in range(params.aisles + 1)]
    regen = greenhouse and (pl.trusses or pl.occluding_fraction >= 0 or pl.stem_occluders > 0)
    if kind == "citrus_tree" and (pl.occluding_fraction >= 0 or pl.stem_occluders > 0):
        regen = True
    if greenhouse and pl.trusses:
        fruits, rachis = _trusses(params, real, rng, fruits, rows, aisles)
        props += rachis
    if sc.fruit_colour_sd > 0 or sc.fruit_size_sd_rel > 0 or sc.fruit_shape_sd_rel > 0:
        out = []
        for f in fruits:
            hsv = _jitter_hsv(rng, f.hsv, sc.fruit_colour_sd, 30.0) if sc.fruit_colour_sd > 0 else f.hsv
            size = max(0.5, 1.0 + rng.normal(0.0, sc.fruit_size_sd_rel)) if sc.fruit_size_sd_rel > 0 else 1.0
            axes = tuple(
                float(
                    a
                    * size
                    * (max(0.7, 1.0 + rng.normal(0.0, sc.fruit_shape_sd_rel)) if sc.fruit_shape_sd_rel > 0 else 1.0)
                )
                for a in f.axes_m
            )
            out.append(replace(f, hsv=hsv, axes_m=axes))  # type: ignore[arg-type]
        fruits = out
    if regen:
        props = [pr for pr in props if not pr.group.startswith("occluders")]
        if greenhouse:

            def toward_of(f: FruitSpec) -> tuple[float, str]:
                j = int(np.argmin([abs(f.position[1] - y) for y in rows]))
                ty = -1.0 if (f.position[1] > rows[j] or j == len(rows) - 1) and j != 0 else 1.0
                return ty, f"occluders_{j}"

            default = params.occluding_leaf_fraction
        else:
            row_y = params.row_y

            def toward_of(f: FruitSpec) -> tuple[float, str]:
                return (1.0 if row_y < 0 else -1.0), "occluders_c"

            default = 0.0
        props += _occluders(real, rng, fruits, toward_of, default)
    props += _extra_leaves(real, rng, props)
    if greenhouse and sc.greenhouse:
        props += _greenhouse(params, real, rng, rows, aisles)
    if sc.leaf_shape or sc.leaf_colour_sd > 0:
        shape = "leaf_citrus" if kind == "citrus_tree" else "leaf_tomato"
        out_props = []
        for pr in props:
            if _is_leaf(pr) and pr.group:  # the crop's leaves; the background rows' stay boxes (far, cheap)
                rgba = _rgba_jitter(rng, pr.rgba, sc.leaf_colour_sd) if sc.leaf_colour_sd > 0 else pr.rgba
                pr = replace(pr, kind=shape if sc.leaf_shape else pr.kind, rgba=rgba)
            out_props.append(pr)
        props = out_props
    return fruits, props
