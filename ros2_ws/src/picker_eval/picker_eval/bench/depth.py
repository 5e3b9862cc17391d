"""`scripts/bench.sh depth [--seed N] [--json]`: Mehta & Burks 2014 Fig. 8 protocol in simulation.

The fixed camera of config/robot.yaml is the paper's (640x480, fx 833.57, fy 767.02 px). One orange
(74.99 x 77.31 mm, the paper's citrus means, also the estimator's prior) is placed in front of it at depths
200-2000 mm in 100 mm steps, at several lateral offsets; picker_core.mono_depth estimates its depth from the
rendered pixels (the code the fixed_depth node runs). Simulator truth only scores.
- Methods: cone (default: eq. 6 made perspective-exact), ellipse (eq. 6 on the fitted contour ellipse,
  App. A), raw_area (eq. 6-7 from the pixel area).
- Occlusion: a leaf hides 20 % and 40 % of the fruit's image disc (depth >= 450 mm); App. A predicts the
  raw-area depth biased by sqrt(gamma_A), gamma_A = full area / visible area (measured on the renders).
- Cost: median latency per 640x480 frame, and the ratio to the stereo pipeline's latency on a 640x480 pair
  of the same fruit at the same distances (stereo_latency_ms_median / latency_ms_median).
JSON keys: max_rel_error_ge_450mm, mean_rel_error_ge_450mm, max_rel_error_lt_450mm, mean_rel_error_lt_450mm,
occluded_20_rel_error, occluded_40_rel_error (mean |rel. error|, cone), *_max, ellipse_* and raw_area_* of the
same, raw_area_occluded_40_rel_error, raw_area_predicted_bias_40, latency_ms_median,
stereo_latency_ms_median, stereo_to_fixed_latency_ratio (wall clock), cpu_ms_median, stereo_cpu_ms_median,
stereo_to_fixed_cpu_ratio (process CPU time), samples.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
from picker_core.camera import PinholeCamera, StereoCamera
from picker_core.mono_depth import DepthMethod, FruitSizePrior, MonoDepthError, MonoDepthParams, estimate_blob
from picker_core.segmentation import RIPE, UNRIPE, HueBand, SegmentationParams, segment
from picker_core.stereo import RangeCorrection, StereoMatchParams, StereoRipenessRanger

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.bench.perception_scenes import disc_px, inside, make_world

CITRUS = FruitSizePrior(0.07499, 0.07731)
AXES = (0.07499, 0.07499, 0.07731)  # world x, y horizontal, z vertical (image v)
ORANGE_HSV = (28.0, 0.92, 0.88)
DEPTHS = np.round(np.arange(0.2, 2.001, 0.1), 3)
LATERAL_FRACTIONS = ((0.0, 0.0), (0.12, 0.08), (-0.18, -0.1), (0.25, -0.05))  # x/z, y/z in the optical frame
OCCLUSIONS = (0.2, 0.4)
CITRUS_SEG = SegmentationParams(
    bands=(HueBand(RIPE, 8, 22, sat_min=170, val_min=40), HueBand(UNRIPE, 33, 56, sat_min=100, val_min=60))
)
LOW_RES = (640, 480, 599.5)


def _estimate(
    rgb: np.ndarray, cam: PinholeCamera, method: DepthMethod, truth: np.ndarray
) -> tuple[float, int] | None:
    """Depth of the estimate that belongs to the placed fruit: the one whose image point is nearest the
    projection of the true centre, within half the fruit's image radius (truth picks, never estimates)."""
    u, v, r = disc_px(cam, truth, max(AXES) / 2)
    best: tuple[float, float, int] | None = None
    for b in segment(rgb, CITRUS_SEG).blobs:
        try:
            f = estimate_blob(b, cam, MonoDepthParams(method=method, prior=CITRUS, min_visibility=0.0))
        except MonoDepthError:
            continue
        d = float(np.hypot(f.uv[0] - u, f.uv[1] - v))
        if d < 0.5 * r and (best is None or d < best[0]):
            best = (d, f.depth_m, b.area_px)
    return None if best is None else (best[1], best[2])


