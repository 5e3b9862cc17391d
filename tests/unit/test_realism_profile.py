"""Realism profiles: ideal is the world without profiles exactly; lab and field load with every dial in
range; single dials override a profile; bad names and values are errors naming the dotted key."""

from __future__ import annotations

import hashlib
from dataclasses import fields

import numpy as np
import pytest
from picker_world.errors import WorldConfigError
from picker_world.realism import FAMILIES, PROFILES, Realism, load_profile, resolve
from picker_world.robot_config import default_config_dir
from picker_world.world import CAMERAS, World


def _evolution(overrides: dict | None) -> str:
    """Hash of a short seeded run: pixels of every camera, joints, odometry, fruit truth, events."""
    h = hashlib.sha256()
    with World("lab_box", 0, overrides=overrides) as w:
        w.set_base_twist(0.2, 0.1)
        w.command_joint_positions([0.6, -1.0, 1.6, -1.6, 0.3])
        w.command_gripper(0.5)
        w.step(120)
        for name in CAMERAS:
            h.update(w.render(name).rgb.tobytes())
        for arr in (w.joint_positions(), w.measured_joint_positions(), w.odometry(), w.base_pose()):
            h.update(np.asarray(arr, dtype=float).tobytes())
        for f in w.fruits():
            h.update(np.asarray(f.position).tobytes())
        h.update(repr(w.events()).encode())
        for _, _, t in w.frame_tree_transforms(static=False) + w.frame_tree_transforms(static=True):
            h.update(t.tobytes())
    return h.hexdigest()


def test_ideal_profile_is_the_world_without_profiles() -> None:
    assert load_profile("ideal", default_config_dir()) == Realism()
    assert Realism().is_ideal
    assert _evolution({"realism": "ideal"}) == _evolution(None)


def test_lab_changes_the_run() -> None:
    assert _evolution({"realism": "lab"}) != _evolution(None)


@pytest.mark.parametrize("name", [p for p in PROFILES if p != "ideal"])
def test_profiles_set_every_family(name: str) -> None:
    real = load_profile(name, default_config_dir())
    assert real.profile == name and not real.is_ideal
    for fam, cls in FAMILIES.items():
        assert getattr(real, fam) != cls(), f"{name} leaves the {fam} dials ideal"
        for f in fields(cls):  # every numeric value inside its stated range
            lo, hi = f.metadata["range"]
            vals = getattr(getattr(real, fam), f.name)
            for v in vals if isinstance(vals, tuple) else (vals,):
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    assert (lo is None or v >= lo) and (hi is None or v <= hi), f"{fam}.{f.name}={v}"


def test_field_is_harder_than_lab() -> None:
    lab, fld = (load_profile(n, default_config_dir()) for n in ("lab", "field"))
    assert fld.camera.read_noise_e > lab.camera.read_noise_e
    assert fld.calibration.focal_sd_rel > lab.calibration.focal_sd_rel
    assert fld.actuators.backlash_rad > lab.actuators.backlash_rad
    assert fld.plants.leaf_density > lab.plants.leaf_density


def test_a_dial_overrides_its_profile_alone() -> None:
    cfg = default_config_dir()
    base = resolve("lab", cfg)
    one = resolve({"profile": "lab", "camera": {"read_noise_e": 9.0}}, cfg)
    assert one.camera.read_noise_e == 9.0
    assert one.camera.full_well_e == base.camera.full_well_e and one.plants == base.plants
    # A dial over the ideal profile (no profile named).
    assert resolve({"actuators": {"backlash_rad": 0.01}}, cfg).actuators.backlash_rad == 0.01


def test_scenario_realism_key_and_overrides() -> None:
    with World("lab_box", 0, overrides={"realism": {"profile": "field", "plants": {"grip_force_n": 44.0}}}) as w:
        assert w.realism.profile == "field" and w.realism.plants.grip_force_n == 44.0
        assert w.physics.grip_force_n == 44.0


@pytest.mark.parametrize(
    "spec, key",
    [
        ("nosuch", "realism"),
        ({"camera": {"read_noise": 1.0}}, "realism.camera.read_noise"),
        ({"cameras": {}}, "realism.cameras"),
        ({"camera": {"read_noise_e": -1.0}}, "realism.camera.read_noise_e"),
        ({"camera": {"shadows": 1}}, "realism.camera.shadows"),
        ({"calibration": {"procedure": "magic"}}, "realism.calibration.procedure"),
    ],
)
def test_bad_realism_names_the_key(spec: object, key: str) -> None:
    with pytest.raises(WorldConfigError, match=key.replace(".", r"\.")):
        resolve(spec, default_config_dir())
