"""`scripts/bench.sh perception [--seed N] [--seeds K] [--json]`: perception on the views the robot takes.

Renders, in-process (no ROS graph), the survey views of the seeded greenhouse_tomato and citrus_tree worlds
(perception_views: the planner's survey stops along each aisle, every survey lift height, the stereo pair
at 1280x720 and the fixed camera at 640x480), runs the stereo and fixed-camera pipelines on the pixels as
the nodes are configured (perception_pipelines), and scores them against simulator truth (evaluation
only). The frozen baseline pipeline runs on the same views, interleaved view by view, for the ratio.

Definitions (stereo; the fixed camera's `fixed_*` are the same with its own range limit):
- Published fruit: every fruit the pipeline outputs. Matched: the nearest true fruit centre within
  MATCH_RADIUS_M (the harvest report's rule); ranging error = 3-D distance to it.
  canopy_range_{mean,median,p90,max}_cm over matched fruit; canopy_precision_3cm: published fruit with a
  true centre within 3 cm / published fruit; canopy_stage_accuracy: matched fruit with their true stage.
  The same over the fruit the planner takes (at most `stereo_max_observation_range_m` ahead of the arm
  base, config/chassis_planner.yaml): canopy_in_planner_range.
- canopy_ripe_recall: ripe fruit within the planner's range whose whole outline lies inside both images
  with at least RECALL_MIN_VISIBLE of it visible in both views (truth pixels), that a published fruit is
  within 3 cm of; other visibility floors: canopy_ripe_recall_by_visibility (the fixed camera also within
  10 cm: fixed_ripe_recall_10cm, its depth comes from a size prior).
- Causes of ranging error, from the matched fruit's truth in both views, the first that applies: border
  (outline cut by an image border), on_other_fruit (its visible pixels touch another fruit's), fragments
  (seen in several pieces), partly_hidden (< CLEAR_VISIBLE of the outline visible), clear.
Times: wall clock per pair (segment both images, match, range) and per fixed frame, median / p90 / max;
process CPU alongside. speedup_vs_baseline = baseline median pair time / this median pair time.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from picker_eval.bench.common import parser, run
from picker_eval.bench.perception_pipelines import (
    BASELINE_COMMIT,
    FixedOut,
    Pipeline,
    StereoOut,
    baseline,
    baseline_dir,
    current,
)
from picker_eval.bench.perception_views import (
    SCENARIOS,
    FruitView,
    ScenarioViews,
    capture,
    planner_config,
)

MATCH_RADIUS_M = 0.10
PRECISE_M = 0.03
RECALL_MIN_VISIBLE = 0.5
RECALL_FLOORS = (0.0, 0.25, 0.5, 0.75, 0.9)
CLEAR_VISIBLE = 0.9
RIPE = 2
CAUSES = ("border", "on_other_fruit", "fragments", "partly_hidden", "clear")


def _stats(values: Sequence[float]) -> dict[str, Any]:
    v = np.asarray(list(values), dtype=float)
    if len(v) == 0:
        return {"n": 0, "mean": None, "median": None, "p90": None, "max": None}
    return {"n": int(len(v)), "mean": round(float(v.mean()), 3), "median": round(float(np.median(v)), 3),
            "p90": round(float(np.percentile(v, 90)), 3), "max": round(float(v.max()), 3)}


def _cause(views: Sequence[FruitView]) -> str:
    if not all(v.in_image for v in views):
        return "border"
    if any(v.touches_fruit for v in views):
        return "on_other_fruit"
    if any(v.pieces > 1 for v in views):
        return "fragments"
    if any(v.visible_frac < CLEAR_VISIBLE for v in views):
        return "partly_hidden"
    return "clear"


def _ahead(base_T_cam: NDArray[np.float64], p: NDArray[np.float64], arm_x: float) -> NDArray[np.float64]:
    return np.asarray(p @ base_T_cam[:3, :3].T + base_T_cam[:3, 3], dtype=float)[:, 0] - arm_x


def score_view(
    positions: NDArray[np.float64],
    stages: NDArray[np.int64],
    truth_centres: NDArray[np.float64],
    truth_stages: NDArray[np.int64],
    truth_views: list[list[FruitView]],
    truth_ahead: NDArray[np.float64],
    est_ahead: NDArray[np.float64],
    max_ahead_m: float,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(one record per published fruit, one per recall candidate) of one view.

    truth_views[i] lists fruit i as each camera of the view sees it (two for the pair, one for the fixed
    camera); positions and truth_centres share one frame."""
    est: list[dict[str, Any]] = []
    d = np.linalg.norm(positions[:, None, :] - truth_centres[None, :, :], axis=2) if len(truth_centres) else \
        np.full((len(positions), 0), np.inf)
    for i, p in enumerate(positions):
        k = int(np.argmin(d[i])) if d.shape[1] else -1
        dist = float(d[i, k]) if k >= 0 else np.inf
        matched = dist <= MATCH_RADIUS_M
        est.append({
            "in_range": bool(est_ahead[i] <= max_ahead_m), "matched": matched, "error_cm": 100.0 * dist,
            "precise": dist <= PRECISE_M, "stage_ok": bool(matched and stages[i] == truth_stages[k]),
            "cause": _cause(truth_views[k]) if matched else "no_fruit", "z_m": float(p[2]),
            "truth": k if matched else -1,
        })
    rec: list[dict[str, Any]] = []
    for k in range(len(truth_centres)):
        vs = truth_views[k]
        if truth_stages[k] != RIPE or truth_ahead[k] > max_ahead_m or not all(v.in_image for v in vs):
            continue
        if min(v.visible_frac for v in vs) <= 0.0:
            continue
        nearest = float(d[:, k].min()) if d.shape[0] else np.inf
        rec.append({"visible": min(v.visible_frac for v in vs), "cause": _cause(vs),
                    "hit": nearest <= PRECISE_M, "hit_10cm": nearest <= MATCH_RADIUS_M})
    return est, rec


