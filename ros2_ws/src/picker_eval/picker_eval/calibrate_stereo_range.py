"""Fit Shi's eq. 11 range-correction model error = a * z^b on the depth_sweep scenario.

    python -m picker_eval.calibrate_stereo_range [--seed 12345] [--out FILE]
    (default FILE: stereo_range_correction.yaml in the config directory, picker_core.resources.config_dir())

One 7 cm ripe tomato at a time is placed in front of the stereo pair (20-130 cm in 10 cm steps, three lateral
offsets each, plus seeded random placements); picker_core.stereo ranges it from the rendered pair without
correction, and the depth error (measured z - true z, from the simulator's truth: this is the calibration
target, like Shi's tape measure) is fitted against the measured z. The model is written only if it also
lowers the two-fold cross-validated RMS by 5 % or more; otherwise the file holds the identity (a = 0) and
the rejected candidate. The seed differs from the benchmark's, which scores the result on fresh samples.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml
from picker_core.camera import StereoCamera
from picker_core.resources import ResourceError, config_dir
from picker_core.segmentation import RIPE, SegmentationParams
from picker_core.stereo import RangeCorrection, StereoMatchParams, StereoRipenessRanger

from picker_eval.bench.common import BenchError
from picker_eval.bench.perception_scenes import disc_px, inside, make_world

DISTANCES = np.round(np.arange(0.2, 1.301, 0.1), 3)
LATERAL_FRACTIONS = (-0.5, 0.0, 0.5)  # of the largest lateral offset that keeps the fruit in both images
N_RANDOM = 24
CV_KEEP_RATIO = 0.95  # the fitted model is kept only if it cuts the cross-validated RMS by >= 5 %


def calibrate(seed: int) -> tuple[RangeCorrection, dict[str, float]]:
    sw = make_world(seed, randomize_lighting=False)
    try:
        st = StereoCamera(sw.world.camera("stereo_left"), sw.world.camera("stereo_right"))
        ranger = StereoRipenessRanger(st, SegmentationParams(), StereoMatchParams(), RangeCorrection())
        rng = np.random.default_rng(seed)
        centres = []
        for z in DISTANCES:
            for frac in LATERAL_FRACTIONS:
                centres.append(np.array([frac * 0.25 * z, 0.0, z]))
        for _ in range(N_RANDOM):
            z = float(rng.uniform(0.2, 1.3))
            centres.append(np.array([rng.uniform(-0.2, 0.2) * z, rng.uniform(-0.15, 0.15) * z, z]))
        z_meas, z_err = [], []
        for i, c in enumerate(centres):
            ok = inside(st.left, disc_px(st.left, c, 0.035), 2) and inside(
                st.right, disc_px(st.right, c - [st.baseline_m, 0, 0], 0.035), 2
            )
            if not ok:
                continue
            sw.reset()
            fid = sw.place_in("stereo_left", c, (0.07, 0.07, 0.07), RIPE, f"cal{i}", seed=seed + i)
            truth = sw.truth_in("stereo_left", fid)
            res = ranger.process(sw.world.render("stereo_left").rgb, sw.world.render("stereo_right").rgb)
            if not res.fruits:
                continue
            f = min(res.fruits, key=lambda f: float(np.linalg.norm(f.position_left_raw - truth)))
            z_meas.append(float(f.position_left_raw[2]))
            z_err.append(float(f.position_left_raw[2] - truth[2]))
    finally:
        sw.close()
    if len(z_meas) < 10:
        raise BenchError(f"only {len(z_meas)} fruit ranged during calibration")
    zm, ze = np.asarray(z_meas), np.asarray(z_err)
    candidate = RangeCorrection.fit(zm, ze)
    # Two-fold cross-validation (alternate samples): keep the model only if it also helps on held-out data.
    cv_before, cv_after = [], []
    for k in (0, 1):
        train, test = np.arange(len(zm)) % 2 != k, np.arange(len(zm)) % 2 == k
        m = RangeCorrection.fit(zm[train], ze[train])
        cv_before.append(ze[test] ** 2)
        cv_after.append((ze[test] - m.error_m(zm[test])) ** 2)
    rms_cv_before = float(np.sqrt(np.mean(np.concatenate(cv_before))))
    rms_cv_after = float(np.sqrt(np.mean(np.concatenate(cv_after))))
    model = candidate if rms_cv_after < CV_KEEP_RATIO * rms_cv_before else RangeCorrection()
    resid = ze - candidate.error_m(zm)
    stats = {
        "samples": float(len(zm)),
        "rms_before_mm": float(np.sqrt(np.mean(ze**2)) * 1e3),
        "rms_after_mm": float(np.sqrt(np.mean(resid**2)) * 1e3),
        "rms_cv_before_mm": rms_cv_before * 1e3,
        "rms_cv_after_mm": rms_cv_after * 1e3,
        "mean_before_mm": float(ze.mean() * 1e3),
        "mean_after_mm": float(resid.mean() * 1e3),
        "candidate_a": float(candidate.a),
        "candidate_b": float(candidate.b),
        "kept": float(model == candidate),
    }
    return model, stats


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m picker_eval.calibrate_stereo_range", description=__doc__)
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--out", type=Path, default=None,
                   help="model file to write (default: stereo_range_correction.yaml in the config directory)")
    args = p.parse_args(argv)
    try:
        out = args.out if args.out is not None else config_dir() / "stereo_range_correction.yaml"
        model, stats = calibrate(args.seed)
    except (BenchError, ResourceError) as exc:
        print(f"calibrate_stereo_range: {exc}", file=sys.stderr)
        return 1
    header = (
        "# Shi eq. 11 range-correction model for stereo_ripeness: error_m = a * z_m ** b\n"
        "# (z = measured depth along the left optical axis, m), subtracted from z. Written by\n"
        f"# `python -m picker_eval.calibrate_stereo_range --seed {args.seed}` from the depth_sweep scenario.\n"
    )
    body = {
        "model": {"a": float(model.a), "b": float(model.b)},
        "fit": {"seed": args.seed, **{k: float(f"{v:.6g}") for k, v in stats.items()}},
    }
    out.write_text(header + yaml.safe_dump(body, sort_keys=False))
    print(
        f"a={model.a:.6g} b={model.b:.3f} (candidate a={stats['candidate_a']:.6g} "
        f"b={stats['candidate_b']:.3f}, kept={bool(stats['kept'])}) samples={int(stats['samples'])} "
        f"rms {stats['rms_before_mm']:.2f} -> {stats['rms_after_mm']:.2f} mm, cross-validated "
        f"{stats['rms_cv_before_mm']:.2f} -> {stats['rms_cv_after_mm']:.2f} mm; wrote {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
