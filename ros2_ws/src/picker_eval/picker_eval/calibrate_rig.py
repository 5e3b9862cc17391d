"""Calibrate a run's camera rig on targets and write the config overlay its nodes load (picker_eval.calibration).

    python -m picker_eval.calibrate_rig --scenario S --seed N [--realism P] [--overrides YAML] --out DIR
        [--if-asked]

The run's realism (profile P, the scenario file's, and the overrides' `realism` dials, as sim_bridge
resolves them) gives the rig as built (its seed's draws within the calibration dials) and the camera
effects. With --if-asked nothing happens unless the dials ask for it (`calibration.procedure: targets`).
On success DIR holds the overlay (calibration.json among its files; one summary line on stderr):
scripts/harvest.sh points $PICKER_CONFIG_DIR of the nodes at it and passes it to sim_bridge as
`calibration_dir` (camera_info, /tf_static mounts).
Exit 1 with one line on stderr when the calibration fails (too few targets seen, no config).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from picker_core.camera import StereoCamera
from picker_core.resources import ResourceError, config_dir

from picker_eval.bench.common import BenchError
from picker_eval.bench.perception_scenes import PARK, SceneWorld
from picker_eval.calibrate_stereo_range import fit_range_correction, model_text
from picker_eval.calibration import procedure

RANGE_SEED_OFFSET = 7919  # the range fit's placements differ from every benchmark's seed


class CalibrationError(RuntimeError):
    """The calibration could not run or its targets were not seen."""


def run_realism(scenario: str, seed: int, realism: str, overrides: dict[str, Any] | None, cfg_dir: Path) -> Any:
    """The resolved Realism of the run (as sim_bridge builds it)."""
    from picker_world.bridge_core import with_realism  # noqa: PLC0415 - PyBullet only when calibrating
    from picker_world.robot_config import load_robot_config  # noqa: PLC0415
    from picker_world.scenarios import load_scenario  # noqa: PLC0415

    return load_scenario(scenario, seed, cfg_dir, load_robot_config(cfg_dir), with_realism(overrides, realism)).realism


def calibrate(seed: int, realism: Any, cfg_dir: Path, out: Path) -> dict[str, Any]:
    """Run the procedure in the calibration scene of `seed` and write the overlay to `out`."""
    from picker_world.cameras import camera_models, camera_mount  # noqa: PLC0415
    from picker_world.robot_config import load_robot_config  # noqa: PLC0415
    from picker_world.world import World  # noqa: PLC0415

    world = World("depth_sweep", seed, config_dir=cfg_dir,
                  overrides={"realism": procedure.calibration_realism(realism), "lighting": {"randomize": False}})
    try:
        for f in world.fruits():
            world.move_fruit(f.id, PARK)
        empty = world.save_state()
        fits = procedure.fit_rig(world)
        for name, (fit, figs) in fits.items():
            if fit.n < 12:
                raise CalibrationError(f"{name}: only {fit.n} targets seen (need 12)")
            if not figs["rms_px"] < 2.0:
                raise CalibrationError(f"{name}: targets reproject {figs['rms_px']:.2f} px off after the fit")
        design = yaml.safe_load((cfg_dir / "robot.yaml").read_text())
        robot = procedure.calibrated_robot(design, fits)
        tmp = out / ".robot_check"
        tmp.mkdir(parents=True, exist_ok=True)
        (tmp / "robot.yaml").write_text(yaml.safe_dump(robot, sort_keys=False))
        belief = load_robot_config(tmp)
        (tmp / "robot.yaml").unlink()
        tmp.rmdir()
        d = tuple(world.camera("stereo_left").d)
        models = {k: (m if not d else _with_d(m, d)) for k, m in camera_models(belief).items()}
        st = StereoCamera(models["stereo_left"], models["stereo_right"])
        world_T_left = world.link_transform("arm_base_link") @ camera_mount(belief, "stereo_left")[1]
        sw = SceneWorld(world, empty, None)
        sw.reset()
        correction, range_fit = fit_range_correction(sw, st, seed + RANGE_SEED_OFFSET, world_T_left)
        report = {
            "seed": seed,
            "realism": realism.as_dict(),
            "targets": procedure.figures(fits),
            "range_correction": {"a": correction.a, "b": correction.b, **range_fit},
            # Evaluation only (the rig as built): how far the nominal and the calibrated rig are from it.
            "evaluation": procedure.evaluation(world, belief),
            "hand_eye_check": procedure.hand_eye_check(world, fits["hand_camera"][0]),
        }
        text = model_text(correction, range_fit, seed + RANGE_SEED_OFFSET,
                          "picker_eval.calibrate_rig on the run's rig (calibration.json)")
        procedure.write_overlay(out, cfg_dir, robot, text, report)
        return report
    finally:
        world.close()


def _with_d(m: Any, d: tuple[float, ...]) -> Any:
    from dataclasses import replace  # noqa: PLC0415

    return replace(m, d=d)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m picker_eval.calibrate_rig", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", required=True)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--realism", default="", help="profile (config/realism/NAME.yaml); '' = the scenario's")
    p.add_argument("--overrides", default="", help="the scenario overrides (YAML), realism dials included")
    p.add_argument("--out", type=Path, required=True, help="overlay directory to write")
    p.add_argument("--if-asked", action="store_true", help="do nothing unless calibration.procedure is targets")
    a = p.parse_args(argv)
    try:
        cfg_dir = config_dir()
        if (cfg_dir / "calibration.json").is_file():
            raise CalibrationError(f"{cfg_dir} is a calibration overlay itself: calibrate from the design's config")
        over = yaml.safe_load(a.overrides) if a.overrides.strip() else None
        realism = run_realism(a.scenario, a.seed, a.realism, over, cfg_dir)
        if a.if_asked and realism.calibration.procedure != "targets":
            return 0
        report = calibrate(a.seed, realism, cfg_dir, a.out)
    except (CalibrationError, BenchError, ResourceError, ValueError, yaml.YAMLError) as exc:
        print(f"calibrate_rig: {exc}", file=sys.stderr)
        return 1
    ev = report["evaluation"]
    rf = report["range_correction"]
    fmt = ", ".join(
        f"{k} {v['nominal']['rotation_mrad']:.1f}->{v['calibrated']['rotation_mrad']:.1f} mrad "
        f"{v['nominal']['translation_mm']:.1f}->{v['calibrated']['translation_mm']:.1f} mm" for k, v in ev.items())
    print(f"calibrate_rig: seed {a.seed}: {fmt}; range rms {rf['rms_before_mm']:.1f}->{rf['rms_after_mm']:.1f} mm "
          f"(kept {bool(rf['kept'])}); overlay {a.out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    raise SystemExit(main())