def _score_stereo(sv: ScenarioViews, outs: list[StereoOut], max_ahead: float) -> tuple[list, list]:
    est_all: list[dict[str, Any]] = []
    rec_all: list[dict[str, Any]] = []
    for view, out in zip(sv.stereo, outs):
        centres = np.array([v.centre for v in view.in_left]).reshape(-1, 3)
        e, r = score_view(
            out.positions, out.stages, centres, np.array([t.stage for t in view.fruit], dtype=np.int64),
            [[a, b] for a, b in zip(view.in_left, view.in_right)], np.array([t.ahead_m for t in view.fruit]),
            _ahead(view.base_T_left, out.positions, sv.arm_x), max_ahead)
        est_all += e
        rec_all += r
    return est_all, rec_all


def _score_fixed(sv: ScenarioViews, outs: list[FixedOut], max_ahead: float) -> tuple[list, list]:
    est_all: list[dict[str, Any]] = []
    rec_all: list[dict[str, Any]] = []
    for view, out in zip(sv.fixed, outs):
        centres = np.array([v.centre for v in view.seen]).reshape(-1, 3)
        e, r = score_view(
            out.positions, out.stages, centres, np.array([t.stage for t in view.fruit], dtype=np.int64),
            [[v] for v in view.seen], np.array([t.ahead_m for t in view.fruit]),
            _ahead(view.base_T_cam, out.positions, sv.arm_x), max_ahead)
        for rec, p in zip(e, out.positions):  # offset of the true centre from the estimate's viewing ray
            if rec["matched"]:
                t = centres[rec["truth"]]
                ray = p / np.linalg.norm(p)
                rec["ray_offset_cm"] = 100.0 * float(np.linalg.norm(t - (t @ ray) * ray))
        est_all += e
        rec_all += r
    return est_all, rec_all


def _precise_recall(rec: list[dict[str, Any]], key: str) -> dict[str, Any]:
    by_vis = {}
    for floor in RECALL_FLOORS:
        cand = [r for r in rec if r["visible"] >= floor]
        by_vis[str(floor)] = {"n": len(cand), "recall": round(sum(r[key] for r in cand) / len(cand), 4)
                              if cand else None}
    return by_vis


