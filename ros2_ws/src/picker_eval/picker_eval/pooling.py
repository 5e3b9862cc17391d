"""Pooled figures of several seeded harvests, and the paired comparison of two configurations on one seed set.

A run's summary (`run_summary`, from its metrics.json) keeps the counts behind every rate and each fruit's
outcome. `pooled(runs)` adds the counts over runs: each rate is sum(k) / sum(n) over all fruit of all runs
(not the mean of per-run rates), with two 95 % intervals:
- `*_ci95`: Wilson's on the pooled fruit (every fruit an independent trial);
- `*_ci95_seeds`: a percentile bootstrap over the runs (picker_core.stats.bootstrap_ratio): it widens
  when runs differ more than their fruit counts explain (one seed's calibration draw or plants), which the
  Wilson interval assumes away. With 5 seeds it is coarse; the two together bracket the uncertainty.
`compare(first, second)` pairs runs by seed and fruit by truth id (the same seed gives the same world and
fruit ids): the success difference second - first with Newcombe's paired interval over the fruit ripe
and in reach in either run; fruit present in one run only (a dial that changes the crop) are left out of
the pairs and the independent difference of the pooled rates is given beside it. Cycle time and
throughput differences are per-seed paired means with a bootstrap interval.
Pure (no ROS); held by tests/unit/test_bench_harvest_pool.py.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from typing import Any

from picker_core.stats import (
    bootstrap_paired_mean,
    bootstrap_ratio,
    independent_difference,
    paired_difference,
    wilson,
)


class PoolingError(ValueError):
    """Runs that cannot be pooled or compared (none, or no seed in common)."""


# The headline keys of a run's metrics.json harvest section a summary keeps.
HARVEST_KEYS = ("success_rate", "success_ci95", "success_over_attempted", "success_over_ripe",
                "localisation_rate", "detachment_rate", "damage_rate", "fruit_per_hour", "unripe_picked",
                "mean_cycle_s", "fruits_ripe", "fruits_ripe_reachable", "picked", "picked_ripe_reachable",
                "ripe_attempted", "failed_by_reason", "out_of_reach_by_reason", "driving_share",
                "kinematic_bound_s", "kinematic_bound_fruit", "cycle_over_bound", "collateral_fruit")
OUTCOME_KEYS = ("stage", "in_reach", "localised", "attempted", "detached", "harvested", "damaged")
# Pooled rates: name -> (denominator group, indicator).
RATES = {
    "success": ("in_reach", "harvest"),
    "success_over_attempted": ("attempted", "harvest"),
    "success_over_ripe": ("all_ripe", "harvest"),
    "localisation": ("in_reach", "localisation"),
    "detachment": ("in_reach", "detachment"),
    "damage": ("in_reach", "damage"),
    "localisation_over_attempted": ("attempted", "localisation"),
    "detachment_over_attempted": ("attempted", "detachment"),
    "damage_over_attempted": ("attempted", "damage"),
}


def run_summary(metrics: dict[str, Any]) -> dict[str, Any]:
    """What pooling and pairing need of one run's metrics.json: headline figures, indicator counts, the
    run's sim duration and each fruit's outcome."""
    h = metrics.get("harvest", {})
    ind = metrics.get("indicators") or {}
    out: dict[str, Any] = {k: h.get(k) for k in HARVEST_KEYS}
    out["indicators"] = {g: {k: v for k, v in (ind.get(g) or {}).items()}
                         for g in ("attempted", "in_reach", "all_ripe")}
    out["run_s"] = (ind.get("cycle_time") or {}).get("run_s")
    out["fruit"] = {fid: {k: o.get(k) for k in OUTCOME_KEYS}
                    for fid, o in (metrics.get("fruit_outcomes") or {}).items()}
    missed = metrics.get("missed") or {}
    out["missed_by_reason"] = missed.get("by_reason") if missed.get("available") else None
    return out


def _counts(runs: Sequence[dict[str, Any]], group: str, key: str) -> tuple[list[int], list[int]]:
    ks, ns = [], []
    for r in runs:
        c = ((r.get("indicators") or {}).get(group) or {}).get(key)
        if c is None and (group, key) == ("in_reach", "harvest"):  # a run summary from before indicators
            c = {"k": r.get("picked_ripe_reachable") or 0, "n": r.get("fruits_ripe_reachable") or 0}
        ks.append(int((c or {}).get("k") or 0))
        ns.append(int((c or {}).get("n") or 0))
    return ks, ns


def pooled_rate(ks: Sequence[int], ns: Sequence[int], seed: int = 0) -> dict[str, Any]:
    k, n = sum(ks), sum(ns)
    if n == 0:
        return {"k": 0, "n": 0, "rate": None, "ci95": None, "ci95_seeds": None}
    w = wilson(k, n)
    b = bootstrap_ratio(ks, ns, seed=seed)
    return {"k": k, "n": n, "rate": w.value, "ci95": w.as_list(), "ci95_seeds": b.as_list()}


def _spread(runs: Sequence[dict[str, Any]], key: str) -> dict[str, float] | None:
    vals = sorted(float(r[key]) for r in runs if r.get(key) is not None)
    if not vals:
        return None
    return {"min": vals[0], "median": statistics.median(vals), "max": vals[-1]}


def _sum_dicts(runs: Sequence[dict[str, Any]], key: str) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in runs:
        for k, v in (r.get(key) or {}).items():
            out[k] = out.get(k, 0) + int(v)
    return out


def pooled(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The figures of several seeded runs together (see the module docstring); counts summed, per-run
    spreads (min, median, max) of the success rate and cycle time."""
    if not runs:
        raise PoolingError("no runs to pool")
    rates = {name: pooled_rate(*_counts(runs, g, k)) for name, (g, k) in RATES.items()}
    picked = sum(int(r.get("picked") or 0) for r in runs)
    cycle_s = sum(float(r["mean_cycle_s"]) * int(r.get("picked") or 0) for r in runs
                  if r.get("mean_cycle_s") is not None)
    harvested, _ = _counts(runs, "all_ripe", "harvest")
    durations = [float(r.get("run_s") or 0.0) for r in runs]
    per_hour = [3600.0 * h / d for h, d in zip(harvested, durations) if d > 0]
    s = rates["success"]
    cycle = cycle_s / picked if picked else None
    # The bound pools like the cycle: the runs' bounds over the fruit they were computed for.
    bounded = [r for r in runs if r.get("kinematic_bound_s")]
    bound_fruit = sum(int(r.get("kinematic_bound_fruit") or 0) for r in bounded)
    bound_s = sum(float(r["kinematic_bound_s"]) * int(r.get("kinematic_bound_fruit") or 0) for r in bounded)
    bound = bound_s / bound_fruit if bound_fruit else None
    phases: dict[str, float] = {}
    for r in runs:
        for k, v in (r.get("phase_breakdown_s") or {}).items():
            phases[k] = phases.get(k, 0.0) + float(v) * int(r.get("picked") or 0) / max(picked, 1)
    return {
        "runs": len(runs),
        "seeds": [r.get("seed") for r in runs],
        "success_rate": s["rate"],
        "success_ci95": s["ci95"],
        "success_ci95_seeds": s["ci95_seeds"],
        "success_over_attempted": rates["success_over_attempted"]["rate"],
        "success_over_ripe": rates["success_over_ripe"]["rate"],
        "localisation_rate": rates["localisation"]["rate"],
        "detachment_rate": rates["detachment"]["rate"],
        "damage_rate": rates["damage"]["rate"],
        "rates": rates,
        "fruit_per_hour": 3600.0 * sum(harvested) / sum(durations) if sum(durations) > 0 else None,
        "fruit_per_hour_ci95_seeds": bootstrap_ratio_hours(harvested, durations),
        "fruit_per_hour_per_run": _spread([{"v": v} for v in per_hour], "v"),
        "unripe_picked": sum(int(r.get("unripe_picked") or 0) for r in runs),
        "mean_cycle_s": cycle,
        "kinematic_bound_s": bound,
        "cycle_over_bound": cycle / bound if cycle is not None and bound else None,
        "collateral_fruit": sum(int(r.get("collateral_fruit") or 0) for r in runs),
        "phase_breakdown_s": dict(sorted(phases.items(), key=lambda kv: -kv[1])),
        "fruits_ripe": sum(int(r.get("fruits_ripe") or 0) for r in runs),
        "fruits_ripe_reachable": s["n"],
        "picked_ripe_reachable": s["k"],
        "picked": picked,
        "failed_by_reason": _sum_dicts(runs, "failed_by_reason"),
        "out_of_reach_by_reason": _sum_dicts(runs, "out_of_reach_by_reason"),
        "missed_by_reason": _sum_dicts(runs, "missed_by_reason"),
        "success_rate_per_run": _spread(runs, "success_rate"),
        "mean_cycle_s_per_run": _spread(runs, "mean_cycle_s"),
        "cycle_over_bound_per_run": _spread(runs, "cycle_over_bound"),
        "rtf": _spread(runs, "rtf"),
        "completed": all(bool(r.get("completed")) for r in runs),
    }