def _sweep(
    sw: Any,
    fid: str,
    cam: PinholeCamera,
    occlusion: float,
    depths: np.ndarray,
    lateral: tuple[tuple[float, float], ...],
) -> list[dict[str, Any]]:
    rows = []
    for z in depths:
        for fx, fy in lateral:
            c = np.array([fx * z, fy * z, z])
            if not inside(cam, disc_px(cam, c, max(AXES) / 2), 1):
                continue
            sw.world.place_fruit_in_view(
                "fixed_camera",
                float(z),
                (float(c[0]), float(c[1])),
                occlusion,
                axes_m=AXES,
                stage=RIPE,
                fruit_id=fid,
            )
            truth = sw.truth_in("fixed_camera", fid)
            rgb = sw.world.render("fixed_camera").rgb
            row: dict[str, Any] = {"z": float(truth[2]), "lateral": (fx, fy), "occlusion": occlusion}
            t0, c0 = time.perf_counter(), time.process_time()
            est = _estimate(rgb, cam, DepthMethod.CONE, truth)
            row["ms"] = (time.perf_counter() - t0) * 1e3
            row["cpu_ms"] = (time.process_time() - c0) * 1e3
            for m in DepthMethod:
                e = est if m is DepthMethod.CONE else _estimate(rgb, cam, m, truth)
                row[m.value] = np.nan if e is None else (e[0] - truth[2]) / truth[2]
                row["area"] = np.nan if e is None else e[1]
            rows.append(row)
    return rows


def _abs(rows: list[dict[str, Any]], key: str, pred: Any) -> np.ndarray:
    return np.array([abs(r[key]) for r in rows if pred(r)], dtype=float)


def _stereo_latency(seed: int) -> list[tuple[float, float]]:
    """(wall ms, CPU ms) of the stereo pipeline per 640x480 pair of the same fruit at the same depths."""
    sw = make_world(seed, randomize_lighting=False, stereo_size=LOW_RES)
    try:
        st = StereoCamera(sw.world.camera("stereo_left"), sw.world.camera("stereo_right"))
        ranger = StereoRipenessRanger(st, CITRUS_SEG, StereoMatchParams(), RangeCorrection())
        fid = sw.place_in("stereo_left", np.array([0.0, 0.0, 1.0]), AXES, RIPE, "orange_st", 0, ORANGE_HSV)
        out: list[tuple[float, float]] = []
        for z in DEPTHS[DEPTHS >= 0.45]:
            sw.world.place_fruit_in_view("stereo_left", float(z), (0.0, 0.0), 0.0, axes_m=AXES, fruit_id=fid)
            left, right = sw.world.render("stereo_left").rgb, sw.world.render("stereo_right").rgb
            t0, c0 = time.perf_counter(), time.process_time()
            ranger.process(left, right)
            out.append(((time.perf_counter() - t0) * 1e3, (time.process_time() - c0) * 1e3))
        return out
    finally:
        sw.close()


def _plot(out: Path, rows: list[dict[str, Any]]) -> str:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    fig, ax = plt.subplots(figsize=(7, 4))
    full = [r for r in rows if r["occlusion"] == 0.0]
    for m, style in ((DepthMethod.CONE, "o"), (DepthMethod.ELLIPSE, "^"), (DepthMethod.RAW_AREA, "x")):
        z = np.array([r["z"] for r in full]) * 1000
        e = np.array([r[m.value] for r in full]) * 100
        ax.plot(z, e, style, mfc="none", label=f"{m.value}")
    ax.axvline(450, ls=":", c="gray")
    ax.axhspan(-2, 2, color="gray", alpha=0.1, label="Mehta: < 2 % beyond 450 mm")
    ax.set_xlabel("camera-to-fruit depth (mm)")
    ax.set_ylabel("depth error (%)")
    ax.set_title("Fixed-camera depth error vs depth (cf. Mehta & Burks Fig. 8)")
    ax.legend()
    fig.tight_layout()
    p = out / "depth_error.png"
    fig.savefig(p, dpi=120)
    plt.close(fig)
    return str(p)


