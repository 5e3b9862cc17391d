"""`report: bench_all`: bench all's RESULTS.md table from a campaign's records (pooled seeds, the hanger's five
arrangements, benchmark JSON, failed and missing benchmarks), without running anything."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from picker_core.resources import config_file
from picker_eval.bench.all import BEGIN, END
from picker_eval.campaign.bench_report import collect, write_bench_all
from picker_eval.campaign.jobs import expand
from picker_eval.campaign.spec import Overrides, load
from picker_eval.campaign.store import Store


def _figures(seed: int, reach: int, in_bin: int, cycle: float) -> dict[str, Any]:
    return {"success_rate": in_bin / reach, "unripe_picked": 0, "mean_cycle_s": cycle, "fruits_ripe_reachable": reach,
            "picked": in_bin, "picked_ripe_reachable": in_bin, "failed_by_reason": {}, "rtf": 0.9, "seed": seed,
            "completed": True}


def _records(store: Store) -> list[dict[str, Any]]:
    spec = load(config_file("campaigns/bench_all.yaml"), Overrides(seed=5, seeds=2))
    recs: list[dict[str, Any]] = []
    for j in expand(spec):
        r: dict[str, Any] = {"run_id": j.run_id, "kind": j.kind, "cell": j.cell, "seed": j.seed,
                             "settings": j.settings, "status": "ok", "wall_s": 12.0}
        if j.kind == "bench":
            if j.cell == "depth":
                r.update(status="failed", reason="exit 1: depth broke")
            elif j.cell != "record":  # record: never ran (not in the records at all)
                r["result"] = store.write_json(j.run_id, "result.json", {"rtf": 1.5, "ripeness_accuracy": 0.99})
        elif j.cell == "harvest":
            r["figures"] = _figures(j.seed, 10, 9 if j.seed == 5 else 7, 6.0 if j.seed == 5 else 8.0)
        elif j.cell == "citrus_fixed" and j.seed == 6:
            r.update(status="failed", reason="exit 1: harvest failed or timed out")
        else:
            r["figures"] = _figures(j.seed, 4, 2 + j.seed % 2, 7.0)
        if not (j.kind == "bench" and j.cell == "record"):
            recs.append(r)
    return recs


def test_the_bench_all_table_comes_from_the_campaign_records(tmp_path: Path) -> None:
    spec = load(config_file("campaigns/bench_all.yaml"), Overrides(seed=5, seeds=2))
    with Store(tmp_path / "campaigns" / "bench_all") as store:
        recs = _records(store)
        results, errors = collect(spec, recs, store)
        # Two seeds pooled as bench.harvest --seeds 2 pools them: fruit over fruit, picked-weighted cycle.
        h = results["harvest"]
        assert h["runs"] == 2 and h["seeds"] == [5, 6] and h["success_rate"] == 16 / 20
        assert h["mean_cycle_s"] == (9 * 6.0 + 7 * 8.0) / 16 and h["scenario"] == "greenhouse_tomato"
        assert [r["arrangement"] for r in results["lab_hanger"]["lab_hanger"]] == [0, 1, 2, 3, 4]
        assert results["citrus"]["controller"] == "mehta_tsmc" and results["citrus"]["global_source"] == "both"
        assert results["sim"]["rtf"] == 1.5 and results["sim"]["bench_wall_s"] == 12.0
        # An incomplete seed set, a failed benchmark and one that never ran are not tabulated as figures.
        assert errors == {"citrus_fixed": "exit 1: harvest failed or timed out", "depth": "exit 1: depth broke",
                          "record": "not run"}
        md = tmp_path / "RESULTS.md"
        md.write_text(f"# Results\n\nkept above\n\n{BEGIN}\nold table\n{END}\n\nkept below\n")
        out = write_bench_all(spec, recs, store, tmp_path, results_md=md)
    text = md.read_text()
    assert "kept above" in text and "kept below" in text and "old table" not in text
    assert "| success over ripe fruit in reach (pooled) | 0.800 [0.584, 0.919] (16/20) |" in text
    assert "| fixed-camera depth max rel. error >= 450 mm | failed: exit 1: depth broke |" in text
    assert "campaign `bench_all`" in text and out["errors"]["record"] == "not run"
    saved = json.loads((tmp_path / "results" / "harvest" / "harvest.json").read_text())
    assert saved["success_rate"] == 16 / 20 and len(saved["per_seed"]) == 2