def bootstrap_ratio_hours(harvested: Sequence[int], durations_s: Sequence[float]) -> list[float] | None:
    """95 % seed-bootstrap interval of the pooled fruit per hour (harvested / hours over the runs)."""
    if not any(d > 0 for d in durations_s):
        return None
    # bootstrap_ratio wants integer totals: durations in ms keep the ratio exact to 1e-3 s.
    ms = [max(int(round(d * 1000.0)), 0) for d in durations_s]
    ks = [min(h, m) for h, m in zip(harvested, ms)]
    iv = bootstrap_ratio(ks, ms)
    return [3.6e6 * iv.low, 3.6e6 * iv.high]


def _fruit_pairs(a: dict[str, Any], b: dict[str, Any]) -> tuple[list[tuple[bool, bool]], int]:
    """(harvested in a, harvested in b) for fruit ripe and in reach in either run; fruit of one run only."""
    fa, fb = a.get("fruit") or {}, b.get("fruit") or {}
    pairs = []
    for fid in sorted(set(fa) & set(fb)):
        x, y = fa[fid], fb[fid]
        if x.get("stage") != 2 or y.get("stage") != 2:
            continue
        if x.get("in_reach") is False and y.get("in_reach") is False:
            continue
        pairs.append((bool(x.get("harvested")), bool(y.get("harvested"))))
    only_one = len(set(fa) ^ set(fb))
    return pairs, only_one


