"""The rig calibration of one run: fit the cameras to point targets, re-fit Shi's eq. 11 range correction on
the calibrated pair, and write a config overlay the nodes load instead of robot.yaml's nominal cameras.

It runs in a calibration scene: the run's seed and camera and calibration dials (so the same rig as built
and the same sensor), the depth_sweep scenario's bare floor instead of the crop (a calibration is done
in a prepared space), the robot parked with its lift and arm at fixed poses. Steps:
1. targets (calibration.targets) in front of the stereo pair, the fixed camera and the hand camera;
   each camera is fitted to what it sees: its pose in its parent link, and its intrinsics when that
   cuts the cross-validated reprojection error (choose_fit);
2. the stereo belief: the pair's rig rotation and centre, baseline, fx, fy, cx, cy of the left camera
   (robot.yaml's stereo keys; the right camera's own rotation has no key and is left to step 3); the fixed
   camera's mount and intrinsics;
3. Shi's eq. 11 range correction re-fitted (picker_eval.calibrate_stereo_range.fit_range_correction) with
   the calibrated pair on ripe tomatoes placed at known positions in the calibrated left frame;
4. the overlay (`write_overlay`): a directory holding every entry of the config directory (linked) except
   robot.yaml (the design with the calibrated camera keys) and stereo_range_correction.yaml, and
   calibration.json (the figures below).
The hand camera's fit is a check only (arm_servo takes the hand camera at the palm centre; no key holds
a hand-eye pose): its error is reported.

Perception never sees the true rig: the procedure uses pixels and the targets' fixture positions. The
`evaluation` block of calibration.json compares the nominal and the calibrated rig with the rig as built
(World.true_camera, the true mounts): that is evaluation, written for the report, never read back.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from picker_core.camera import PinholeCamera
from picker_core.transforms import BODY_R_OPTICAL, invert

from picker_eval.calibration.targets import LAYOUTS, CameraFit, choose_fit, collect

OVERLAY_OWN = ("robot.yaml", "stereo_range_correction.yaml", "calibration.json")


def calibration_realism(realism: Any) -> dict[str, Any]:
    """The calibration scene's realism spec: the run's camera and calibration dials on the ideal scene."""
    d = realism.as_dict()
    return {"profile": "ideal", "camera": d["camera"], "calibration": d["calibration"]}


def matrix_to_rpy(r: NDArray[np.float64]) -> tuple[float, float, float]:
    """Inverse of picker_core.transforms.rpy_to_matrix (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = math.asin(float(np.clip(-r[2, 0], -1.0, 1.0)))
    return (math.atan2(float(r[2, 1]), float(r[2, 2])), pitch, math.atan2(float(r[1, 0]), float(r[0, 0])))


def pose_error(a: NDArray[np.float64], b: NDArray[np.float64]) -> dict[str, float]:
    """Rotation angle (mrad) and translation (mm) between two poses of one frame."""
    d = invert(a) @ b
    angle = math.acos(float(np.clip((np.trace(d[:3, :3]) - 1.0) / 2.0, -1.0, 1.0)))
    return {"rotation_mrad": 1e3 * angle, "translation_mm": 1e3 * float(np.linalg.norm(a[:3, 3] - b[:3, 3]))}


def intrinsics_error(a: PinholeCamera, b: PinholeCamera) -> dict[str, float]:
    return {"fx_rel": a.fx / b.fx - 1.0, "fy_rel": a.fy / b.fy - 1.0, "cx_px": a.cx - b.cx, "cy_px": a.cy - b.cy}


def _believed(world: Any, name: str) -> tuple[PinholeCamera, NDArray[np.float64]]:
    """The nominal camera (camera_info's model, lens distortion included) and its nominal mount."""
    return world.camera(name), world.mount(name)[1]


def fit_rig(world: Any) -> dict[str, Any]:
    """Step 1 on a calibration world: {camera: (CameraFit, figures)}."""
    out: dict[str, Any] = {}
    left, left_T = _believed(world, "stereo_left")
    right, right_T = _believed(world, "stereo_right")
    # Half the disparity at the layer's depth moves the grid to the middle of both images.
    lay = LAYOUTS["stereo"]
    seen: dict[str, list[Any]] = {}
    for depth, nx, ny in lay.layers:
        shift = 0.5 * left.fx * right.baseline_m / depth
        one = replace(lay, layers=((depth, nx, ny),))
        got = collect(world, one, left, left_T, [("stereo_left", left, left_T), ("stereo_right", right, right_T)],
                      shift_px=shift)
        for k, (p, uv) in got.items():
            seen.setdefault(k, []).append((p, uv))
    for k, parts in seen.items():
        p = np.concatenate([a for a, _ in parts])
        uv = np.concatenate([b for _, b in parts])
        start, pose = (left, left_T) if k == "stereo_left" else (right, right_T)
        out[k] = choose_fit(p, uv, replace(start, d=()), pose)
    for name in ("fixed_camera", "hand_camera"):
        cam, mount = _believed(world, name)
        got = collect(world, LAYOUTS[name], cam, mount, [(name, cam, mount)])
        p, uv = got[name]
        out[name] = choose_fit(p, uv, replace(cam, d=()), mount)
    return out


def stereo_keys(left: CameraFit, right: CameraFit) -> dict[str, Any]:
    """robot.yaml stereo keys of the fitted pair (arm_base_link parent)."""
    r_rig = left.parent_T_optical[:3, :3] @ BODY_R_OPTICAL.T
    left_T_right = invert(left.parent_T_optical) @ right.parent_T_optical
    centre = 0.5 * (left.parent_T_optical[:3, 3] + right.parent_T_optical[:3, 3])
    m = left.model
    return {"offset_from_arm_base_xyz": [float(v) for v in centre], "baseline": float(left_T_right[0, 3]),
            "fx": float(m.fx), "fy": float(m.fy), "cx": float(m.cx), "cy": float(m.cy),
            "rpy_from_arm_base": [float(v) for v in matrix_to_rpy(r_rig)]}


def fixed_keys(fixed: CameraFit) -> dict[str, Any]:
    r = fixed.parent_T_optical[:3, :3] @ BODY_R_OPTICAL.T
    m = fixed.model
    return {"xyz_in_base_link": [float(v) for v in fixed.parent_T_optical[:3, 3]],
            "rpy_in_base_link": [float(v) for v in matrix_to_rpy(r)],
            "fx": float(m.fx), "fy": float(m.fy), "cx": float(m.cx), "cy": float(m.cy)}


def calibrated_robot(design: Mapping[str, Any], fits: Mapping[str, Any]) -> dict[str, Any]:
    """robot.yaml's mapping with the calibrated stereo and fixed camera keys."""
    out = json.loads(json.dumps(dict(design)))
    out["stereo"].update(stereo_keys(fits["stereo_left"][0], fits["stereo_right"][0]))
    out["fixed_camera"].update(fixed_keys(fits["fixed_camera"][0]))
    return out


def evaluation(world: Any, belief: Any) -> dict[str, Any]:
    """Nominal and calibrated (`belief`, a RobotConfig) rig against the rig as built (evaluation only)."""
    from picker_world.cameras import camera_models, camera_mount  # noqa: PLC0415

    believed = camera_models(belief)
    out: dict[str, Any] = {}
    for name in ("stereo_left", "stereo_right", "fixed_camera"):
        true_model = world.true_camera(name)
        true_pose = world.frames.true_mount(name)[1]
        rows = {"nominal": (world.camera(name), world.mount(name)[1]),
                "calibrated": (believed[name], camera_mount(belief, name)[1])}
        row: dict[str, Any] = {}
        for label, (cam, pose) in rows.items():
            row[label] = {**pose_error(pose, true_pose), **intrinsics_error(cam, true_model)}
            if name == "stereo_right":
                row[label]["baseline_mm"] = 1e3 * (cam.baseline_m - true_model.baseline_m)
        out[name] = row
    return out


def hand_eye_check(world: Any, fit: CameraFit) -> dict[str, Any]:
    """The hand camera's fitted pose in tool_link against the nominal and the true one (evaluation)."""
    nominal = world.mount("hand_camera")[1]
    true = world.frames.true_mount("hand_camera")[1]
    return {"fitted_vs_nominal": pose_error(fit.parent_T_optical, nominal),
            "nominal_vs_true": pose_error(nominal, true), "fitted_vs_true": pose_error(fit.parent_T_optical, true)}


def write_overlay(out: Path, config_dir: Path, robot: Mapping[str, Any], correction_text: str,
                  report: Mapping[str, Any]) -> Path:
    """The overlay directory (see the module docstring); returns it."""
    out.mkdir(parents=True, exist_ok=True)
    for entry in sorted(config_dir.iterdir()):
        if entry.name in OVERLAY_OWN:
            continue
        link = out / entry.name
        if link.is_symlink() or link.exists():
            link.unlink()
        os.symlink(entry.resolve(), link)
    header = ("# Calibrated robot geometry (picker_eval.calibration): robot.yaml of the design with the stereo\n"
              "# pair and fixed camera fitted to targets; the figures are in calibration.json.\n")
    (out / "robot.yaml").write_text(header + yaml.safe_dump(dict(robot), sort_keys=False))
    (out / "stereo_range_correction.yaml").write_text(correction_text)
    (out / "calibration.json").write_text(json.dumps(report, indent=1, default=float) + "\n")
    return out


def figures(fits: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v[1] for k, v in fits.items()}


__all__ = ["OVERLAY_OWN", "calibrated_robot", "calibration_realism", "evaluation", "figures", "fit_rig",
           "hand_eye_check", "matrix_to_rpy", "pose_error", "write_overlay"]