def _body(args: Any) -> dict[str, Any]:
    load0 = os.getloadavg()[0]  # wall-clock latencies are only meaningful on an idle machine
    sw = make_world(args.seed, randomize_lighting=False)
    try:
        cam = sw.world.camera("fixed_camera")
        if abs(cam.fx - 833.57) > 1e-6 or abs(cam.fy - 767.02) > 1e-6:
            raise BenchError(
                f"fixed camera is fx={cam.fx} fy={cam.fy}, the protocol needs Mehta's 833.57/767.02"
            )
        fid = sw.place_in("fixed_camera", np.array([0.0, 0.0, 1.0]), AXES, RIPE, "orange", 0, ORANGE_HSV)
        rows = _sweep(sw, fid, cam, 0.0, DEPTHS, LATERAL_FRACTIONS)
        far = DEPTHS[DEPTHS >= 0.45]
        occl = {o: _sweep(sw, fid, cam, o, far, LATERAL_FRACTIONS[:2]) for o in OCCLUSIONS}
    finally:
        sw.close()
    if not rows:
        raise BenchError("no placement fitted the fixed camera's view")
    stereo_ms = _stereo_latency(args.seed)
    out: dict[str, Any] = {}
    for m in DepthMethod:
        prefix = "" if m is DepthMethod.CONE else f"{m.value}_"
        ge = _abs(rows, m.value, lambda r: r["z"] >= 0.45 - 1e-9)
        lt = _abs(rows, m.value, lambda r: r["z"] < 0.45 - 1e-9)
        out[f"{prefix}max_rel_error_ge_450mm"] = float(np.max(ge))
        out[f"{prefix}mean_rel_error_ge_450mm"] = float(np.mean(ge))
        out[f"{prefix}max_rel_error_lt_450mm"] = float(np.max(lt)) if len(lt) else None
        out[f"{prefix}mean_rel_error_lt_450mm"] = float(np.mean(lt)) if len(lt) else None
        out[f"{prefix}failed"] = int(np.sum(~np.isfinite(ge))) + int(np.sum(~np.isfinite(lt)))
        for o, orow in occl.items():
            e = _abs(orow, m.value, lambda r: True)
            out[f"{prefix}occluded_{int(o * 100)}_rel_error"] = float(np.mean(e))
            out[f"{prefix}occluded_{int(o * 100)}_rel_error_max"] = float(np.max(e))
    # App. A: gamma_A from the renders (full area at the same placement / visible area).
    full_area = {(r["z"], r["lateral"]): r["area"] for r in rows}
    gam = [
        full_area[(r["z"], r["lateral"])] / r["area"]
        for r in occl[0.4]
        if (r["z"], r["lateral"]) in full_area
    ]
    lat = float(np.median([r["ms"] for r in rows]))
    cpu = float(np.median([r["cpu_ms"] for r in rows]))
    st_lat = float(np.median([t[0] for t in stereo_ms]))
    st_cpu = float(np.median([t[1] for t in stereo_ms]))
    return {
        **out,
        "raw_area_predicted_bias_40": float(np.mean(np.sqrt(gam)) - 1.0) if gam else None,
        "latency_ms_median": lat,
        "stereo_latency_ms_median": st_lat,
        "stereo_to_fixed_latency_ratio": st_lat / lat if lat > 0 else None,
        "cpu_ms_median": cpu,
        "stereo_cpu_ms_median": st_cpu,
        "stereo_to_fixed_cpu_ratio": st_cpu / cpu if cpu > 0 else None,
        "load_average_1min": {"start": load0, "end": os.getloadavg()[0]},
        "samples": len(rows) + sum(len(v) for v in occl.values()),
        "per_sample": [{k: v for k, v in r.items() if k not in ("ms", "cpu_ms")} for r in rows],
        "plots": [_plot(args.out, rows)],
    }


def main(argv: list[str] | None = None) -> int:
    return run("depth", _body, parser("depth", __doc__ or ""), argv)


if __name__ == "__main__":
    raise SystemExit(main())
