"""The campaign results store: one line per run, appended as runs end, resumable, one client at a time."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from picker_eval.campaign.store import Store, StoreError, plan_resume


def _rec(run_id: str, status: str = "ok", **kw: object) -> dict[str, object]:
    return {"run_id": run_id, "status": status, "settings": {"controller": "shi_p"}, **kw}


def test_records_are_appended_in_order_and_a_torn_last_line_is_skipped(tmp_path: Path) -> None:
    with Store(tmp_path / "c") as st:
        st.append(_rec("a/s1"))
        st.append(_rec("a/s2", "failed", reason="exit 1"))
        with open(st.path, "a") as f:
            f.write('{"run_id": "a/s3", "sta')  # a client killed in the middle of a write
        assert [r["run_id"] for r in st.records()] == ["a/s1", "a/s2"]
        with pytest.raises(StoreError, match="a/s1 is already in"):
            st.append(_rec("a/s1"))


def test_drop_rewrites_the_file_without_the_dropped_runs(tmp_path: Path) -> None:
    with Store(tmp_path / "c") as st:
        for i in range(3):
            st.append(_rec(f"a/s{i}"))
        gone = st.drop({"a/s1"})
        assert [r["run_id"] for r in gone] == ["a/s1"]
        lines = st.path.read_text().splitlines()
        assert [json.loads(x)["run_id"] for x in lines] == ["a/s0", "a/s2"]
        assert not list(st.dir.glob("*.tmp"))


def test_a_second_client_on_the_same_campaign_is_refused(tmp_path: Path) -> None:
    with Store(tmp_path / "c"):
        with pytest.raises(StoreError, match="in use by another campaign client"):
            Store(tmp_path / "c").__enter__()
    with Store(tmp_path / "c"):  # released on exit
        pass


def test_run_files_live_under_runs(tmp_path: Path) -> None:
    with Store(tmp_path / "c") as st:
        rel = st.write_json("controller-shi_p/s7", "metrics.json", {"harvest": {"picked": 3}})
        assert rel == "runs/controller-shi_p_s7/metrics.json"
        assert st.read_json(rel) == {"harvest": {"picked": 3}}
        assert st.read_json("runs/none/metrics.json") is None


def test_resume_skips_completed_runs_and_reruns_failed_ones() -> None:
    records = [_rec("a/s1"), _rec("a/s2", "failed")]
    wanted = {"a/s1": {"controller": "shi_p"}, "a/s2": {"controller": "shi_p"}, "a/s3": {"controller": "shi_p"}}
    assert plan_resume(records, wanted, resume=True) == ({"a/s1"}, {"a/s2"})
    with pytest.raises(StoreError, match="--resume to continue it"):
        plan_resume(records, wanted, resume=False)
    assert plan_resume([], wanted, resume=False) == (set(), set())
    with pytest.raises(StoreError, match="recorded with other settings"):
        plan_resume(records, {"a/s1": {"controller": "mehta_tsmc"}}, resume=True)