def compare(first: Sequence[dict[str, Any]], second: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """second - first on the seeds both ran (see the module docstring)."""
    by_seed_a = {r.get("seed"): r for r in first}
    by_seed_b = {r.get("seed"): r for r in second}
    seeds = sorted(set(by_seed_a) & set(by_seed_b), key=lambda s: (s is None, s))
    if not seeds:
        raise PoolingError("the two arms have no seed in common")
    pairs: list[tuple[bool, bool]] = []
    unpaired = 0
    for s in seeds:
        p, u = _fruit_pairs(by_seed_a[s], by_seed_b[s])
        pairs += p
        unpaired += u
    # paired_difference gives rate(first) - rate(second): swap to report second - first.
    d = paired_difference([(y, x) for x, y in pairs])
    pa, pb = pooled([by_seed_a[s] for s in seeds]), pooled([by_seed_b[s] for s in seeds])
    ind = independent_difference(pb["picked_ripe_reachable"], pb["fruits_ripe_reachable"],
                                 pa["picked_ripe_reachable"], pa["fruits_ripe_reachable"])

    def per_seed(key: str) -> dict[str, Any] | None:
        xa = [by_seed_a[s].get(key) for s in seeds]
        xb = [by_seed_b[s].get(key) for s in seeds]
        keep = [(x, y) for x, y in zip(xa, xb) if x is not None and y is not None]
        if not keep:
            return None
        iv = bootstrap_paired_mean([y for _x, y in keep], [x for x, _y in keep])
        return {"value": iv.value, "ci95": iv.as_list(), "seeds": len(keep)}

    return {
        "seeds": seeds,
        "success_rate": {
            "first": pa["success_rate"], "second": pb["success_rate"],
            "difference": d.value if pairs else None, "ci95": d.as_list() if pairs else None,
            "fruit_pairs": len(pairs),
            "only_first": sum(1 for x, y in pairs if x and not y),
            "only_second": sum(1 for x, y in pairs if y and not x),
            "fruit_in_one_run_only": unpaired,
            "independent_difference": ind.value, "independent_ci95": ind.as_list(),
        },
        "mean_cycle_s": per_seed("mean_cycle_s"),
        "fruit_per_hour": per_seed("fruit_per_hour"),
        "first": pa,
        "second": pb,
    }
