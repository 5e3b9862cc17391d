"""The campaign engine on a real Dask LocalCluster with a stand-in job (no ROS graph): records, retries on
another worker, a worker that dies mid-job, bad arguments, resume, and the bound on a cluster without workers.

The stand-in behaves like picker_eval.campaign.task.run_job (announces its start, returns the same result
shape with a metrics.json); its failures are chosen by run id and attempt. The real harvests are in
tests/graph/test_campaign_cluster.py."""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any

import cloudpickle
import pytest
from picker_eval.campaign import task as task_mod
from picker_eval.campaign.engine import Engine
from picker_eval.campaign.run import run_campaign
from picker_eval.campaign.spec import build

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # the workers cannot import tests/


def stand_in(payload: dict[str, Any]) -> dict[str, Any]:
    host = "host"
    worker = task_mod._announce(payload, host)
    rid, attempt = payload["run_id"], payload["attempt"]
    with open(Path(payload["root"]) / "calls.txt", "a") as f:
        f.write(f"{rid} {attempt} {worker}\n")
    base = {"kind": "harvest", "run_id": rid, "host": host, "worker": worker, "harvest_run": payload["name"],
            "domain": 42, "wall_s": 0.1, "bag": {"host": host, "path": f"/bags/{payload['name']}"}}
    if rid == "controller-mehta_tsmc/s2" and attempt == 1:
        time.sleep(2.0)  # the start event reaches the client
        os._exit(3)  # the worker process dies mid-job
    if payload["campaign"] == "deadly":
        os._exit(4)  # kills every worker it lands on, before its start event is out
    if rid == "controller-shi_p/s2" and attempt == 1:
        return dict(base, status="failed", reason="exit 1: harvest failed or timed out", exit_code=1, retryable=True)
    if rid.startswith("controller-mehta_exp/s1"):
        return dict(base, status="failed", reason="exit 1: planner stopped", exit_code=1, retryable=True)
    if rid.startswith("controller-mehta_exp/s2"):
        return dict(base, status="failed", reason="exit 2: bad arguments", exit_code=2, retryable=False)
    seed = int(rid.rsplit("/s", 1)[1])
    law = payload["argv"][payload["argv"].index("--controller") + 1]
    reach = [f"f{i}" for i in range(4)]
    in_bin = reach[: 2 + seed % 2 + (law == "mehta_tsmc")]
    metrics = {"harvest": {"fruits_ripe_reachable": 4, "picked_ripe_reachable": len(in_bin), "picked": len(in_bin),
                           "success_rate": len(in_bin) / 4, "mean_cycle_s": 6.0 + seed, "unripe_picked": 0,
                           "ripe_reachable_ids": reach, "picked_ripe_reachable_ids": in_bin},
               "cycle_times": {"cycles_s": [6.0 + seed] * len(in_bin)}}
    return dict(base, status="ok", reason=None, exit_code=0, retryable=True, metrics=metrics,
                summary={"rtf": 1.0, "wall_s": 60.0})


def _spec(laws: list[str], name: str = "eng"):  # noqa: ANN202
    return build({"name": name, "base": {"scenario": "lab_box"}, "matrix": {"controller": laws}, "seed": 1,
                  "seeds": 2, "timeout": 60})


def _calls(root: Path) -> list[tuple[str, int, str]]:
    out = []
    for line in (root / "calls.txt").read_text().splitlines():
        rid, a, w = line.split()
        out.append((rid, int(a), w))
    return out


def test_campaign_records_each_run_once_and_retries_on_another_worker(tmp_path: Path) -> None:
    spec = _spec(["shi_p", "mehta_tsmc", "mehta_exp"])
    doc = run_campaign(spec, root=tmp_path, out=tmp_path / "campaigns", workers=2, log=lambda s: None,
                       task=stand_in)
    lines = (tmp_path / "campaigns" / "eng" / "results.jsonl").read_text().splitlines()
    recs = {r["run_id"]: r for r in map(json.loads, lines)}
    assert len(lines) == len(recs) == 6
    assert (doc["runs"], doc["runs_completed"], doc["runs_failed"]) == (6, 4, 2)
    # A failed run is retried once, on the other worker.
    r = recs["controller-shi_p/s2"]
    assert r["status"] == "ok" and [a["status"] for a in r["attempts"]] == ["failed", "ok"]
    assert r["attempts"][0]["worker"] != r["attempts"][1]["worker"]
    # A run whose worker died is rerun.
    lost = recs["controller-mehta_tsmc/s2"]
    assert lost["status"] == "ok" and "worker lost" in lost["attempts"][0]["reason"]
    # Failing twice: recorded as failed with the reason; bad arguments are not retried.
    assert recs["controller-mehta_exp/s1"]["status"] == "failed"
    assert len(recs["controller-mehta_exp/s1"]["attempts"]) == 2
    assert recs["controller-mehta_exp/s2"]["reason"] == "exit 2: bad arguments"
    assert len(recs["controller-mehta_exp/s2"]["attempts"]) == 1
    calls = _calls(tmp_path)
    assert sorted((rid, a) for rid, a, _ in calls) == sorted(
        [(rid, 1) for rid in recs] + [("controller-shi_p/s2", 2), ("controller-mehta_tsmc/s2", 2),
                                      ("controller-mehta_exp/s1", 2)])
    # The tables of the finished runs, paired by seed and fruit.
    cells = {c["key"]: c for c in doc["cells"]}
    assert cells["controller-shi_p"]["success_rate"] == pytest.approx(5 / 8)
    assert cells["controller-mehta_tsmc"]["success_rate"] == pytest.approx(7 / 8)
    assert cells["controller-mehta_exp"]["runs_completed"] == 0
    pair = next(p for p in doc["paired"] if p["a"] == "controller-shi_p" and p["b"] == "controller-mehta_tsmc")
    assert pair["seeds"] == [1, 2] and pair["fruit_pairs"] == 8 and pair["only_b"] == 2 and pair["only_a"] == 0
    assert (tmp_path / "campaigns" / "eng" / "campaign.png").is_file()
    assert json.loads((tmp_path / "campaigns" / "eng" / "runs" / "controller-shi_p_s1" / "metrics.json")
                      .read_text())["harvest"]["fruits_ripe_reachable"] == 4


