"""The client side of a campaign on Dask: start or join a cluster, run the jobs, retry, bound every wait.

- Cluster: an embedded `LocalCluster` (one single-threaded worker process per 2 cores, each offering the
  resource `harvest=1`), or any scheduler given as `tcp://HOST:8786` whose workers were started with
  `dask worker --nworkers 1 --resources harvest=1` in a set-up checkout (docs/CAMPAIGNS.md).
- Every job asks for `harvest=1`, so a worker runs one harvest at a time: the paced graph needs both cores
  of a 2-core machine, and two harvests on one host would slow each other's real-time factor.
- A job that fails (non-zero exit, deadline, its worker lost: `KilledWorker`, a task error) is submitted once
  more, to the workers of other hosts, else the other workers of its host, else any worker (the only one may
  be the failed worker restarted); a second failure is final and recorded with its reason. Bad arguments
  (exit 2) are not retried. A job lost with a worker before it started is not an attempt.
- Bounds: a started job must answer within its deadline plus a margin (else it is given up as lost); jobs
  not started fail when no worker with the resource is connected for `worker_wait_s`; a scheduler that stays
  unreachable for `scheduler_wait_s` ends the campaign (the runs not finished stay unrecorded: --resume).
Progress (done / running / failed, ETA) goes to stderr as jobs start and end.
"""

from __future__ import annotations

import concurrent.futures
import math
import os
import sys
import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .jobs import Job
from .task import CHUNK_BYTES, EVENT_TOPIC, list_files, read_chunk, run_job

RESOURCE = "harvest"
ANSWER_MARGIN_S = 300.0  # beyond a job's own deadline: the runner's stop sequence, result transfer
MAX_REQUEUES = 3  # resubmissions of a job lost with a worker before it started, beyond its attempts


class EngineError(RuntimeError):
    """The cluster cannot be used: no scheduler at the address, or it was lost for too long."""


