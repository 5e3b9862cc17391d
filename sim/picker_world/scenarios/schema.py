"""Scenario data: what a scenario file turns into (pure data, no PyBullet).

Positions are in the map frame (m), colours HSV with hue in degrees 0..360 (OpenCV hue = deg/2), s and v
in 0..1. Fruit stages: UNRIPE = 0, TURNING = 1, RIPE = 2 (as picker_interfaces/Fruit).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from picker_world.realism import Realism

UNRIPE, TURNING, RIPE = 0, 1, 2
STAGE_NAMES = {UNRIPE: "UNRIPE", TURNING: "TURNING", RIPE: "RIPE"}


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
    realism: Realism = field(default_factory=Realism)  # the profile's dials (realism.py)
