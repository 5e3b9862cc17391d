"""The results store of a campaign: campaigns/NAME/results.jsonl, one line per finished run, written as runs end.

Layout of campaigns/NAME/:
- results.jsonl: one JSON record per run (`run_id` unique in the file), appended and fsynced when the run
  ends, so an interrupted campaign loses at most the runs that were still going;
- runs/RUN/metrics.json, runs/RUN/summary.json: the run's own report figures and run summary as the worker
  returned them (the record points at them); runs/RUN/bag/ when bags are collected;
- summary.json, summary.md, campaign.png: the tables and the plot (picker_eval.campaign.tables / plot).
One client at a time: the store holds an exclusive lock on campaigns/NAME/.lock while it is open.
"""

from __future__ import annotations

import fcntl
import json
import os
from pathlib import Path
from typing import IO, Any

from .spec import slug


class StoreError(RuntimeError):
    """The store cannot be used as asked (another client holds it, or it holds other results)."""


class Store:
    def __init__(self, directory: Path) -> None:
        self.dir = directory
        self.path = directory / "results.jsonl"
        self._lock: IO[str] | None = None

    def __enter__(self) -> Store:
        self.dir.mkdir(parents=True, exist_ok=True)
        f = open(self.dir / ".lock", "a+")  # noqa: SIM115 - held while the store is open
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            f.close()
            raise StoreError(f"{self.dir} is in use by another campaign client") from exc
        self._lock = f
        return self

    def __exit__(self, *exc: object) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def records(self) -> list[dict[str, Any]]:
        """Every record in file order (a torn last line, from a client killed mid-write, is skipped)."""
        if not self.path.is_file():
            return []
        out = []
        for line in self.path.read_text().splitlines():
            line = line.strip()
            if not line:
                continue
            try:
                out.append(json.loads(line))
            except ValueError:
                continue
        return out

    def append(self, record: dict[str, Any]) -> None:
        """Add one finished run (its run_id must not be in the file yet)."""
        if any(r.get("run_id") == record["run_id"] for r in self.records()):
            raise StoreError(f"run {record['run_id']} is already in {self.path}")
        with open(self.path, "a") as f:
            f.write(json.dumps(record, sort_keys=True) + "\n")
            f.flush()
            os.fsync(f.fileno())

    def drop(self, run_ids: set[str]) -> list[dict[str, Any]]:
        """Remove the records of `run_ids` (atomically: a new file renamed over the old); returns them."""
        keep: list[dict[str, Any]] = []
        gone: list[dict[str, Any]] = []
        for r in self.records():
            (gone if r.get("run_id") in run_ids else keep).append(r)
        if gone:
            tmp = self.path.with_suffix(".jsonl.tmp")
            tmp.write_text("".join(json.dumps(r, sort_keys=True) + "\n" for r in keep))
            os.replace(tmp, self.path)
        return gone

    def run_dir(self, run_id: str) -> Path:
        return self.dir / "runs" / slug(run_id.replace("/", "_"))

    def write_json(self, run_id: str, name: str, doc: Any) -> str:
        """runs/RUN/NAME written; returns its path relative to the campaign directory."""
        d = self.run_dir(run_id)
        d.mkdir(parents=True, exist_ok=True)
        (d / name).write_text(json.dumps(doc, indent=1) + "\n")
        return str((d / name).relative_to(self.dir))

    def read_json(self, rel: str | None) -> Any:
        if not rel:
            return None
        try:
            return json.loads((self.dir / rel).read_text())
        except (OSError, ValueError):
            return None


def plan_resume(records: list[dict[str, Any]], wanted: dict[str, dict[str, Any]], resume: bool
                ) -> tuple[set[str], set[str]]:
    """(run ids done, run ids to drop and rerun) for the jobs `wanted` (run_id -> settings).

    Without `resume` the store must hold nothing of these jobs. With it, a run recorded as ok is done; one
    recorded as failed is rerun (its record is dropped first, so the file keeps each run once). A recorded
    run whose settings differ from the spec's is an error: the spec changed under the campaign's name."""
    by_id = {r["run_id"]: r for r in records if "run_id" in r}
    clash = [rid for rid in wanted if rid in by_id]
    if clash and not resume:
        raise StoreError(f"the campaign already has results for {len(clash)} of its runs (e.g. {clash[0]}): "
                         "--resume to continue it, or --name NAME for a new campaign")
    done: set[str] = set()
    rerun: set[str] = set()
    for rid in clash:
        r = by_id[rid]
        if r.get("settings") != wanted[rid]:
            raise StoreError(f"run {rid} was recorded with other settings ({r.get('settings')} vs "
                             f"{wanted[rid]}): the spec changed; use --name NAME for a new campaign")
        (done if r.get("status") == "ok" else rerun).add(rid)
    return done, rerun
