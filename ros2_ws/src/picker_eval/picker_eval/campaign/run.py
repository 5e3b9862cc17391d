"""Run a campaign end to end: plan (resume), run the jobs on the cluster, record each run, tabulate, plot.

`run_campaign` is what scripts/campaign.sh does: checks the spec against this checkout, opens
campaigns/NAME/ (the store), works out what is left (with --resume), runs it on the Engine, appends one record
per finished run to results.jsonl (figures, per-fruit outcomes and cycles for the tables; metrics.json and
summary.json beside it; where the bag stays), and at the end writes summary.json, summary.md, campaign.png
and, for a spec with `report: bench_all`, the bench-all outputs. Returns the `--json` document.
"""

from __future__ import annotations

import importlib.util
import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from picker_core.resources import ResourceError, config_dir

from picker_eval.bench.harvest import run_figures

from . import tables
from .engine import Engine
from .jobs import Job, expand
from .plot import plot
from .spec import Spec, SpecError
from .store import Store, plan_resume
from .task import run_job


def check_local(spec: Spec) -> None:
    """What can be checked before any job starts, against this checkout: scenarios and realism profiles have
    their config files, benchmark modules exist."""
    try:
        cfg = config_dir()
    except ResourceError as exc:
        raise SpecError(str(exc)) from exc
    for c in spec.cells:
        s = c.settings
        if not (cfg / "scenarios" / f"{s.scenario}.yaml").is_file():
            raise SpecError(f"cell {c.key}: no scenario '{s.scenario}' (no {cfg / 'scenarios' / s.scenario}.yaml)")
        if s.realism is not None and not (cfg / "realism" / f"{s.realism}.yaml").is_file():
            raise SpecError(f"cell {c.key}: no realism profile '{s.realism}' (no {cfg}/realism/{s.realism}.yaml)")
    for b in spec.benchmarks:
        if importlib.util.find_spec(f"picker_eval.bench.{b.module}") is None:
            raise SpecError(f"benchmark {b.key}: no module picker_eval.bench.{b.module}")


def make_record(job: Job, res: dict[str, Any], attempts: list[dict[str, Any]], store: Store) -> dict[str, Any]:
    """The results.jsonl line of a finished job; the run's own files go to runs/RUN/."""
    rec: dict[str, Any] = {
        "run_id": job.run_id, "kind": job.kind, "cell": job.cell, "seed": job.seed, "settings": job.settings,
        "status": res.get("status", "failed"), "reason": res.get("reason"), "exit_code": res.get("exit_code"),
        "host": res.get("host"), "worker": res.get("worker"), "code": res.get("code"),
        "wall_s": res.get("wall_s"), "attempts": attempts, "finished": round(time.time(), 1),
    }
    if job.kind == "bench":
        rec["result"] = store.write_json(job.run_id, "result.json", res["result"]) if res.get("result") else None
        return rec
    rec.update({"harvest_run": res.get("harvest_run"), "domain": res.get("domain"), "bag": res.get("bag"),
                "log": {"host": res.get("host"), "path": res.get("log")} if res.get("log") else None})
    metrics, summary = res.get("metrics"), res.get("summary")
    rec["metrics"] = store.write_json(job.run_id, "metrics.json", metrics) if isinstance(metrics, dict) else None
    rec["summary"] = store.write_json(job.run_id, "summary.json", summary) if isinstance(summary, dict) else None
    rec["figures"] = rec["fruit"] = rec["cycles_s"] = None
    if isinstance(metrics, dict):
        rec["figures"] = dict(run_figures(metrics, summary if isinstance(summary, dict) else None), seed=job.seed,
                              completed=res.get("exit_code") == 0)
        h = metrics.get("harvest", metrics)
        if isinstance(h.get("ripe_reachable_ids"), list) and isinstance(h.get("picked_ripe_reachable_ids"), list):
            rec["fruit"] = {"ripe_reachable": h["ripe_reachable_ids"], "in_bin": h["picked_ripe_reachable_ids"]}
        rec["cycles_s"] = (metrics.get("cycle_times") or {}).get("cycles_s")
    return rec


