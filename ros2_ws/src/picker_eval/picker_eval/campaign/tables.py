"""The campaign's figures from its records: one row per cell with intervals, paired differences between cells.

Per cell (over its runs that completed):
- success: ripe reachable fruit in the bin over ripe reachable fruit, pooled over the runs, with the Wilson
  95 % interval (picker_core.stats.wilson) over those fruit;
- mean cycle: sim seconds between fruit landing in the bin, pooled over every cycle of every run, with a
  percentile-bootstrap 95 % interval of the mean (cycles treated as independent samples);
- runs planned, completed and failed (a failed run is left out of the pools and listed with its reason).
Paired differences, for cells that differ in one setting that leaves the world unchanged (servo law, global
source, realism, node parameters, realism.* dials): on the seeds both completed, fruit by fruit (the same
seed gives the same world and fruit ids; each fruit ripe and reachable in either run is one pair, in the
bin or not in each), Newcombe's paired interval of the success difference, and the bootstrap interval of the
mean per-seed cycle difference.
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import Any

from picker_core.stats import Interval, bootstrap_mean, bootstrap_paired_mean, paired_difference, wilson

from .spec import Spec, slug

# Settings whose change gives another world for the same seed: cells differing in them are not paired.
WORLD_SETTINGS = ("scenario", "aisles", "aisle_length")


def _ci(iv: Interval) -> list[float] | None:
    return None if math.isnan(iv.low) else [round(iv.low, 4), round(iv.high, 4)]


def _val(v: float) -> float | None:
    return None if math.isnan(v) else round(v, 4)


def _spread(vals: list[Any]) -> dict[str, float] | None:
    v = sorted(x for x in vals if x is not None and math.isfinite(x))
    if not v:
        return None
    mid = len(v) // 2
    med = v[mid] if len(v) % 2 else (v[mid - 1] + v[mid]) / 2
    return {"min": round(v[0], 4), "median": round(med, 4), "max": round(v[-1], 4)}


def cell_row(spec: Spec, key: str, records: list[dict[str, Any]]) -> dict[str, Any]:
    """The pooled figures of cell `key` from the records of its runs."""
    cell = spec.cell(key)
    ok = sorted((r for r in records if r.get("status") == "ok"), key=lambda r: r["seed"])
    failed = [r for r in records if r.get("status") != "ok"]
    figs = [r.get("figures") or {} for r in ok]
    k = sum(int(f.get("picked_ripe_reachable") or 0) for f in figs)
    n = sum(int(f.get("fruits_ripe_reachable") or 0) for f in figs)
    success = wilson(k, n)
    cycles = [float(c) for r in ok for c in (r.get("cycles_s") or [])]
    if cycles:
        cyc = bootstrap_mean(cycles)
    else:  # reports without the cycle list: the picked-weighted mean of the run means, no interval
        w = [(float(f["mean_cycle_s"]), int(f.get("picked") or 0)) for f in figs if f.get("mean_cycle_s") is not None]
        tot = sum(p for _, p in w)
        m = sum(c * p for c, p in w) / tot if tot else math.nan
        cyc = Interval(m, math.nan, math.nan, tot)
    return {
        "key": key,
        "settings": cell.settings.as_dict(),
        "bench": cell.bench,
        "seeds": list(cell.seeds),
        "runs": len(cell.seeds),
        "runs_completed": len(ok),
        "runs_failed": len(failed),
        "success_rate": _val(success.value),
        "success_ci95": _ci(success),
        "picked_ripe_reachable": k,
        "fruits_ripe_reachable": n,
        "success_rate_per_run": _spread([f.get("success_rate") for f in figs]),
        "mean_cycle_s": _val(cyc.value),
        "mean_cycle_ci95": _ci(cyc),
        "cycles": len(cycles),
        "unripe_picked": sum(int(f.get("unripe_picked") or 0) for f in figs),
        "failed": [{"seed": r.get("seed"), "reason": r.get("reason")} for r in failed],
    }


def _pairable(a: dict[str, Any], b: dict[str, Any]) -> tuple[str, list[Any]] | None:
    """(the one setting that differs, [value in a, value in b]) when a and b may be paired, else None."""
    diff = [k for k in sorted(set(a) | set(b)) if slug(a.get(k)) != slug(b.get(k))]
    if len(diff) != 1 or diff[0] in WORLD_SETTINGS:
        return None
    k = diff[0]
    if k == "set":  # only realism dials keep the world: another scenario parameter is another world
        changed = set(a.get("set") or []) ^ set(b.get("set") or [])
        if not all(s.startswith("realism.") for s in changed):
            return None
    return k, [a.get(k), b.get(k)]


def fruit_pairs(ra: dict[str, Any], rb: dict[str, Any]) -> list[tuple[bool, bool]] | None:
    """(in the bin in run a, in the bin in run b) per fruit ripe and reachable in either run of one seed;
    None when a report lacks the per-fruit lists."""
    fa, fb = ra.get("fruit"), rb.get("fruit")
    if not fa or not fb:
        return None
    ids = sorted(set(fa["ripe_reachable"]) | set(fb["ripe_reachable"]))
    ina, inb = set(fa["in_bin"]), set(fb["in_bin"])
    return [(i in ina, i in inb) for i in ids]


def paired_row(a: str, b: str, setting: str, values: list[Any], by_cell: dict[str, list[dict[str, Any]]]
               ) -> dict[str, Any]:
    oka = {r["seed"]: r for r in by_cell.get(a, []) if r.get("status") == "ok"}
    okb = {r["seed"]: r for r in by_cell.get(b, []) if r.get("status") == "ok"}
    seeds = sorted(set(oka) & set(okb))
    pairs: list[tuple[bool, bool]] = []
    per_fruit = bool(seeds)
    for s in seeds:
        p = fruit_pairs(oka[s], okb[s])
        if p is None:
            per_fruit = False
            break
        pairs += p
    d = paired_difference(pairs) if per_fruit else Interval(math.nan, math.nan, math.nan, 0)
    cyc_a = [(oka[s].get("figures") or {}).get("mean_cycle_s") for s in seeds]
    cyc_b = [(okb[s].get("figures") or {}).get("mean_cycle_s") for s in seeds]
    dc = bootstrap_paired_mean([math.nan if v is None else v for v in cyc_a],
                               [math.nan if v is None else v for v in cyc_b])
    return {
        "a": a, "b": b, "setting": setting, "values": values, "seeds": seeds,
        "fruit_pairs": len(pairs) if per_fruit else None,
        "only_a": sum(1 for x, y in pairs if x and not y) if per_fruit else None,
        "only_b": sum(1 for x, y in pairs if y and not x) if per_fruit else None,
        "success_diff": _val(d.value), "success_diff_ci95": _ci(d),
        "cycle_diff_s": _val(dc.value), "cycle_diff_ci95": _ci(dc), "cycle_seeds": dc.n,
    }


def summarise(spec: Spec, records: list[dict[str, Any]]) -> dict[str, Any]:
    """Cells (spec order) and the paired differences of every pairable pair of cells."""
    by_cell: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        if r.get("kind", "harvest") == "harvest":
            by_cell.setdefault(r.get("cell", ""), []).append(r)
    cells = [cell_row(spec, c.key, by_cell.get(c.key, [])) for c in spec.cells]
    paired = []
    for ca, cb in combinations(spec.cells, 2):
        how = _pairable(ca.settings.as_dict(), cb.settings.as_dict())
        if how is not None and set(ca.seeds) & set(cb.seeds):
            paired.append(paired_row(ca.key, cb.key, how[0], how[1], by_cell))
    benches = [{"key": r.get("cell"), "status": r.get("status"), "reason": r.get("reason")}
               for r in records if r.get("kind") == "bench"]
    return {"cells": cells, "paired": paired, "benchmarks": benches}


def _f(v: Any, nd: int = 3) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.{nd}f}"
    return str(v)


def _iv(v: list[float] | None, nd: int = 3) -> str:
    return "n/a" if not v else f"[{v[0]:.{nd}f}, {v[1]:.{nd}f}]"


def markdown(spec: Spec, summary: dict[str, Any]) -> str:
    """The cell table and the paired table as Markdown."""
    varied = list(spec.varied)
    head = ["cell", *varied, "runs ok/planned", "success (fruit)", "success 95 % CI", "mean cycle (s)",
            "cycle 95 % CI", "unripe picked"]
    md = [f"Campaign `{spec.name}`" + (f": {spec.description}" if spec.description else ""), "",
          "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in summary["cells"]:
        s = c["settings"]
        md.append("| " + " | ".join([
            c["key"], *[slug(s.get(k)) if s.get(k) is not None else "default" for k in varied],
            f"{c['runs_completed']}/{c['runs']}",
            f"{_f(c['success_rate'])} ({c['picked_ripe_reachable']}/{c['fruits_ripe_reachable']})",
            _iv(c["success_ci95"]), _f(c["mean_cycle_s"], 2), _iv(c["mean_cycle_ci95"], 2),
            str(c["unripe_picked"])]) + " |")
    failed = [f"{c['key']} seed {f['seed']}: {f['reason']}" for c in summary["cells"] for f in c["failed"]]
    if failed:
        md += ["", "Failed runs (left out of the pools): " + "; ".join(failed) + "."]
    if summary["paired"]:
        head = ["a", "b", "setting", "seeds", "fruit pairs (only a / only b)", "success a - b", "95 % CI",
                "cycle a - b (s)", "95 % CI"]
        md += ["", "Paired differences (same seeds, fruit by fruit):", "",
               "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for p in summary["paired"]:
            fp = "n/a" if p["fruit_pairs"] is None else f"{p['fruit_pairs']} ({p['only_a']} / {p['only_b']})"
            md.append("| " + " | ".join([
                p["a"], p["b"], p["setting"], ",".join(str(s) for s in p["seeds"]) or "none", fp,
                _f(p["success_diff"]), _iv(p["success_diff_ci95"]), _f(p["cycle_diff_s"], 2),
                _iv(p["cycle_diff_ci95"], 2)]) + " |")
    bad = [b for b in summary["benchmarks"] if b["status"] != "ok"]
    if bad:
        md += ["", "Failed benchmarks: " + "; ".join(f"{b['key']}: {b['reason']}" for b in bad) + "."]
    return "\n".join(md) + "\n"
