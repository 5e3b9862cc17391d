"""The camera rig as built: each camera's true intrinsics and mount, drawn per seed within tolerances.

robot.yaml holds the rig as designed (and as the robot's nodes believe it: camera_info and /tf_static
come from it, or from a calibration overlay). The true rig the simulator renders with differs from it by
draws of realism.CalibrationDials, each a normal truncated at `tolerance_sigmas` sd:
- per camera: fx, fy (relative sd), cx, cy (px);
- the stereo rig (both cameras together) and the fixed camera: mount translation and rotation in their
  parent frame; the right camera additionally its baseline and rotation relative to the left;
- the hand camera in tool_link (hand-eye): translation and rotation.
With every sd 0 the true rig is the nominal one exactly (the ideal profile). Held by
tests/unit/test_realism_calibration.py.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera
from picker_core.robot_config import RobotConfig
from picker_core.transforms import make_transform, rpy_to_matrix

from picker_world.realism import CalibrationDials, stream

Mount = tuple[str, NDArray[np.float64]]


def _draw(rng: np.random.Generator, sd: float, limit: float, n: int) -> NDArray[np.float64]:
    """n normal draws of sd truncated at +-limit sd (redrawn beyond)."""
    out = rng.standard_normal(n)
    for _ in range(100):
        bad = np.abs(out) > limit
        if not bad.any():
            break
        out[bad] = rng.standard_normal(int(bad.sum()))
    return sd * np.clip(out, -limit, limit)


def _delta(rng: np.random.Generator, t_sd: float, r_sd: float, limit: float) -> NDArray[np.float64]:
    t = _draw(rng, t_sd, limit, 3)
    r = _draw(rng, r_sd, limit, 3)
    return make_transform(t, rpy_to_matrix(*r))


def true_models(models: dict[str, PinholeCamera], dials: CalibrationDials, seed: int) -> dict[str, PinholeCamera]:
    """Each camera's intrinsics as built (the right camera keeps tx = -fx * its true baseline)."""
    if dials.focal_sd_rel == 0.0 and dials.principal_sd_px == 0.0 and dials.baseline_sd_m == 0.0:
        return dict(models)
    rng = stream(seed, "calibration:intrinsics")
    lim = dials.tolerance_sigmas
    baseline = models["stereo_right"].baseline_m + float(_draw(rng, dials.baseline_sd_m, lim, 1)[0])
    out = {}
    for name, m in models.items():
        f = 1.0 + _draw(rng, dials.focal_sd_rel, lim, 2)
        c = _draw(rng, dials.principal_sd_px, lim, 2)
        fx = m.fx * float(f[0])
        t = replace(m, fx=fx, fy=m.fy * float(f[1]), cx=m.cx + float(c[0]), cy=m.cy + float(c[1]))
        if name == "stereo_right":
            t = replace(t, tx=-fx * baseline)
        out[name] = t
    return out


def true_mounts(
    nominal: dict[str, Mount], models: dict[str, PinholeCamera], dials: CalibrationDials, seed: int
) -> dict[str, Mount]:
    """Each camera's mount as built, from the nominal mounts (parent frame, parent_T_optical)."""
    if all(
        v == 0.0
        for v in (
            dials.mount_translation_sd_m,
            dials.mount_rotation_sd_rad,
            dials.stereo_rotation_sd_rad,
            dials.hand_eye_translation_sd_m,
            dials.hand_eye_rotation_sd_rad,
            dials.baseline_sd_m,
        )
    ):
        return dict(nominal)
    rng = stream(seed, "calibration:mounts")
    lim = dials.tolerance_sigmas
    out = dict(nominal)
    parent, left = nominal["stereo_left"]
    _, right = nominal["stereo_right"]
    centre = 0.5 * (left[:3, 3] + right[:3, 3])
    about = make_transform(centre, np.eye(3))
    rig = about @ _delta(rng, dials.mount_translation_sd_m, dials.mount_rotation_sd_rad, lim) @ np.linalg.inv(about)
    left_t = rig @ left
    # The right camera in the left optical frame: +B along x, rotated by its own error.
    base_true = models["stereo_right"].baseline_m
    left_T_right = make_transform(
        (base_true, 0.0, 0.0), rpy_to_matrix(*_draw(rng, dials.stereo_rotation_sd_rad, lim, 3))
    )
    out["stereo_left"] = (parent, left_t)
    out["stereo_right"] = (parent, left_t @ left_T_right)
    fparent, fixed = nominal["fixed_camera"]
    out["fixed_camera"] = (fparent, fixed @ _delta(rng, dials.mount_translation_sd_m, dials.mount_rotation_sd_rad, lim))
    hparent, hand = nominal["hand_camera"]
    out["hand_camera"] = (
        hparent,
        hand @ _delta(rng, dials.hand_eye_translation_sd_m, dials.hand_eye_rotation_sd_rad, lim),
    )
    return out


def nominal_mounts(cfg: RobotConfig, cameras: tuple[str, ...]) -> dict[str, Mount]:
    from picker_world.cameras import camera_mount  # noqa: PLC0415 - cameras imports this module

    return {c: camera_mount(cfg, c) for c in cameras}