def _fmt_run(rec: dict[str, Any]) -> str:
    where = rec.get("host") or "?"
    if rec["status"] != "ok":
        return f"campaign: {rec['run_id']} FAILED on {where}: {rec.get('reason')}"
    f = rec.get("figures") or {}
    if rec["kind"] == "bench":
        return f"campaign: {rec['run_id']} ok on {where} ({rec.get('wall_s')} s)"
    cyc = f.get("mean_cycle_s")
    return (f"campaign: {rec['run_id']} ok on {where} ({rec.get('wall_s')} s wall, domain {rec.get('domain')}): "
            f"success {f.get('success_rate')} ({f.get('picked_ripe_reachable')}/{f.get('fruits_ripe_reachable')}), "
            f"cycle {'n/a' if cyc is None else f'{cyc:.2f}'} s")


def run_campaign(spec: Spec, *, root: Path, out: Path, scheduler: str | None = None, workers: int | None = None,
                 resume: bool = False, worker_wait_s: float = 600.0, log: Callable[[str], None] = print,
                 task: Callable[[dict[str, Any]], dict[str, Any]] = run_job) -> dict[str, Any]:
    """Run (the rest of) `spec` with `task` on the workers (task.run_job; tests give a stand-in); returns the
    --json document (see cli)."""
    check_local(spec)
    t0 = time.monotonic()
    all_jobs = expand(spec)
    with Store(out / spec.name) as store:
        done, rerun = plan_resume(store.records(), {j.run_id: j.settings for j in all_jobs}, resume)
        earlier = {r["run_id"]: r.get("attempts") or [] for r in store.drop(rerun)}
        todo = [j for j in all_jobs if j.run_id not in done]
        (store.dir / "spec.json").write_text(json.dumps(_spec_doc(spec), indent=1) + "\n")
        if done:
            log(f"campaign: {len(done)} run(s) already done, {len(todo)} to run")
        engine = Engine(scheduler=scheduler, workers=workers, worker_wait_s=worker_wait_s, log=log)

        def on_result(job: Job, res: dict[str, Any], attempts: list[dict[str, Any]]) -> None:
            rec = make_record(job, res, earlier.get(job.run_id, []) + attempts, store)
            if spec.collect_bags and rec["status"] == "ok" and rec.get("bag"):
                rec["bag"] = dict(rec["bag"], **engine.fetch_dir(res.get("worker"), rec["bag"]["path"],
                                                                  store.run_dir(job.run_id) / "bag"))
            store.append(rec)
            log(_fmt_run(rec))

        if todo:
            with engine:
                engine.run(todo, lambda j, a: j.payload(spec, a, str(root)), spec.retries, on_result, task)
        ids = {j.run_id for j in all_jobs}
        records = [r for r in store.records() if r.get("run_id") in ids]
        summary = tables.summarise(spec, records)
        (store.dir / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        md = tables.markdown(spec, summary)
        (store.dir / "summary.md").write_text(md)
        png = plot(summary, store.dir / "campaign.png", spec.name)
        extra: dict[str, Any] = {}
        if spec.report == "bench_all":
            from .bench_report import write_bench_all

            extra["bench_all"] = write_bench_all(spec, records, store, root)
    ok = sum(1 for r in records if r.get("status") == "ok")
    return {"campaign": spec.name, "runs": len(all_jobs), "runs_completed": ok, "runs_failed": len(records) - ok,
            "runs_unfinished": len(all_jobs) - len(records), "wall_s": round(time.monotonic() - t0, 1),
            "cells": summary["cells"], "paired": summary["paired"], "benchmarks": summary["benchmarks"],
            "results": str(store.path), "table": str(store.dir / "summary.md"),
            "plot": str(png) if png else None, "markdown": md, **extra}


def _spec_doc(spec: Spec) -> dict[str, Any]:
    return {"name": spec.name, "description": spec.description, "seed": spec.seed, "timeout_s": spec.timeout_s,
            "retries": spec.retries, "report": spec.report,
            "cells": [{"key": c.key, "settings": c.settings.as_dict(), "seeds": list(c.seeds), "bench": c.bench}
                      for c in spec.cells],
            "benchmarks": [{"key": b.key, "module": b.module, "args": list(b.args)} for b in spec.benchmarks]}