def test_resume_runs_only_what_is_not_done_and_keeps_each_run_once(tmp_path: Path) -> None:
    out = tmp_path / "campaigns"
    run_campaign(_spec(["shi_p", "mehta_exp"], "res"), root=tmp_path, out=out, workers=1, log=lambda s: None,
                 task=stand_in)
    first = len(_calls(tmp_path))
    doc = run_campaign(_spec(["shi_p", "mehta_exp"], "res"), root=tmp_path, out=out, workers=1, resume=True,
                       log=lambda s: None, task=stand_in)
    again = [c[0] for c in _calls(tmp_path)[first:]]
    assert sorted(set(again)) == ["controller-mehta_exp/s1", "controller-mehta_exp/s2"]  # the failed ones only
    recs = [json.loads(x) for x in (out / "res" / "results.jsonl").read_text().splitlines()]
    assert sorted(r["run_id"] for r in recs) == sorted({r["run_id"] for r in recs})  # each run once
    assert doc["runs"] == 4 and doc["runs_completed"] == 2
    s1 = next(r for r in recs if r["run_id"] == "controller-mehta_exp/s1")
    assert len(s1["attempts"]) == 4  # two from the first campaign, two from the resumed one
    with pytest.raises(Exception, match="--resume to continue it"):
        run_campaign(_spec(["shi_p", "mehta_exp"], "res"), root=tmp_path, out=out, workers=1, log=lambda s: None,
                     task=stand_in)


def test_jobs_fail_with_a_reason_when_no_worker_offers_the_resource(tmp_path: Path) -> None:
    from distributed import LocalCluster

    with LocalCluster(n_workers=0, dashboard_address=None) as cluster:
        doc = run_campaign(_spec(["shi_p"], "none"), root=tmp_path, out=tmp_path / "c",
                           scheduler=cluster.scheduler_address, worker_wait_s=3.0, log=lambda s: None, task=stand_in)
    assert doc["runs_failed"] == 2 and doc["runs_completed"] == 0
    recs = [json.loads(x) for x in (tmp_path / "c" / "none" / "results.jsonl").read_text().splitlines()]
    assert all("no worker with resource harvest=1 for 3 s" in r["reason"] for r in recs)


def test_a_job_that_kills_every_worker_ends_recorded_as_failed(tmp_path: Path) -> None:
    spec = build({"name": "deadly", "base": {"scenario": "lab_box"}, "matrix": {"controller": ["shi_p"]},
                  "seed": 1, "seeds": 1, "timeout": 60})
    # The nanny may give up restarting a worker that keeps dying: then the job ends on the no-worker bound.
    doc = run_campaign(spec, root=tmp_path, out=tmp_path / "c", workers=1, worker_wait_s=20.0, log=lambda s: None,
                       task=stand_in)
    (rec,) = [json.loads(x) for x in (tmp_path / "c" / "deadly" / "results.jsonl").read_text().splitlines()]
    assert doc["runs_failed"] == 1 and rec["status"] == "failed"
    assert "worker lost" in rec["reason"] or "no worker with resource harvest=1 for 20 s" in rec["reason"]
    assert doc["wall_s"] < 200
    assert len(_calls(tmp_path)) <= 2 + 3  # its two attempts and at most MAX_REQUEUES free resubmissions


def test_the_embedded_cluster_size_and_scheduler_options_conflict() -> None:
    with pytest.raises(Exception, match="--workers sizes the embedded cluster"):
        Engine(scheduler="tcp://127.0.0.1:1", workers=2)
