"""Robot geometry from config/robot.yaml (the single source of geometry), as frozen dataclasses.

Units: metres, radians, seconds. Unknown or missing keys raise RobotConfigError naming the dotted key,
so a typo in robot.yaml fails loudly instead of silently using a default. The few keys with a default
are what a camera calibration adds to the design (principal points, the stereo rig's rotation): the
design leaves them out, a calibration overlay (picker_eval.calibration) writes them. Pure (no simulator, no rclpy):
the nodes that run on a real robot read their geometry through it too.
"""

from __future__ import annotations

import math
from dataclasses import MISSING, dataclass, fields
from pathlib import Path
from typing import Any

import yaml

from picker_core.resources import ResourceError, config_dir


class RobotConfigError(ValueError):
    """robot.yaml is missing, malformed or names an unknown key; `key` is the dotted path of the key."""

    def __init__(self, key: str, message: str) -> None:
        super().__init__(f"{key}: {message}")
        self.key = key

JOINT_NAMES: tuple[str, ...] = ("lift_joint", "waist_joint", "shoulder_joint", "elbow_joint", "wrist_joint")
FINGER_JOINT_NAMES: tuple[str, ...] = ("finger_left_joint", "finger_right_joint")


def default_config_dir() -> Path:
    """The config directory of picker_core.resources (the one resolver), as a RobotConfigError if missing."""
    try:
        return config_dir()
    except ResourceError as exc:
        raise RobotConfigError("config_dir", str(exc)) from exc


@dataclass(frozen=True)
class ChassisConfig:
    length: float
    width: float
    height: float
    wheel_radius: float
    max_linear_speed: float
    max_angular_speed: float
    max_linear_accel: float


@dataclass(frozen=True)
class LiftConfig:
    origin_xyz: tuple[float, float, float]
    range: tuple[float, float]
    max_speed: float


@dataclass(frozen=True)
class ArmConfig:
    base_offset_xyz: tuple[float, float, float]
    d1: float
    a2: float
    a3: float
    a4: float
    waist_range: tuple[float, float]
    shoulder_range: tuple[float, float]
    elbow_range: tuple[float, float]
    wrist_range: tuple[float, float]
    max_joint_speed: tuple[float, float, float, float, float]
    max_joint_accel: tuple[float, float, float, float, float]


@dataclass(frozen=True)
class GripperConfig:
    finger_travel: float
    finger_speed: float
    open_gap: float
    palm_offset: float
    beam_trigger_distance: float


@dataclass(frozen=True)
class StereoConfig:
    offset_from_arm_base_xyz: tuple[float, float, float]
    baseline: float
    width: int
    height: int
    fx: float
    fy: float
    cx: float = math.nan  # principal point (px); NaN = the image centre
    cy: float = math.nan
    rpy_from_arm_base: tuple[float, float, float] = (0.0, 0.0, 0.0)  # the rig's rotation about its centre


@dataclass(frozen=True)
class FixedCameraConfig:
    xyz_in_base_link: tuple[float, float, float]
    rpy_in_base_link: tuple[float, float, float]
    width: int
    height: int
    fx: float
    fy: float
    cx: float = math.nan  # principal point (px); NaN = the image centre
    cy: float = math.nan


@dataclass(frozen=True)
class HandCameraConfig:
    width: int
    height: int
    hfov_deg: float


@dataclass(frozen=True)
class RobotConfig:
    chassis: ChassisConfig
    lift: LiftConfig
    arm: ArmConfig
    gripper: GripperConfig
    stereo: StereoConfig
    fixed_camera: FixedCameraConfig
    hand_camera: HandCameraConfig

    @property
    def joint_lower(self) -> tuple[float, ...]:
        a = self.arm
        return (self.lift.range[0], a.waist_range[0], a.shoulder_range[0], a.elbow_range[0], a.wrist_range[0])

    @property
    def joint_upper(self) -> tuple[float, ...]:
        a = self.arm
        return (self.lift.range[1], a.waist_range[1], a.shoulder_range[1], a.elbow_range[1], a.wrist_range[1])


def _coerce(key: str, value: Any, annotation: str) -> Any:
    """Convert a YAML value to the field's annotated type (annotations are strings: postponed evaluation)."""
    try:
        if annotation == "float":
            if isinstance(value, bool):
                raise TypeError("bool")
            return float(value)
        if annotation == "int":
            if isinstance(value, bool) or float(value) != int(value):
                raise TypeError("not an integer")
            return int(value)
        if annotation.startswith("tuple["):
            n = annotation.count(",") + 1
            seq = [float(v) for v in value]
            if len(seq) != n:
                raise TypeError(f"expected {n} numbers, got {len(seq)}")
            return tuple(seq)
    except (TypeError, ValueError) as e:
        raise RobotConfigError(key, f"bad value {value!r} for type {annotation}: {e}") from e
    raise RobotConfigError(key, f"unsupported field type {annotation}")


def _section(cls: type, data: Any, prefix: str) -> Any:
    if not isinstance(data, dict):
        raise RobotConfigError(prefix, f"expected a mapping, got {type(data).__name__}")
    names = {f.name: f for f in fields(cls)}
    for k in data:
        if k not in names:
            raise RobotConfigError(f"{prefix}.{k}", f"unknown key (known: {sorted(names)})")
    kwargs = {}
    for name, f in names.items():
        if name not in data:
            if f.default is not MISSING:
                continue
            raise RobotConfigError(f"{prefix}.{name}", "missing key")
        kwargs[name] = _coerce(f"{prefix}.{name}", data[name], str(f.type))
    return cls(**kwargs)


def load_robot_config(config_dir: str | Path | None = None) -> RobotConfig:
    """Parse `<config_dir>/robot.yaml` (default: default_config_dir())."""
    path = Path(config_dir if config_dir is not None else default_config_dir()) / "robot.yaml"
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as e:
        raise RobotConfigError(str(path), f"cannot read robot config: {e}") from e
    except yaml.YAMLError as e:
        raise RobotConfigError(str(path), f"invalid YAML: {e}") from e
    if not isinstance(data, dict):
        raise RobotConfigError("robot", f"{path} must hold a mapping")
    sections = {f.name: f for f in fields(RobotConfig)}
    for k in data:
        if k not in sections:
            raise RobotConfigError(f"robot.{k}", f"unknown section in {path} (known: {sorted(sections)})")
    kwargs = {}
    section_types = {
        "chassis": ChassisConfig,
        "lift": LiftConfig,
        "arm": ArmConfig,
        "gripper": GripperConfig,
        "stereo": StereoConfig,
        "fixed_camera": FixedCameraConfig,
        "hand_camera": HandCameraConfig,
    }
    for name, cls in section_types.items():
        if name not in data:
            raise RobotConfigError(f"robot.{name}", f"missing section in {path}")
        kwargs[name] = _section(cls, data[name], f"robot.{name}")
    cfg = RobotConfig(**kwargs)
    lo, hi = cfg.joint_lower, cfg.joint_upper
    for name, a, b in zip(JOINT_NAMES, lo, hi):
        if not a < b:
            raise RobotConfigError(f"robot.{name}", f"joint range [{a}, {b}] is empty")
    if any(v <= 0 for v in cfg.arm.max_joint_speed):
        raise RobotConfigError("robot.arm.max_joint_speed", "speed limits must be > 0")
    if any(v <= 0 for v in cfg.arm.max_joint_accel):
        raise RobotConfigError("robot.arm.max_joint_accel", "acceleration limits must be > 0")
    return cfg