def default_workers() -> int:
    """Harvests the embedded cluster runs at once: one per 2 cores (the paced graph needs two), at least 1."""
    return max(1, (os.cpu_count() or 2) // 2)


@dataclass
class _Pending:
    job: Job
    attempt: int
    future: Any
    key: str
    deadline_s: float
    submitted: float
    started: float | None = None
    worker: str | None = None
    host: str | None = None
    starts: int = 0
    requeued: int = 0
    restricted: tuple[str, ...] = ()
    history: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Progress:
    total: int
    done: int = 0
    failed: int = 0
    walls: list[float] = field(default_factory=list)
    t0: float = field(default_factory=time.monotonic)
    last: float = 0.0

    def line(self, running: int, workers: int) -> str:
        left = self.total - self.done - self.failed
        eta = "?"
        if self.walls and left:
            per = sum(self.walls) / len(self.walls)
            eta = f"{per * math.ceil(left / max(1, workers)) / 60.0:.0f} min"
        elif not left:
            eta = "0 min"
        return (f"campaign: {self.done + self.failed}/{self.total} done ({self.failed} failed), {running} running "
                f"on {workers} worker(s), ETA {eta}, {time.monotonic() - self.t0:.0f} s so far")


class Engine:
    """A Dask client (and the embedded cluster it started, if any) for one campaign."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None, connect_timeout_s: float = 30.0,
                 worker_wait_s: float = 600.0, scheduler_wait_s: float = 120.0,
                 log: Callable[[str], None] | None = None) -> None:
        if scheduler and workers is not None:
            raise EngineError("--workers sizes the embedded cluster; with --scheduler the cluster's own workers run")
        self.scheduler = scheduler
        self.n_workers = workers if workers is not None else default_workers()
        self.connect_timeout_s = connect_timeout_s
        self.worker_wait_s = worker_wait_s
        self.scheduler_wait_s = scheduler_wait_s
        self.log = log or (lambda s: print(s, file=sys.stderr, flush=True))
        self.cluster: Any = None
        self.client: Any = None
        self._events: list[dict[str, Any]] = []
        self._lock = threading.Lock()
        self._info_pool = concurrent.futures.ThreadPoolExecutor(max_workers=1)

    # -- cluster ------------------------------------------------------------------------------------------
    def __enter__(self) -> Engine:
        import dask
        from distributed import Client, LocalCluster

        try:
            if self.scheduler:
                self.client = Client(self.scheduler, timeout=self.connect_timeout_s)
                self.log(f"campaign: joined the scheduler at {self.scheduler}")
                try:
                    allowed = self.client.run_on_scheduler(_allowed_failures)
                except Exception:  # noqa: BLE001 - a scheduler that refuses run_on_scheduler still works
                    allowed = None
                if allowed:
                    self.log(f"campaign: the scheduler itself reruns a job lost with its worker up to {allowed} "
                             "times (DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES); each rerun counts as an attempt")
            else:
                # A job lost with its worker comes back to this client (one retry, on another worker), not
                # rerun by the scheduler behind its back.
                dask.config.set({"distributed.scheduler.allowed-failures": 0})
                self.cluster = LocalCluster(n_workers=self.n_workers, threads_per_worker=1, processes=True,
                                            resources={RESOURCE: 1}, memory_limit=0, dashboard_address=None)
                self.client = Client(self.cluster, timeout=self.connect_timeout_s)
                self.log(f"campaign: embedded cluster of {self.n_workers} worker(s), one harvest each")
        except OSError as exc:
            self.close()
            raise EngineError(f"cannot reach the Dask scheduler {self.scheduler or '(embedded)'}: {exc}") from exc
        self.client.subscribe_topic(EVENT_TOPIC, self._on_event)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        for obj in (self.client, self.cluster):
            if obj is not None:
                try:
                    obj.close(timeout=30) if obj is self.client else obj.close()
                except Exception:  # noqa: BLE001 - closing a half-dead cluster must not mask the real error
                    pass
        self.client = self.cluster = None
        self._info_pool.shutdown(wait=False, cancel_futures=True)

    def _on_event(self, event: Any) -> None:
        msg = event[1] if isinstance(event, tuple) else event
        if isinstance(msg, dict):
            with self._lock:
                self._events.append(msg)

    def harvest_workers(self) -> dict[str, str] | None:
        """address -> host of the workers offering the resource; None when the scheduler does not answer."""
        fut = self._info_pool.submit(self.client.scheduler_info)
        try:
            info = fut.result(timeout=15.0)
        except Exception:  # noqa: BLE001 - an unreachable scheduler is handled by the caller's bound
            return None
        return {a: str(w.get("host", a)) for a, w in (info.get("workers") or {}).items()
                if (w.get("resources") or {}).get(RESOURCE, 0) >= 1}

    def _on_worker(self, worker: str, fn: Callable[..., Any], *args: Any) -> Any:
        """fn(*args) on `worker`, outside the task queue (the worker's one thread may be running a harvest)."""
        fut = self._info_pool.submit(self.client.run, fn, *args, workers=[worker], on_error="raise")
        return fut.result(timeout=120.0)[worker]

    def fetch_dir(self, worker: str | None, path: str, dest: Path) -> dict[str, Any]:
        """Copy directory `path` from `worker` into `dest` in chunks; {"collected": str(dest)} or the error."""
        if not worker:
            return {"collected": None, "collect_error": "unknown worker"}
        try:
            for rel, size in self._on_worker(worker, list_files, path):
                target = dest / rel
                target.parent.mkdir(parents=True, exist_ok=True)
                with open(target, "wb") as f:
                    for off in range(0, max(size, 1), CHUNK_BYTES):
                        f.write(self._on_worker(worker, read_chunk, str(Path(path) / rel), off))
        except Exception as exc:  # noqa: BLE001 - a bag that cannot be copied stays on the worker, recorded
            return {"collected": None, "collect_error": f"{type(exc).__name__}: {exc}"}
        return {"collected": str(dest)}

    # -- jobs ---------------------------------------------------------------------------------------------
    def _submit(self, job: Job, attempt: int, payload: dict[str, Any], restrict: list[str],
                task: Callable[[dict[str, Any]], dict[str, Any]]) -> _Pending:
        key = f"campaign-{payload['campaign']}-{job.run_id}-a{attempt}-{uuid.uuid4().hex[:8]}"
        payload = dict(payload, key_token=key)
        # Strict, not loose: a loose restriction whose workers are gone can leave a job waiting for ever, and its
        # fallback may pick a worker without the resource. A retry whose workers are gone is resubmitted free.
        extra: dict[str, Any] = {"workers": restrict, "allow_other_workers": False} if restrict else {}
        fut = self.client.submit(task, payload, key=key, resources={RESOURCE: 1}, pure=False, retries=0,
                                 priority=-job.order, **extra)
        return _Pending(job, attempt, fut, key, float(payload["deadline_s"]), time.monotonic(),
                        restricted=tuple(restrict))

    @staticmethod
    def elsewhere(workers: dict[str, str], worker: str | None, host: str | None) -> list[str]:
        """Where a retry goes: workers on other hosts, else other workers of the same host, else anywhere ([])."""
        other_hosts = sorted(a for a, h in workers.items() if host and h != host and a != worker)
        if other_hosts:
            return other_hosts
        return sorted(a for a in workers if a != worker)

    def run(self, jobs: list[Job], payload_of: Callable[[Job, int], dict[str, Any]], retries: int,
            on_result: Callable[[Job, dict[str, Any], list[dict[str, Any]]], None],
            task: Callable[[dict[str, Any]], dict[str, Any]] = run_job) -> Progress:
        """Run `jobs` with `task(payload)` on the workers (task.run_job; tests give a stand-in);
        `on_result(job, result, attempts)` is called once per job as it finishes for good (ok, or failed after
        its retry), with the list of its attempts (worker, host, status, reason)."""
        progress = Progress(total=len(jobs))
        workers = self.harvest_workers() or {}
        pending: dict[str, _Pending] = {}
        for job in jobs:
            p = self._submit(job, 1, payload_of(job, 1), [], task)
            pending[p.key] = p
        no_worker_since: float | None = None
        unreachable_since: float | None = None
        last_check = 0.0
        while pending:
            now = time.monotonic()
            self._drain_events(pending, now)
            if now - last_check > 5.0:
                last_check = now
                seen = self.harvest_workers()
                if seen is None:
                    unreachable_since = unreachable_since or now
                    if now - unreachable_since > self.scheduler_wait_s:
                        raise EngineError(f"the scheduler did not answer for {self.scheduler_wait_s:.0f} s; "
                                          f"{len(pending)} run(s) unfinished (--resume runs them later)")
                else:
                    unreachable_since = None
                    workers = seen
                    no_worker_since = None if workers else (no_worker_since or now)
                    for key in [k for k, p in pending.items() if p.restricted and p.started is None
                                and not set(p.restricted) & set(workers)]:
                        p = pending.pop(key)  # the workers its retry was meant for are gone: anywhere now
                        p.future.cancel()
                        q = self._submit(p.job, p.attempt, payload_of(p.job, p.attempt), [], task)
                        q.history, q.requeued = p.history, p.requeued
                        pending[q.key] = q
            for key in list(pending):
                p = pending[key]
                failure = self._check(p, now)
                if failure is None:
                    continue
                del pending[key]
                if failure.get("status") == "ok":
                    self._finish(p, failure, progress, on_result)
                    continue
                if failure.get("lost") and p.started is None and p.requeued < MAX_REQUEUES:
                    # Queued on a worker that died before it started the job (the scheduler hands a worker
                    # more jobs than its resource runs at once): not an attempt, submit it again. Bounded: a
                    # job that kills its worker before its start event gets out is counted after that.
                    q = self._submit(p.job, p.attempt, payload_of(p.job, p.attempt), list(p.restricted), task)
                    q.history, q.requeued = p.history, p.requeued + 1
                    pending[q.key] = q
                    continue
                p.history.append(self._attempt(p, failure))
                used = len(p.history)
                if used <= retries and failure.get("retryable", True):
                    workers = self.harvest_workers() or workers
                    where = self.elsewhere(workers, p.worker or failure.get("worker"), p.host or failure.get("host"))
                    self.log(f"campaign: {p.job.run_id} failed on {p.host or p.worker or '?'} "
                             f"({failure.get('reason')}); retrying on " + (", ".join(where) or "any worker"))
                    q = self._submit(p.job, used + 1, payload_of(p.job, used + 1), where, task)
                    q.history, q.requeued = p.history, p.requeued
                    pending[q.key] = q
                else:
                    self._finish(p, failure, progress, on_result)
            if no_worker_since is not None and now - no_worker_since > self.worker_wait_s:
                for key in [k for k, p in pending.items() if p.started is None]:
                    p = pending.pop(key)
                    p.future.cancel()
                    failure = {"status": "failed", "kind": p.job.kind, "run_id": p.job.run_id,
                               "reason": f"no worker with resource {RESOURCE}=1 for {self.worker_wait_s:.0f} s"}
                    p.history.append(self._attempt(p, failure))
                    self._finish(p, failure, progress, on_result)
            if now - progress.last > 30.0 or not pending:
                progress.last = now
                self.log(progress.line(sum(1 for p in pending.values() if p.started is not None), len(workers)))
            if pending:
                time.sleep(0.5)
        return progress

    def _drain_events(self, pending: dict[str, _Pending], now: float) -> None:
        with self._lock:
            events, self._events = self._events, []
        for ev in events:
            p = pending.get(str(ev.get("key")))
            if p is None or ev.get("event") != "start":
                continue
            if p.starts and ev.get("worker") != p.worker:  # the scheduler reran it after losing the worker
                p.history.append({"worker": p.worker, "host": p.host, "status": "lost",
                                  "reason": "worker lost; the scheduler reran the job", "wall_s": None})
            p.starts += 1
            p.started, p.worker, p.host = now, str(ev.get("worker")), str(ev.get("host"))
            self.log(f"campaign: {p.job.run_id} started on {p.host} ({p.worker}), attempt {len(p.history) + 1}")

    def _check(self, p: _Pending, now: float) -> dict[str, Any] | None:
        """The job's result if its future is done (a failure dict for errors), a failure if it overran its
        answer bound, else None."""
        fut = p.future
        if fut.done():
            base = {"kind": p.job.kind, "run_id": p.job.run_id, "status": "failed", "worker": p.worker,
                    "host": p.host}
            if fut.status == "finished":
                try:
                    return dict(fut.result(timeout=30))
                except Exception as exc:  # noqa: BLE001 - a result that cannot be fetched is a lost run
                    return dict(base, reason=f"result lost: {type(exc).__name__}: {exc}")
            if fut.status == "cancelled":
                return dict(base, reason="cancelled by the scheduler")
            err: BaseException | None
            try:
                err = fut.exception(timeout=30)
            except Exception as e:  # noqa: BLE001 - the error of the error: report it as the reason
                err = e
            if type(err).__name__ == "KilledWorker":
                return dict(base, lost=True, reason=f"worker lost while running it ({p.worker or 'unknown worker'})")
            return dict(base, reason=f"task error: {type(err).__name__}: {str(err)[:300]}")
        if p.started is not None and now - p.started > p.deadline_s + ANSWER_MARGIN_S:
            fut.cancel()
            return {"kind": p.job.kind, "run_id": p.job.run_id, "status": "failed", "worker": p.worker,
                    "host": p.host, "reason": f"no answer within {p.deadline_s + ANSWER_MARGIN_S:.0f} s of its start"}
        return None

    @staticmethod
    def _attempt(p: _Pending, res: dict[str, Any]) -> dict[str, Any]:
        return {"worker": res.get("worker") or p.worker, "host": res.get("host") or p.host,
                "status": res.get("status"), "reason": res.get("reason"), "wall_s": res.get("wall_s"),
                "harvest_run": res.get("harvest_run")}

    def _finish(self, p: _Pending, res: dict[str, Any], progress: Progress,
                on_result: Callable[[Job, dict[str, Any], list[dict[str, Any]]], None]) -> None:
        attempts = [*p.history] if res.get("status") != "ok" else [*p.history, self._attempt(p, res)]
        if res.get("status") == "ok":
            progress.done += 1
            if res.get("wall_s"):
                progress.walls.append(float(res["wall_s"]))
        else:
            progress.failed += 1
        on_result(p.job, res, attempts)


def _allowed_failures(dask_scheduler: Any) -> int | None:
    """Runs on the scheduler: how often it reruns a task whose worker died (read only)."""
    return getattr(dask_scheduler, "allowed_failures", None)
