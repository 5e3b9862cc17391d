"""Helpers the scenario generators share: colours of fruit and leaves, the floor, the arm base frame."""

from __future__ import annotations

import colorsys
import math

import numpy as np
from picker_core.robot_config import RobotConfig

from picker_world.errors import WorldConfigError
from picker_world.scenarios.schema import RIPE, TURNING, UNRIPE, PropSpec, RobotStart

MAX_PLACEMENT_TRIES = 200  # per fruit, rejection sampling against overlaps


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


def ground(x_range: tuple[float, float], y_range: tuple[float, float]) -> PropSpec:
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


def around_robot(start: RobotStart) -> PropSpec:
    return ground((start.x - 0.5, start.x + 0.5), (start.y - 0.5, start.y + 0.5))


def arm_base_height(robot: RobotConfig, lift: float) -> float:
    """Arm base height above the ground (m) at a lift position."""
    return robot.lift.origin_xyz[2] + lift + robot.arm.base_offset_xyz[2]


def side_sign(name: str, side: str) -> float:
    if side not in ("right", "left"):
        raise WorldConfigError(f"{name}.params.side", f"must be 'right' or 'left', got {side!r}")
    return -1.0 if side == "right" else 1.0


def arm_base_xy(robot: RobotConfig, start: RobotStart) -> tuple[float, float]:
    ox = robot.lift.origin_xyz[0] + robot.arm.base_offset_xyz[0]
    oy = robot.lift.origin_xyz[1] + robot.arm.base_offset_xyz[1]
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    return start.x + c * ox - s * oy, start.y + s * ox + c * oy


def to_world(
    start: RobotStart, robot: RobotConfig, p_arm: tuple[float, float, float]
) -> tuple[float, float, float]:
    """A point in the arm base frame at the start pose -> map (the arm base is aligned with base_link)."""
    ax, ay = arm_base_xy(robot, start)
    c, s = math.cos(start.yaw), math.sin(start.yaw)
    return (
        ax + c * p_arm[0] - s * p_arm[1],
        ay + s * p_arm[0] + c * p_arm[1],
        arm_base_height(robot, start.lift) + p_arm[2],
    )

