"""Scenario files: find, parse, check (unknown keys are errors naming the dotted key), apply overrides,
and hand the kind's parameters to its generator with the seeded random stream."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import fields, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from picker_core.robot_config import RobotConfig

from picker_world import realism as realism_mod
from picker_world.errors import WorldConfigError
from picker_world.scenarios import citrus, dressing, greenhouse, lab
from picker_world.scenarios.schema import Lighting, RobotStart, Scenario

# kind -> its parameters dataclass (the file's `params`) and generator. A generator is
# (name, params, rng, robot, start) -> (fruits, props, view placements, aisle centre lines y).
KINDS: dict[str, type] = {
    "greenhouse_tomato": greenhouse.GreenhouseParams,
    "citrus_tree": citrus.CitrusParams,
    "lab_hanger": lab.HangerParams,
    "lab_box": lab.BoxParams,
    "depth_sweep": lab.DepthSweepParams,
}
_TOP_KEYS = {"kind", "description", "params", "robot", "lighting", "realism"}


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
        if isinstance(overrides.get("realism"), Mapping) and isinstance(data.get("realism"), str):
            data = {**data, "realism": {"profile": data["realism"]}}  # dials over the file's profile
        data = _deep_merge(data, overrides)
    return build_scenario(name, data, seed, robot, config_dir)


def build_scenario(
    name: str, data: Mapping[str, Any], seed: int, robot: RobotConfig, config_dir: str | Path | None = None
) -> Scenario:
    """A Scenario from a scenario file's mapping; `config_dir` holds realism/ (profiles other than ideal)."""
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
    lighting = lighting_for(rng, randomize)
    real = realism_mod.resolve(data.get("realism"), config_dir or ".", f"{name}.realism")
    gen = _GENERATORS[kind]
    fruits, props, placements, aisles = gen(name, params, rng, robot, start)
    if not real.is_ideal:
        fruits, props = dressing.dress(kind, params, real, int(seed), fruits, props, robot, start)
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
        realism=real,
    )


def lighting_for(rng: np.random.Generator, randomize: bool) -> Lighting:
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


_GENERATORS: dict[str, Any] = {
    "greenhouse_tomato": greenhouse.generate,
    "citrus_tree": citrus.generate,
    "lab_hanger": lab.generate_hanger,
    "lab_box": lab.generate_box,
    "depth_sweep": lab.generate_depth_sweep,
}