def quality(est: list[dict[str, Any]], rec: list[dict[str, Any]], prefix: str) -> dict[str, Any]:
    """The headline quality figures of one pipeline and camera (see the module docstring)."""
    def block(rows: list[dict[str, Any]], p: str) -> dict[str, Any]:
        matched = [e for e in rows if e["matched"]]
        err = _stats([e["error_cm"] for e in matched])
        out = {f"{p}_range_{k}_cm": err[k] for k in ("mean", "median", "p90", "max")}
        out.update({
            f"{p}_published": len(rows), f"{p}_matched": len(matched),
            f"{p}_precision_3cm": round(sum(e["precise"] for e in rows) / len(rows), 4) if rows else None,
            f"{p}_precision_10cm": round(len(matched) / len(rows), 4) if rows else None,
            f"{p}_stage_accuracy": round(sum(e["stage_ok"] for e in matched) / len(matched), 4)
            if matched else None,
        })
        return out

    out = block(est, prefix)
    out[f"{prefix}_in_planner_range"] = block([e for e in est if e["in_range"]], prefix)
    by_vis = _precise_recall(rec, "hit")
    out[f"{prefix}_ripe_recall"] = by_vis[str(RECALL_MIN_VISIBLE)]["recall"]
    out[f"{prefix}_ripe_candidates"] = by_vis[str(RECALL_MIN_VISIBLE)]["n"]
    out[f"{prefix}_ripe_recall_by_visibility"] = by_vis
    if any("ray_offset_cm" in e for e in est):
        out[f"{prefix}_ray_offset_median_cm"] = _stats([e["ray_offset_cm"] for e in est if e["matched"]])["median"]
        out[f"{prefix}_ripe_recall_10cm"] = _precise_recall(rec, "hit_10cm")[str(RECALL_MIN_VISIBLE)]["recall"]
    return out


def cause_table(est: list[dict[str, Any]], rec: list[dict[str, Any]]) -> dict[str, Any]:
    """Per cause: matched fruit, their error (cm), share of the summed error, >3 cm count, recall."""
    taken = [e for e in est if e["matched"]]
    total = sum(e["error_cm"] for e in taken) or 1.0
    out: dict[str, Any] = {}
    for c in CAUSES:
        rows = [e for e in taken if e["cause"] == c]
        cand = [r for r in rec if r["cause"] == c and r["visible"] >= RECALL_MIN_VISIBLE]
        s = _stats([e["error_cm"] for e in rows])
        s["error_share"] = round(sum(e["error_cm"] for e in rows) / total, 3)
        s["over_3cm"] = sum(not e["precise"] for e in rows)
        s["ripe_recall"] = round(sum(r["hit"] for r in cand) / len(cand), 4) if cand else None
        s["ripe_candidates"] = len(cand)
        out[c] = s
    out["no_fruit"] = {"n": sum(1 for e in est if not e["matched"])}
    return out


def _times(values: Sequence[float]) -> dict[str, Any]:
    s = _stats(values)
    return {"median": s["median"], "p90": s["p90"], "max": s["max"], "n": s["n"]}


def _run_views(sv: ScenarioViews, pipes: list[Pipeline]) -> dict[str, tuple[list[StereoOut], list[FixedOut]]]:
    """Every pipeline on every view of one scenario, interleaved (the order alternates view by view)."""
    res: dict[str, tuple[list[StereoOut], list[FixedOut]]] = {p.name: ([], []) for p in pipes}
    for i, view in enumerate(sv.stereo):
        for p in pipes if i % 2 == 0 else pipes[::-1]:
            res[p.name][0].append(p.stereo(sv.scenario, sv.stereo_camera, view.left, view.right))
    for i, fv in enumerate(sv.fixed):
        for p in pipes if i % 2 == 0 else pipes[::-1]:
            res[p.name][1].append(p.fixed(sv.scenario, sv.fixed_camera, fv.image))
    return res


