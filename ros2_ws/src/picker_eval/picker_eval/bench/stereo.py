"""`scripts/bench.sh stereo [--seed N] [--json]`: Shi et al. 2020 §4 stereo protocols in simulation.

Rendered pixels only go into picker_core.stereo (the code the stereo_ripeness node runs); simulator truth only
scores. Scenes: the depth_sweep world with its own fruit parked and tomatoes placed in front of the pair.
- Ripeness: 120 tomatoes (83 ripe, 37 not: 19 turning + 18 unripe), 6-8 cm, centres 20-130 cm from the
  left camera, up to 4 per frame without image overlap, 3 repeats with lighting varied by seed. A tomato is
  judged ripe when a published fruit (matched and ranged) within half its image radius has stage RIPE.
- Ranging: 20-130 cm on the left optical axis in 10 cm steps, then 40 random placements (5 sizes x 8
  positions); error = 3-D distance between the estimated and the true centre, with and without the
  eq. 11 correction of config/stereo_range_correction.yaml.
- Cost on 640x480 pairs (the same placements rendered by a 640x480 pair, fx 599.5): our pipeline against
  OpenCV StereoSGBM dense disparity + the same segmentation (median disparity over each blob).
JSON keys: ripeness_accuracy, ripeness_accuracy_3class, detection_rate, confusion, range_mean_abs_cm,
range_p90_abs_cm, range_max_abs_cm, uncorrected_range_{mean,p90,max}_abs_cm, range_z_mean_abs_cm,
latency_ms_median (640x480, wall clock), latency_ms_median_1280, cpu_ms_median (process CPU time, robust to
other load on the machine), sgbm_latency_ms_median, sgbm_cpu_ms_median, sgbm_range_mean_abs_cm,
range_mean_abs_cm_640, speedup_vs_sgbm, samples, correction; extra greenhouse_* figures from the
greenhouse_tomato scene (foliage, stems, clusters; fruit published within 2 m).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray
from picker_core.camera import StereoCamera
from picker_core.resources import config_file
from picker_core.segmentation import RIPE, TURNING, UNRIPE, SegmentationParams, segment
from picker_core.stereo import (
    RangeCorrection,
    SgbmParams,
    StereoMatchParams,
    StereoRipenessRanger,
    sgbm_disparity,
    sgbm_range_blobs,
)

from picker_eval.bench.common import BenchError, parser, run
from picker_eval.bench.perception_scenes import (
    SceneWorld,
    disc_px,
    inside,
    make_world,
    overlaps,
    world_module,
)

N_RIPE, N_TURNING, N_UNRIPE = 83, 19, 18
REPEATS = 3
Z_RANGE = (0.20, 1.30)
MAX_PER_FRAME = 4
PLACE_TRIES = 200
LOW_RES = (640, 480, 599.5)
GREENHOUSE_MAX_Z = 2.0  # m: fruit farther than this are ignored by the planner's stop-point rule anyway


def _correction() -> RangeCorrection:
    name = "stereo_range_correction.yaml"
    try:
        return RangeCorrection.from_mapping(yaml.safe_load(config_file(name).read_text())["model"])
    except (OSError, KeyError, TypeError, yaml.YAMLError) as exc:
        raise BenchError(f"cannot read {name}: {exc}") from exc


def _stereo(sw: SceneWorld) -> StereoCamera:
    return StereoCamera(sw.world.camera("stereo_left"), sw.world.camera("stereo_right"))


def _random_centre(
    rng: np.random.Generator, st: StereoCamera, z: float, r: float
) -> NDArray[np.float64] | None:
    """A centre at depth z whose disc fits in both images (None if none found)."""
    for _ in range(PLACE_TRIES):
        u = rng.uniform(0, st.left.width - 1)
        v = rng.uniform(0, st.left.height - 1)
        c = st.left.backproject(np.array([[u, v]]), z)[0]
        dl = disc_px(st.left, c, r)
        dr = disc_px(st.right, c - [st.baseline_m, 0, 0], r)
        if inside(st.left, dl, 4) and inside(st.right, dr, 4):
            return c
    return None


def _render_pair(sw: SceneWorld) -> tuple[NDArray[np.uint8], NDArray[np.uint8]]:
    return sw.world.render("stereo_left").rgb, sw.world.render("stereo_right").rgb


# ---- ripeness ---------------------------------------------------------------------------------------


def _ripeness(seed: int, ranger_for: Any) -> dict[str, Any]:
    stages = [RIPE] * N_RIPE + [TURNING] * N_TURNING + [UNRIPE] * N_UNRIPE
    confusion = np.zeros((3, 4), dtype=int)  # true stage x predicted (unripe, turning, ripe, missed)
    correct_binary = 0
    total = 0
    frames = 0
    for rep in range(REPEATS):
        rng = np.random.default_rng(seed * 1000 + rep)
        sw = make_world(seed * 1000 + rep, randomize_lighting=True)
        try:
            st = _stereo(sw)
            ranger = ranger_for(st)
            order = rng.permutation(len(stages))
            k = 0
            while k < len(order):
                sw.reset()
                placed: list[tuple[str, int, NDArray[np.float64], float]] = []
                discs: list[tuple[tuple[float, float, float], tuple[float, float, float]]] = []
                while k < len(order) and len(placed) < MAX_PER_FRAME:
                    d = float(rng.uniform(0.06, 0.08))
                    z = float(rng.uniform(*Z_RANGE))
                    c = _random_centre(rng, st, z, d / 2)
                    if c is None:
                        if not placed:
                            raise BenchError(f"no placement of a {d:.3f} m fruit at {z:.2f} m fits the pair")
                        break
                    dl = disc_px(st.left, c, d / 2)
                    dr = disc_px(st.right, c - [st.baseline_m, 0, 0], d / 2)
                    if any(overlaps(dl, a, 12) or overlaps(dr, b, 12) for a, b in discs):
                        if not placed:
                            continue
                        break
                    stage = stages[order[k]]
                    fid = sw.place_in(
                        "stereo_left", c, (d, d, d), stage, f"t{rep}_{k}", seed=seed * 7919 + rep * 997 + k
                    )
                    placed.append((fid, stage, c, d))
                    discs.append((dl, dr))
                    k += 1
                left, right = _render_pair(sw)
                frames += 1
                res = ranger.process(left, right)
                for fid, stage, _c, d in placed:
                    truth = sw.truth_in("stereo_left", fid)
                    u, v, rad = disc_px(st.left, truth, d / 2)
                    near = [f for f in res.fruits if np.hypot(f.uv_left[0] - u, f.uv_left[1] - v) < 0.5 * rad]
                    pred = (
                        min(near, key=lambda f: np.hypot(f.uv_left[0] - u, f.uv_left[1] - v)).stage
                        if near
                        else 3
                    )
                    confusion[stage, pred] += 1
                    correct_binary += int((stage == RIPE) == (pred == RIPE))
                    total += 1
        finally:
            sw.close()
    detected = confusion[:, :3].sum()
    return {
        "ripeness_accuracy": correct_binary / total,
        "ripeness_accuracy_3class": float(np.trace(confusion[:, :3]) / total),
        "detection_rate": float(detected / total),
        "ripeness_trials": total,
        "ripeness_frames": frames,
        "confusion": {
            "rows_true": ["unripe", "turning", "ripe"],
            "cols_pred": ["unripe", "turning", "ripe", "missed"],
            "counts": confusion.tolist(),
        },
    }


# ---- ranging ---------------------------------------------------------------------------------------


def _placements(seed: int, st: StereoCamera) -> list[tuple[NDArray[np.float64], float]]:
    """12 on-axis distances (7 cm fruit) + 5 sizes x 8 random positions (seeded)."""
    out = [(np.array([0.0, 0.0, z]), 0.07) for z in np.round(np.arange(0.2, 1.301, 0.1), 3)]
    rng = np.random.default_rng(seed + 4242)
    for d in (0.06, 0.065, 0.07, 0.075, 0.08):
        for _ in range(8):
            c = _random_centre(rng, st, float(rng.uniform(*Z_RANGE)), d / 2)
            if c is None:
                raise BenchError("no random placement fits both stereo images")
            out.append((c, d))
    return out


def _range_run(
    sw: SceneWorld,
    ranger: StereoRipenessRanger,
    placements: list[tuple[NDArray[np.float64], float]],
    sgbm: SgbmParams | None,
) -> dict[str, list[float]]:
    st = ranger.stereo
    rows: dict[str, list[float]] = {
        k: [] for k in ("z", "err", "err_raw", "err_z", "ms", "cpu_ms", "sgbm_ms", "sgbm_cpu_ms", "sgbm_err")
    }
    for i, (c, d) in enumerate(placements):
        sw.reset()
        fid = sw.place_in("stereo_left", c, (d, d, d), RIPE, f"r{i}", seed=i)
        truth = sw.truth_in("stereo_left", fid)
        left, right = _render_pair(sw)
        t0, c0 = time.perf_counter(), time.process_time()
        res = ranger.process(left, right)
        rows["ms"].append((time.perf_counter() - t0) * 1e3)
        rows["cpu_ms"].append((time.process_time() - c0) * 1e3)
        rows["z"].append(float(truth[2]))
        if not res.fruits:
            rows["err"].append(np.nan)
            rows["err_raw"].append(np.nan)
            rows["err_z"].append(np.nan)
        else:
            f = min(res.fruits, key=lambda f: float(np.linalg.norm(f.position_left - truth)))
            rows["err"].append(float(np.linalg.norm(f.position_left - truth)))
            rows["err_raw"].append(float(np.linalg.norm(f.position_left_raw - truth)))
            rows["err_z"].append(float(abs(f.position_left[2] - truth[2])))
        if sgbm is not None:
            t0, c0 = time.perf_counter(), time.process_time()
            disp = sgbm_disparity(left, right, sgbm)
            seg = segment(left, ranger.seg)
            pts = sgbm_range_blobs(seg, disp, st, sgbm)
            rows["sgbm_ms"].append((time.perf_counter() - t0) * 1e3)
            rows["sgbm_cpu_ms"].append((time.process_time() - c0) * 1e3)
            rows["sgbm_err"].append(min((float(np.linalg.norm(p - truth)) for _, p in pts), default=np.nan))
    return rows


def _greenhouse(seed: int, ranger_for: Any) -> dict[str, Any]:
    """Extra: the greenhouse_tomato scene from 5 stops along the aisle (foliage, stems, clusters). A published
    fruit within 3 cm of a true fruit of any stage counts as found (stage checked separately)."""
    w = world_module().World("greenhouse_tomato", seed=seed)
    try:
        st = StereoCamera(w.camera("stereo_left"), w.camera("stereo_right"))
        ranger = ranger_for(st)
        found = wrong = false = 0
        errs: list[float] = []
        for x in (0.0, 1.0, 2.0, 3.0, 4.0):
            w.teleport_base(x, 0.0, 0.0)
            left, right = w.render("stereo_left"), w.render("stereo_right")
            res = ranger.process(left.rgb, right.rgb)
            o_T_w = np.linalg.inv(left.world_T_optical)
            truth = [(o_T_w[:3, :3] @ np.array(t.position) + o_T_w[:3, 3], t.stage) for t in w.fruits()]
            for f in res.fruits:
                if f.position_left[2] > GREENHOUSE_MAX_Z:
                    continue
                d = [float(np.linalg.norm(f.position_left - c)) for c, _ in truth]
                k = int(np.argmin(d))
                if d[k] < 0.03:
                    found += 1
                    errs.append(d[k])
                    wrong += int(truth[k][1] != f.stage)
                else:
                    false += 1
    finally:
        w.close()
    n = found + false
    return {
        "greenhouse_published_within_2m": n,
        "greenhouse_precision_3cm": found / n if n else None,
        "greenhouse_wrong_stage": wrong,
        "greenhouse_median_error_cm": float(np.median(errs) * 100) if errs else None,
        "greenhouse_p90_error_cm": float(np.percentile(errs, 90) * 100) if errs else None,
    }


def _stats_cm(err_m: list[float]) -> tuple[float, float, float, int]:
    e = np.asarray(err_m, dtype=float) * 100.0
    ok = e[np.isfinite(e)]
    if len(ok) == 0:
        return (np.nan, np.nan, np.nan, 0)
    return float(ok.mean()), float(np.percentile(ok, 90)), float(ok.max()), int(len(e) - len(ok))


def _plots(out: Path, hi: dict[str, list[float]], confusion: list[list[int]]) -> list[str]:
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    z = np.asarray(hi["z"]) * 100
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(z, np.asarray(hi["err_raw"]) * 100, "o", mfc="none", label="before correction")
    ax.plot(z, np.asarray(hi["err"]) * 100, "x", label="after correction (eq. 11)")
    ax.axhline(0.485, ls="--", c="gray", lw=0.8, label="Shi mean 0.485 cm")
    ax.set_xlabel("distance along the left optical axis (cm)")
    ax.set_ylabel("3-D ranging error (cm)")
    ax.set_title("Stereo ranging error vs distance (cf. Shi Figs. 21-22)")
    ax.legend()
    fig.tight_layout()
    p1 = out / "stereo_range_error.png"
    fig.savefig(p1, dpi=120)
    plt.close(fig)
    cm = np.asarray(confusion)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.imshow(cm, cmap="Blues")
    ax.set_xticks(range(4), ["unripe", "turning", "ripe", "missed"])
    ax.set_yticks(range(3), ["unripe", "turning", "ripe"])
    for (i, j), n in np.ndenumerate(cm):
        ax.text(j, i, str(n), ha="center", va="center")
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title("Ripeness confusion (3 repeats x 120 tomatoes)")
    fig.tight_layout()
    p2 = out / "stereo_confusion.png"
    fig.savefig(p2, dpi=120)
    plt.close(fig)
    return [str(p1), str(p2)]


def _body(args: Any) -> dict[str, Any]:
    load0 = os.getloadavg()[0]  # wall-clock latencies are only meaningful on an idle machine
    correction = _correction()
    seg = SegmentationParams()
    match = StereoMatchParams(min_diameter_m=0.045, max_diameter_m=0.11)  # as config/stereo_ripeness.yaml

    def ranger_for(st: StereoCamera, corr: RangeCorrection = correction) -> StereoRipenessRanger:
        return StereoRipenessRanger(st, seg, match, corr)

    ripe = _ripeness(args.seed, ranger_for)
    green = _greenhouse(args.seed, ranger_for)
    sw = make_world(args.seed, randomize_lighting=False)
    try:
        st = _stereo(sw)
        placements = _placements(args.seed, st)
        hi = _range_run(sw, ranger_for(st), placements, None)
    finally:
        sw.close()
    sw = make_world(args.seed, randomize_lighting=False, stereo_size=LOW_RES)
    try:
        st_lo = _stereo(sw)
        # Same 3-D placements, scored at 640x480; the correction was fitted at 1280x720, so none here.
        lo = _range_run(sw, ranger_for(st_lo, RangeCorrection()), placements, SgbmParams(num_disparities=192))
    finally:
        sw.close()
    mean, p90, mx, missed = _stats_cm(hi["err"])
    umean, up90, umx, _ = _stats_cm(hi["err_raw"])
    zmean, _, _, _ = _stats_cm(hi["err_z"])
    lo_mean, _, _, lo_missed = _stats_cm(lo["err"])
    sg_mean, sg_p90, sg_max, sg_missed = _stats_cm(lo["sgbm_err"])
    lat = float(np.median(lo["ms"]))
    sg_lat = float(np.median(lo["sgbm_ms"]))
    plots = _plots(args.out, hi, ripe["confusion"]["counts"])
    return {
        **ripe,
        **green,
        "range_mean_abs_cm": mean,
        "range_p90_abs_cm": p90,
        "range_max_abs_cm": mx,
        "range_missed": missed,
        "uncorrected_range_mean_abs_cm": umean,
        "uncorrected_range_p90_abs_cm": up90,
        "uncorrected_range_max_abs_cm": umx,
        "range_z_mean_abs_cm": zmean,
        "range_fraction_under_1cm": float(np.mean(np.asarray(hi["err"]) < 0.01)),
        "latency_ms_median": lat,
        "latency_ms_median_1280": float(np.median(hi["ms"])),
        "cpu_ms_median": float(np.median(lo["cpu_ms"])),
        "cpu_ms_median_1280": float(np.median(hi["cpu_ms"])),
        "sgbm_cpu_ms_median": float(np.median(lo["sgbm_cpu_ms"])),
        "speedup_vs_sgbm_cpu": float(np.median(lo["sgbm_cpu_ms"]) / max(np.median(lo["cpu_ms"]), 1e-9)),
        "load_average_1min": {"start": load0, "end": os.getloadavg()[0]},
        "range_mean_abs_cm_640": lo_mean,
        "range_missed_640": lo_missed,
        "sgbm_latency_ms_median": sg_lat,
        "sgbm_range_mean_abs_cm": sg_mean,
        "sgbm_range_p90_abs_cm": sg_p90,
        "sgbm_range_max_abs_cm": sg_max,
        "sgbm_missed": sg_missed,
        "speedup_vs_sgbm": sg_lat / lat if lat > 0 else None,
        "samples": len(placements),
        "correction": {"a": correction.a, "b": correction.b},
        "per_sample": {"z_m": hi["z"], "err_m": hi["err"], "err_raw_m": hi["err_raw"]},
        "plots": plots,
    }


def main(argv: list[str] | None = None) -> int:
    return run("stereo", _body, parser("stereo", __doc__ or ""), argv)


if __name__ == "__main__":
    raise SystemExit(main())
