"""`scripts/bench.sh all`: the generated block of docs/RESULTS.md and the table (pure, no benchmark run)."""

from __future__ import annotations

import json

import pytest
from picker_eval.bench import all as bench_all
from picker_eval.bench.common import BenchError


def test_block_is_inserted_after_the_title_and_the_notes_are_kept() -> None:
    old = "# Results\n\nHand-written notes on single runs.\n\n## History\n- a row\n"
    new = bench_all.merge_results_md(old, "| table v1 |")
    assert new.startswith("# Results\n\n" + bench_all.BEGIN + "\n| table v1 |\n" + bench_all.END)
    assert new.endswith("Hand-written notes on single runs.\n\n## History\n- a row\n")
    again = bench_all.merge_results_md(new, "| table v2 |")
    assert "| table v1 |" not in again and again.count(bench_all.BEGIN) == 1
    assert again == new.replace("| table v1 |", "| table v2 |")


def test_missing_or_empty_file_gets_a_title_and_the_block() -> None:
    for existing in (None, "", "\n"):
        text = bench_all.merge_results_md(existing, "| t |")
        assert text.startswith("# Results\n\n" + bench_all.BEGIN) and text.rstrip().endswith(bench_all.END)


def test_a_file_with_one_marker_is_refused_not_overwritten() -> None:
    with pytest.raises(BenchError, match="only one of the bench-all markers"):
        bench_all.merge_results_md("# Results\n" + bench_all.BEGIN + "\nnotes\n", "| t |")


def test_rows_show_spreads_and_pooled_lab_hanger_and_skip_unselected_benchmarks() -> None:
    def run(k: int, reach: int, in_bin: int) -> dict[str, object]:
        return {"seed": k, "arrangement": k, "fruits_ripe_reachable": reach, "picked_ripe_reachable": in_bin,
                "picked": in_bin, "success_rate": in_bin / reach, "mean_cycle_s": 10.0, "unripe_picked": 0,
                "failed_by_reason": {}, "completed": True}

    results = {
        "harvest": {"success_rate": 0.931, "success_rate_per_run": {"min": 0.85, "median": 0.95, "max": 1.0},
                    "mean_cycle_s": 11.2, "unripe_picked": 0, "rtf": {"min": 0.9, "median": 1.0, "max": 1.01}},
        "lab_hanger": {"lab_hanger": [run(0, 4, 3), run(1, 4, 3), run(2, 4, 4), run(3, 4, 4), run(4, 4, 4)]},
    }
    bench_all.derive(results)
    rows = {(r[0], r[1]): r[2] for r in bench_all.table_rows(results, {"citrus": "no report (timeout)"})}
    assert rows[("harvest", "greenhouse success per run (min / median / max)")] == "0.85 / 0.95 / 1"
    assert rows[("harvest", "whole-graph achieved real-time factor (paced at 1.0; median run)")] == "0.9 / 1 / 1.01"
    assert rows[("lab_hanger", "Shi's hanger (Table 5): red fruit picked, 5 arrangements")] == "0.9"
    assert rows[("lab_hanger", "... per arrangement 0-4")] == "0.75, 0.75, 1, 1, 1"
    assert rows[("citrus", "citrus success, fixed camera + stereo, mehta_tsmc (pooled; the default)")] == \
        "failed: no report (timeout)"
    assert not any(bench == "stereo" for bench, _ in rows)  # neither run nor failed: not selected


def test_from_results_writes_only_the_block_into_the_given_file(tmp_path, monkeypatch) -> None:  # noqa: ANN001
    res = tmp_path / "results" / "sim"
    res.mkdir(parents=True)
    (res / "sim.json").write_text(json.dumps({"rtf": 1.33}))
    monkeypatch.setenv("PICKER_ROOT", str(tmp_path))  # the run root whose results/ is read
    md = tmp_path / "RESULTS.md"
    md.write_text("# Results\n\nkept notes\n")
    assert bench_all.main(["--from-results", "--only", "sim", "record", "--out", str(tmp_path / "o"),
                           "--results-md", str(md)]) == 0
    text = md.read_text()
    assert "| sim | simulator real-time factor, every camera rendering | 1.33 |" in text
    assert "| record | recorder lost messages | not run |" in text
    assert text.endswith("kept notes\n")


def test_unknown_benchmark_is_one_line_and_exit_1(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:  # noqa: ANN001
    assert bench_all.main(["--only", "nope", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown benchmark(s) ['nope']" in err[0]