def evaluate(seeds: Sequence[int], scenarios: Sequence[str], max_stops: int | None,
             with_baseline: bool = True) -> dict[str, Any]:
    """Capture, run and score (see the module docstring): the benchmark's results dict."""
    cfg = planner_config()
    st_range = cfg.stereo_max_observation_range_m or cfg.max_observation_range_m  # 0: the common range
    fx_range = cfg.max_observation_range_m
    tmp = baseline_dir()
    try:
        pipes = [current()] + ([baseline(Path(tmp.name))] if with_baseline else [])
        per: dict[str, dict[str, dict[str, list]]] = {p.name: {} for p in pipes}
        n_views = {"stereo_pairs": 0, "fixed_frames": 0}
        for seed in seeds:
            for sc in scenarios:
                sv = capture(sc, seed, max_stops)
                n_views["stereo_pairs"] += len(sv.stereo)
                n_views["fixed_frames"] += len(sv.fixed)
                for name, (so, fo) in _run_views(sv, pipes).items():
                    acc = per[name].setdefault(sc, {k: [] for k in ("st_est", "st_rec", "fx_est", "fx_rec",
                                                                  "st_ms", "st_cpu", "fx_ms", "fx_cpu")})
                    e, r = _score_stereo(sv, so, st_range)
                    acc["st_est"] += e
                    acc["st_rec"] += r
                    e, r = _score_fixed(sv, fo, fx_range)
                    acc["fx_est"] += e
                    acc["fx_rec"] += r
                    acc["st_ms"] += [o.ms for o in so]
                    acc["st_cpu"] += [o.cpu_ms for o in so]
                    acc["fx_ms"] += [o.ms for o in fo]
                    acc["fx_cpu"] += [o.cpu_ms for o in fo]
    finally:
        tmp.cleanup()
    out: dict[str, Any] = {"seeds": list(seeds), "scenarios": list(scenarios), "views": n_views,
                           "baseline_commit": BASELINE_COMMIT if with_baseline else None,
                           "stereo_max_ahead_m": st_range, "fixed_max_ahead_m": fx_range}
    for name in per:
        pooled = {k: [x for sc in per[name] for x in per[name][sc][k]] for k in
                  ("st_est", "st_rec", "fx_est", "fx_rec", "st_ms", "st_cpu", "fx_ms", "fx_cpu")}
        res = _summary(pooled)
        res["by_scenario"] = {sc: _summary(acc) for sc, acc in per[name].items()}
        if name == "current":
            out.update(res)
        else:
            out[name] = res
    if with_baseline and out.get("stereo_pair_ms_median"):
        b = out["baseline"]
        out["speedup_vs_baseline"] = round(b["stereo_pair_ms_median"] / out["stereo_pair_ms_median"], 2)
        out["fixed_speedup_vs_baseline"] = round(b["fixed_frame_ms_median"] / out["fixed_frame_ms_median"], 2)
    return out


def _summary(acc: dict[str, list]) -> dict[str, Any]:
    st, fx = _times(acc["st_ms"]), _times(acc["fx_ms"])
    res: dict[str, Any] = {
        "stereo_pair_ms_median": st["median"], "stereo_pair_ms_p90": st["p90"], "stereo_pair_ms_max": st["max"],
        "stereo_pair_cpu_ms_median": _times(acc["st_cpu"])["median"],
        "fixed_frame_ms_median": fx["median"], "fixed_frame_ms_p90": fx["p90"], "fixed_frame_ms_max": fx["max"],
        "fixed_frame_cpu_ms_median": _times(acc["fx_cpu"])["median"],
    }
    res.update(quality(acc["st_est"], acc["st_rec"], "canopy"))
    res.update(quality(acc["fx_est"], acc["fx_rec"], "fixed"))
    res["canopy_error_by_cause"] = cause_table(acc["st_est"], acc["st_rec"])
    res["fixed_error_by_cause"] = cause_table(acc["fx_est"], acc["fx_rec"])
    return res


def _body(args: argparse.Namespace) -> dict[str, Any]:
    seeds = [args.seed + k for k in range(args.seeds)]
    scenarios = tuple(args.scenarios.split(",")) if args.scenarios else SCENARIOS
    return evaluate(seeds, scenarios, args.max_stops, with_baseline=not args.no_baseline)


def main(argv: list[str] | None = None) -> int:
    p = parser("perception", __doc__.splitlines()[0] if __doc__ else "perception benchmark")
    p.add_argument("--seeds", type=int, default=1, help="number of consecutive seeds from --seed (default 1)")
    p.add_argument("--scenarios", default="", help=f"comma-separated subset of {','.join(SCENARIOS)}")
    p.add_argument("--max-stops", type=int, default=None, help="only the first N survey stops (quick checks)")
    p.add_argument("--no-baseline", action="store_true", help="skip the frozen baseline (no ratio)")
    return run("perception", _body, p, argv)


if __name__ == "__main__":
    raise SystemExit(main())
