"""`scripts/bench.sh harvest --seeds N`: pooling of several seeded runs (pure, no graph)."""

from __future__ import annotations

import pytest
from picker_eval.bench.common import BenchError
from picker_eval.bench.harvest import main, pooled


def _run(seed: int, reach: int, in_bin: int, cycle: float | None, **kw: object) -> dict[str, object]:
    return {"seed": seed, "fruits_ripe_reachable": reach, "picked_ripe_reachable": in_bin, "picked": in_bin,
            "success_rate": in_bin / reach if reach else None, "mean_cycle_s": cycle, "unripe_picked": 0,
            "failed_by_reason": {}, "completed": True, **kw}


def test_pooled_success_is_fruit_over_fruit_not_the_mean_of_rates() -> None:
    runs = [_run(0, 17, 17, 10.0), _run(1, 20, 18, 11.0, failed_by_reason={"UNREACHABLE": 1}),
            _run(2, 3, 0, None, failed_by_reason={"UNREACHABLE": 2, "LOST_TARGET": 1})]
    p = pooled(runs)
    assert p["success_rate"] == pytest.approx(35 / 40)  # the mean of the rates would be 0.63
    assert p["mean_cycle_s"] == pytest.approx((17 * 10.0 + 18 * 11.0) / 35)
    assert p["failed_by_reason"] == {"UNREACHABLE": 3, "LOST_TARGET": 1}
    assert p["success_rate_per_run"] == {"min": 0.0, "median": pytest.approx(0.9), "max": 1.0}
    assert p["mean_cycle_s_per_run"] == {"min": 10.0, "median": 10.5, "max": 11.0}
    assert p["seeds"] == [0, 1, 2] and p["runs"] == 3 and p["completed"] is True


def test_pooled_marks_an_incomplete_run_and_refuses_nothing() -> None:
    p = pooled([_run(0, 17, 17, 10.0), _run(1, 20, 5, 12.0, completed=False)])
    assert p["completed"] is False
    with pytest.raises(BenchError, match="no runs"):
        pooled([])


def test_seeds_out_of_range_is_one_line_and_exit_1(capsys: pytest.CaptureFixture[str], tmp_path) -> None:  # noqa: ANN001
    assert main(["--seeds", "0", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--seeds must be in [1, 100]" in err[0]
