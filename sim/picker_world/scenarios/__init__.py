"""Seeded scenarios: YAML files in config/scenarios/<name>.yaml -> a Scenario (pure data, no PyBullet).

File format (every key optional except `kind`; unknown keys are errors naming the dotted key):

    kind: greenhouse_tomato        # one of KINDS
    description: free text
    params: {...}                  # the kind's parameters (the *Params dataclass of its generator)
    robot: {x: 0.0, y: 0.0, yaw: 0.0, lift: 0.4, arm: [waist, shoulder, elbow, wrist]}   # start, map frame
    lighting: {randomize: true}    # per-seed light direction/intensity; false = a fixed default light

The same (file, seed, overrides) always gives the same Scenario. Positions are in the map frame (m),
colours are HSV with hue in degrees 0..360 (OpenCV hue = deg/2), s and v in 0..1.
Fruit stages: UNRIPE = 0, TURNING = 1, RIPE = 2 (as picker_interfaces/Fruit).

Modules: schema (the data), loading (files, checks, overrides, the kind registry), common (colours,
floor, arm base frame), one generator module per crop or rig: greenhouse, citrus, lab.
"""

from dataclasses import field

from picker_world.scenarios.citrus import CitrusParams
from picker_world.scenarios.common import (
    GROUND_MARGIN_M,
    MAX_PLACEMENT_TRIES,
    arm_base_height,
    hsv_to_rgba,
    leaf_rgba,
    orange_colour,
    tomato_colour,
)
from picker_world.scenarios.greenhouse import GreenhouseParams
from picker_world.scenarios.lab import BoxParams, DepthSweepParams, HangerParams
from picker_world.scenarios.loading import KINDS, available_scenarios, build_scenario, load_scenario
from picker_world.scenarios.schema import (
    RIPE,
    STAGE_NAMES,
    TURNING,
    UNRIPE,
    FruitSpec,
    Lighting,
    PropSpec,
    RobotStart,
    Scenario,
    ViewPlacement,
)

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
    "GROUND_MARGIN_M",
    "MAX_PLACEMENT_TRIES",
    "leaf_rgba",
    "GreenhouseParams",
    "CitrusParams",
    "HangerParams",
    "BoxParams",
    "DepthSweepParams",
]
