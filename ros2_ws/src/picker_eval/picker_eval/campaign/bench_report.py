"""`report: bench_all`: the bench-all table of docs/RESULTS.md written from a campaign's records.

The campaign ran each benchmark as one job and each benchmark harvest as one job per seed; this puts them
back into the shapes `scripts/bench.sh all` tabulates (picker_eval.bench.all): a benchmark's own JSON; a
harvest cell's runs pooled over its seeds as `bench.harvest --seeds N` pools them (one seed: that run's
figures); the lab_hanger cells as the five arrangements of `bench.harvest --lab-hanger-only`. Each harvest
entry is also written to results/KEY/harvest.json, so `bench.sh all --from-results` shows the same table.
A benchmark without a completed run is listed as failed (with its reason) or "not run".
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from picker_eval.bench.all import _block, derive, merge_results_md
from picker_eval.bench.harvest import pooled
from picker_eval.paths import output_dir

from .spec import Spec
from .store import Store


def _arrangement(settings: dict[str, Any]) -> int | None:
    for kv in settings.get("set") or []:
        m = re.fullmatch(r"arrangement=(\d+)", str(kv))
        if m:
            return int(m.group(1))
    return None


def _harvest_entry(spec: Spec, key: str, recs: list[dict[str, Any]]) -> dict[str, Any]:
    s = spec.cell(key).settings
    runs = [dict(r["figures"], seed=r["seed"], run=r.get("harvest_run")) for r in sorted(recs, key=lambda r: r["seed"])]
    out: dict[str, Any] = {"scenario": s.scenario, "controller": s.controller, "global_source": s.global_source,
                           "realism": s.realism, "rtf_target": s.rtf}
    if len(runs) == 1:
        out.update(runs[0])
    else:
        out.update(pooled(runs))
        out["per_seed"] = runs
    return out


def collect(spec: Spec, records: list[dict[str, Any]], store: Store) -> tuple[dict[str, Any], dict[str, str]]:
    """(results by benchmark key, errors by benchmark key) as picker_eval.bench.all builds them."""
    results: dict[str, Any] = {}
    errors: dict[str, str] = {}
    by_cell: dict[str, list[dict[str, Any]]] = {}
    for r in records:
        by_cell.setdefault(str(r.get("cell")), []).append(r)

    def failed(key: str, recs: list[dict[str, Any]]) -> None:
        bad = [r for r in recs if r.get("status") != "ok"]
        errors[key] = str(bad[0].get("reason")) if bad else "not run"

    for b in spec.benchmarks:
        recs = by_cell.get(b.key, [])
        doc = store.read_json(recs[0].get("result")) if recs and recs[0].get("status") == "ok" else None
        if isinstance(doc, dict):
            results[b.key] = dict(doc, bench_wall_s=recs[0].get("wall_s"))
        else:
            failed(b.key, recs)
    groups: dict[str, list[str]] = {}
    for c in spec.cells:
        groups.setdefault(c.bench or c.key, []).append(c.key)
    for bench, keys in groups.items():
        recs = [r for k in keys for r in by_cell.get(k, [])]
        ok = [r for r in recs if r.get("status") == "ok" and isinstance(r.get("figures"), dict)]
        want = sum(len(spec.cell(k).seeds) for k in keys)
        if len(ok) < want:  # bench all pools a complete set of seeds or shows the figure as failed
            failed(bench, recs)
            continue
        if bench == "lab_hanger":
            per = [dict(r["figures"], seed=r["seed"], run=r.get("harvest_run"),
                        arrangement=_arrangement(r.get("settings") or {})) for r in ok]
            results[bench] = {"scenario": "lab_hanger", "lab_hanger": sorted(per, key=lambda r: r["arrangement"] or 0)}
        else:
            results[bench] = _harvest_entry(spec, keys[0], ok) if len(keys) == 1 else {
                "cells": {k: _harvest_entry(spec, k, [r for r in ok if r.get("cell") == k]) for k in keys}}
    return results, errors


def write_bench_all(spec: Spec, records: list[dict[str, Any]], store: Store, root: Path,
                    results_md: Path | None = None) -> dict[str, Any]:
    """Write the bench-all block of docs/RESULTS.md (of `root`, or `results_md`) and results/KEY/harvest.json
    of the harvest figures; returns the path and the errors."""
    results, errors = collect(spec, records, store)
    harvest_keys = {c.bench or c.key for c in spec.cells}
    for key in harvest_keys & set(results):
        d = output_dir("results", key, root=root)
        d.mkdir(parents=True, exist_ok=True)
        (d / "harvest.json").write_text(json.dumps(results[key], indent=1) + "\n")
    derive(results)
    seeds = sorted({int(r["seed"]) for r in records if r.get("kind") == "harvest" and r.get("seed") is not None})
    how = f"produced by the campaign `{spec.name}` (scripts/campaign.sh)"
    seed_text = f"harvest seeds {', '.join(map(str, seeds))}, other benchmarks base seed {spec.seed}"
    path = results_md if results_md is not None else root / "docs" / "RESULTS.md"
    path.write_text(merge_results_md(path.read_text() if path.is_file() else None,
                                     _block(results, errors, how, seed_text)))
    return {"path": str(path), "errors": errors}
