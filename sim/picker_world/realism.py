"""Realism profiles: the dials that make the simulated robot and crop less perfect than the ideal world.

A profile is config/realism/<name>.yaml (ideal, lab, field): a mapping of dial families (camera,
calibration, actuators, scene, plants) to dial values; a dial it leaves out keeps its ideal value, the
one that changes nothing. Every default below is that ideal value, so `ideal` is today's world exactly
(tests/unit/test_realism_profile.py). A scenario selects a profile with its `realism` key, either a name
or a mapping `{profile: NAME, <family>: {<dial>: value}}` whose dials override the profile's one by one
(harvest.sh: `--realism lab --set realism.camera.read_noise_e=4`). Unknown families or dials are
errors naming the dotted key. Each dial's unit and meaning are in its field metadata; the values of each
profile and their sources are in docs/REALISM.md.

Random draws of the realism dials use their own streams (`stream(seed, name)`), never the scenario
generator's: switching a dial on changes nothing else of a seeded scene.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from picker_world.errors import WorldConfigError

PROFILES = ("ideal", "lab", "field")
DEFAULT_PROFILE = "ideal"  # a scenario without a `realism` key


def dial(default: Any, unit: str, lo: float | None = None, hi: float | None = None, doc: str = "") -> Any:
    """A dataclass field with its unit, range [lo, hi] (numbers) and meaning."""
    return field(default=default, metadata={"unit": unit, "range": (lo, hi), "doc": doc})


@dataclass(frozen=True)
class CameraDials:
    full_well_e: float = dial(0.0, "e-", 0.0, 1e6, "electrons at full scale (255); shot noise sqrt(e); 0 = none")
    read_noise_e: float = dial(0.0, "e-", 0.0, 1e3, "read noise sd (electrons, needs full_well_e > 0)")
    exposure_drift: float = dial(0.0, "1/sqrt(s)", 0.0, 1.0, "sd of the log exposure gain's random walk")
    auto_exposure_target: float = dial(
        0.0, "1", 0.0, 1.0, "mean image level (0..1) auto-exposure steers to; 0 = fixed exposure"
    )
    ae_time_constant_s: float = dial(0.5, "s", 0.01, 60.0, "auto-exposure loop time constant")
    ae_max_gain: float = dial(4.0, "1", 1.0, 64.0, "auto-exposure gain range [1/max, max]")
    white_balance_drift: float = dial(0.0, "1/sqrt(s)", 0.0, 1.0, "sd of the log R/G and B/G gains' walks")
    white_balance_max: float = dial(0.1, "1", 0.0, 1.0, "bound of |log gain| of the white balance")
    exposure_time_s: float = dial(0.0, "s", 0.0, 0.1, "exposure time: motion blur of a moving camera; 0 = none")
    distortion: tuple[float, float, float, float, float] = dial(
        (0.0, 0.0, 0.0, 0.0, 0.0), "1", -1.0, 1.0, "plumb_bob k1, k2, p1, p2, k3 of every camera's lens"
    )
    shadows: bool = dial(
        False, "bool", doc="sun shadows: EGL's shadow-mapped pass lit from the scenario's light (sky = its ambient)"
    )


@dataclass(frozen=True)
class CalibrationDials:
    focal_sd_rel: float = dial(0.0, "1", 0.0, 0.1, "sd of each camera's true fx, fy relative to robot.yaml")
    principal_sd_px: float = dial(0.0, "px", 0.0, 100.0, "sd of each camera's true cx, cy")
    baseline_sd_m: float = dial(0.0, "m", 0.0, 0.01, "sd of the stereo baseline")
    stereo_rotation_sd_rad: float = dial(0.0, "rad", 0.0, 0.05, "sd per axis of the right camera's rotation")
    mount_translation_sd_m: float = dial(0.0, "m", 0.0, 0.05, "sd per axis of the stereo rig and fixed mount")
    mount_rotation_sd_rad: float = dial(0.0, "rad", 0.0, 0.1, "sd per axis of the stereo rig and fixed mount")
    hand_eye_translation_sd_m: float = dial(0.0, "m", 0.0, 0.05, "sd per axis of the hand camera in tool_link")
    hand_eye_rotation_sd_rad: float = dial(0.0, "rad", 0.0, 0.1, "sd per axis of the hand camera in tool_link")
    tolerance_sigmas: float = dial(2.0, "1", 0.5, 5.0, "draws are truncated at this many sd (the tolerance)")
    procedure: str = dial("none", "", doc="none | targets: the harvest runs the target calibration first")


@dataclass(frozen=True)
class ActuatorDials:
    tracking_time_constant_s: float = dial(0.0, "s", 0.0, 1.0, "first-order lag of each joint's servo")
    backlash_rad: float = dial(0.0, "rad (m lift)", 0.0, 0.05, "dead band of each revolute joint's gears")
    speed_fraction: float = dial(1.0, "1", 0.1, 1.0, "speed limit the servos reach, of robot.yaml's")
    accel_time_s: float = dial(0.15, "s", 0.01, 2.0, "time from rest to the speed limit (accel limit)")
    encoder_noise_rad: float = dial(0.0, "rad (m lift)", 0.0, 0.05, "sd of joint_states position noise")
    encoder_resolution_rad: float = dial(0.0, "rad (m lift)", 0.0, 0.05, "joint_states quantisation step")
    wheel_slip_sd: float = dial(0.0, "1", 0.0, 0.2, "sd of the per-run odometry scale error (slip)")
    wheel_slip_noise: float = dial(0.0, "1/sqrt(m)", 0.0, 0.2, "sd of the odometry's random walk per metre")
    yaw_drift_sd: float = dial(0.0, "rad/m", 0.0, 0.2, "sd of the per-run odometry heading drift")


@dataclass(frozen=True)
class SceneDials:
    leaf_shape: bool = dial(False, "bool", doc="leaf meshes (tomato leaflets, citrus ovate) instead of boxes")
    leaf_colour_sd: float = dial(0.0, "1", 0.0, 0.5, "extra sd of leaf hue (/60 deg), saturation and value")
    fruit_colour_sd: float = dial(0.0, "1", 0.0, 0.5, "extra sd of fruit hue (/30 deg), saturation and value")
    fruit_size_sd_rel: float = dial(0.0, "1", 0.0, 0.5, "sd of fruit size within a stage, relative")
    fruit_shape_sd_rel: float = dial(0.0, "1", 0.0, 0.3, "sd of each fruit axis around its size, relative")
    greenhouse: bool = dial(False, "bool", doc="posts, heating-pipe rails, glass roof around the crop")
    background_rows: int = dial(0, "rows", 0, 6, "plant rows beyond the aisle's (each side)")


@dataclass(frozen=True)
class PlantDials:
    trusses: bool = dial(False, "bool", doc="tomato fruit in trusses of truss_size fruit of mixed stages")
    truss_size: tuple[float, float] = dial((3.0, 7.0), "fruit", 1.0, 12.0, "fruit per truss, min and max")
    leaf_density: float = dial(1.0, "1", 0.2, 5.0, "leaves per plant, times the scenario's")
    occluding_fraction: float = dial(-1.0, "1", -1.0, 1.0, "share of fruit behind a leaf; -1 = the scenario's")
    stem_occluders: float = dial(0.0, "1", 0.0, 1.0, "share of fruit with a stem or petiole in front")
    detach_force_n: tuple[float, float] = dial(
        (0.0, 0.0), "N", 0.0, 200.0, "mean and sd of the pull that breaks a stem; 0 = the ideal stem"
    )
    grip_force_n: float = dial(0.0, "N", 0.0, 500.0, "pull the closed fingers hold before the fruit slips; 0 = ideal")
    pedicel_length_m: float = dial(0.0, "m", 0.0, 0.1, "stem length above the fruit: the fruit swings on it")
    swing_damping: float = dial(0.05, "1", 0.0, 1.0, "angular damping of a hanging fruit (PyBullet)")


FAMILIES: dict[str, type] = {
    "camera": CameraDials,
    "calibration": CalibrationDials,
    "actuators": ActuatorDials,
    "scene": SceneDials,
    "plants": PlantDials,
}


@dataclass(frozen=True)
class Realism:
    """A profile with its dials resolved; `profile` names the file they started from."""

    profile: str = DEFAULT_PROFILE
    camera: CameraDials = field(default_factory=CameraDials)
    calibration: CalibrationDials = field(default_factory=CalibrationDials)
    actuators: ActuatorDials = field(default_factory=ActuatorDials)
    scene: SceneDials = field(default_factory=SceneDials)
    plants: PlantDials = field(default_factory=PlantDials)

    @property
    def is_ideal(self) -> bool:
        return all(getattr(self, f) == cls() for f, cls in FAMILIES.items())

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"profile": self.profile}
        for fam in FAMILIES:
            d = getattr(self, fam)
            out[fam] = {f.name: getattr(d, f.name) for f in fields(d)}
        return out


def stream(seed: int, name: str) -> np.random.Generator:
    """A random stream of its own for one realism dial (independent of the scenario generator's)."""
    return np.random.default_rng([int(seed), 23, zlib.crc32(name.encode())])


def _coerce(key: str, value: Any, default: Any, rng: tuple[float | None, float | None]) -> Any:
    lo, hi = rng
    try:
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise TypeError("expected true/false")
            return value
        if isinstance(default, str):
            if not isinstance(value, str):
                raise TypeError("expected a string")
            return value
        if isinstance(default, tuple):
            vals = tuple(float(v) for v in value)
            if len(vals) != len(default):
                raise TypeError(f"expected {len(default)} numbers")
        elif isinstance(default, int):
            if isinstance(value, bool) or float(value) != int(value):
                raise TypeError("expected an integer")
            vals = (int(value),)
        else:
            if isinstance(value, bool):
                raise TypeError("expected a number")
            vals = (float(value),)
        for v in vals:
            if not math.isfinite(v):
                raise TypeError("must be finite")
            if (lo is not None and v < lo) or (hi is not None and v > hi):
                raise TypeError(f"outside [{lo}, {hi}]")
    except (TypeError, ValueError) as e:
        raise WorldConfigError(key, f"bad value {value!r}: {e}") from e
    return vals if isinstance(default, tuple) else vals[0]


def _family(cls: type, base: Any, data: Any, prefix: str) -> Any:
    if data is None:
        return base
    if not isinstance(data, Mapping):
        raise WorldConfigError(prefix, f"expected a mapping, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    kwargs = {}
    for k, v in data.items():
        f = known.get(k)
        if f is None:
            raise WorldConfigError(f"{prefix}.{k}", f"unknown dial (known: {sorted(known)})")
        kwargs[k] = _coerce(f"{prefix}.{k}", v, getattr(base, k), f.metadata.get("range", (None, None)))
    out = replace(base, **kwargs)
    if cls is CalibrationDials and out.procedure not in ("none", "targets"):
        raise WorldConfigError(f"{prefix}.procedure", f"must be none or targets, got {out.procedure!r}")
    return out


def _apply(base: Realism, data: Mapping[str, Any], prefix: str) -> Realism:
    out = base
    for k, v in data.items():
        if k == "profile":
            continue
        cls = FAMILIES.get(k)
        if cls is None:
            raise WorldConfigError(f"{prefix}.{k}", f"unknown dial family (known: {sorted(FAMILIES)})")
        out = replace(out, **{k: _family(cls, getattr(out, k), v, f"{prefix}.{k}")})
    return out


def profile_path(config_dir: str | Path, name: str) -> Path:
    return Path(config_dir) / "realism" / f"{name}.yaml"


def load_profile(name: str, config_dir: str | Path, key: str = "realism") -> Realism:
    """config/realism/<name>.yaml resolved into dials (ideal without a file: every dial off)."""
    path = profile_path(config_dir, name)
    if not path.is_file():
        if name == DEFAULT_PROFILE:
            return Realism()
        known = sorted(p.stem for p in (Path(config_dir) / "realism").glob("*.yaml"))
        raise WorldConfigError(key, f"unknown realism profile {name!r} (no {path}; known: {known})")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise WorldConfigError(key, f"invalid YAML in {path}: {e}") from e
    if not isinstance(data, Mapping):
        raise WorldConfigError(key, f"{path} must hold a mapping")
    return _apply(Realism(profile=name), data, f"realism[{name}]")


def resolve(spec: Any, config_dir: str | Path, key: str = "realism") -> Realism:
    """A scenario's `realism` value: None (the default profile), a profile name, or a mapping
    {profile: NAME, family: {dial: value}} (dials over the profile's)."""
    if spec is None:
        return load_profile(DEFAULT_PROFILE, config_dir, key)
    if isinstance(spec, str):
        return load_profile(spec, config_dir, key)
    if not isinstance(spec, Mapping):
        raise WorldConfigError(key, f"expected a profile name or a mapping, got {type(spec).__name__}")
    name = spec.get("profile", DEFAULT_PROFILE)
    if not isinstance(name, str):
        raise WorldConfigError(f"{key}.profile", f"expected a profile name, got {name!r}")
    return _apply(load_profile(name, config_dir, f"{key}.profile"), spec, key)


__all__ = [
    "DEFAULT_PROFILE",
    "FAMILIES",
    "PROFILES",
    "ActuatorDials",
    "CalibrationDials",
    "CameraDials",
    "PlantDials",
    "Realism",
    "SceneDials",
    "load_profile",
    "resolve",
    "stream",
]
