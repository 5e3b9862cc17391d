"""Fit Shi's eq. 11 range-correction model error = a * z^b on the depth_sweep scenario (issue 4).

    python -m picker_tools.calibrate_stereo_range [--seed 12345] [--out config/stereo_range_correction.yaml]

One 7 cm ripe tomato at a time is placed in front of the stereo pair (20-130 cm in 10 cm steps, three lateral
offsets each, plus seeded random placements); picker_core.stereo ranges it from the rendered pair without
correction, and the depth error (measured z - true z, from the simulator's truth: this is the calibration
target, like Shi's tape measure) is fitted against the measured z. The seed differs from the benchmark's
placements so that the benchmark scores the correction on fresh samples.
"""

from __future__ import annotations

import argparse
import datetime as dt
import sys
from pathlib import Path

import numpy as np
import yaml
from picker_core.camera import StereoCamera
from picker_core.segmentation import RIPE, SegmentationParams
from picker_core.stereo import RangeCorrection, StereoMatchParams, StereoRipenessRanger

from picker_tools.bench.common import ROOT, BenchError
from picker_tools.bench.perception_scenes import disc_px, inside, make_world

DISTANCES = np.round(np.arange(0.2, 1.301, 0.1), 3)
LATERAL_FRACTIONS = (-0.5, 0.0, 0.5)  # of the largest lateral offset that keeps the fruit in both images
N_RANDOM = 24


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
    model = RangeCorrection.fit(zm, ze)
    resid = ze - model.error_m(zm)
    stats = {
        "samples": float(len(zm)),
        "rms_before_mm": float(np.sqrt(np.mean(ze**2)) * 1e3),
        "rms_after_mm": float(np.sqrt(np.mean(resid**2)) * 1e3),
        "mean_before_mm": float(ze.mean() * 1e3),
        "mean_after_mm": float(resid.mean() * 1e3),
    }
    return model, stats


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m picker_tools.calibrate_stereo_range", description=__doc__)
    p.add_argument("--seed", type=int, default=12345)
    p.add_argument("--out", type=Path, default=ROOT / "config" / "stereo_range_correction.yaml")
    args = p.parse_args(argv)
    try:
        model, stats = calibrate(args.seed)
    except BenchError as exc:
        print(f"calibrate_stereo_range: {exc}", file=sys.stderr)
        return 1
    header = (
        "# Shi eq. 11 range-correction model for stereo_ripeness: error_m = a * z_m ** b\n"
        "# (z = measured depth along the left optical axis, m), subtracted from z. Written by\n"
        f"# `python -m picker_tools.calibrate_stereo_range --seed {args.seed}` on "
        f"{dt.date.today().isoformat()} from the depth_sweep scenario.\n"
    )
    body = {
        "model": {"a": float(model.a), "b": float(model.b)},
        "fit": {"seed": args.seed, **{k: round(v, 4) for k, v in stats.items()}},
    }
    args.out.write_text(header + yaml.safe_dump(body, sort_keys=False))
    print(
        f"a={model.a:.6g} b={model.b:.3f} samples={int(stats['samples'])} "
        f"rms {stats['rms_before_mm']:.2f} -> {stats['rms_after_mm']:.2f} mm; wrote {args.out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
