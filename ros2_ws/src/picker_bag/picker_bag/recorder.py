"""The recorder's core without rclpy: topic selection, a writer thread, counts.

Subscription callbacks only append (topic, receive time, CDR bytes) to a queue (no copy, no lock held
while writing); one writer thread compresses and writes chunks, so a slow disk never blocks the DDS
reader threads. `stop()` drains the queue before the bag is closed: what was received is written.
"""

from __future__ import annotations

import queue
import re
import shutil
import threading
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import cast

from .split_writer import SplitWriter
from .writer import BagSummary, BagWriter, TopicSpec

# Writer thread wakes at least this often to close chunks older than their maximum age.
_IDLE_TICK_S = 0.1
_STOP = object()


class RecorderError(RuntimeError):
    """The recorder cannot start or finish (e.g. its writer thread failed)."""


@dataclass(frozen=True)
class TopicSelection:
    """Which topics to record: all (optionally minus an exclude regex) or an explicit list."""

    all_topics: bool = True
    topics: tuple[str, ...] = ()
    exclude_regex: str | None = None

    def __post_init__(self) -> None:
        if not self.all_topics and not self.topics:
            raise ValueError("give --all or at least one topic to record")
        if self.exclude_regex is not None:
            try:
                re.compile(self.exclude_regex)
            except re.error as exc:
                raise ValueError(f"invalid --exclude regex {self.exclude_regex!r}: {exc}") from None

    def wants(self, topic: str) -> bool:
        if self.exclude_regex is not None and re.search(self.exclude_regex, topic):
            return False
        return self.all_topics or topic in self.topics


@dataclass
class RecorderStats:
    received: dict[str, int] = field(default_factory=lambda: defaultdict(int))
    received_bytes: int = 0
    max_backlog_bytes: int = 0
    dropped_after_stop: int = 0


class RecorderCore:
    """Queue + writer thread around a BagWriter. `submit` is safe from any thread."""

    def __init__(self, writer: BagWriter | SplitWriter, on_error: Callable[[str], None] | None = None) -> None:
        self._writer = writer
        self._queue: queue.SimpleQueue[object] = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._run, name="bag-writer", daemon=True)
        self._lock = threading.Lock()
        self._backlog = 0
        self._error: BaseException | None = None
        self._on_error = on_error
        self._stopping = False
        self.stats = RecorderStats()

    @property
    def stopped_reason(self) -> str | None:
        return self._writer.stopped_reason

    @property
    def backlog_bytes(self) -> int:
        return self._backlog

    def start(self) -> None:
        self._writer.open()
        self._thread.start()

    def add_topic(self, spec: TopicSpec) -> None:
        self._queue.put(spec)

    def submit(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        """Hand one received message to the writer thread (never blocks)."""
        n = len(data)
        with self._lock:
            if self._stopping:
                self.stats.dropped_after_stop += 1
                return
            self.stats.received[topic] += 1
            self.stats.received_bytes += n
            self._backlog += n
            if self._backlog > self.stats.max_backlog_bytes:
                self.stats.max_backlog_bytes = self._backlog
        self._queue.put((topic, timestamp_ns, data))

    def _run(self) -> None:
        writer = self._writer
        try:
            while True:
                try:
                    item = self._queue.get(timeout=_IDLE_TICK_S)
                except queue.Empty:
                    writer.tick()
                    continue
                if item is _STOP:
                    return
                if isinstance(item, TopicSpec):
                    writer.add_topic(item)
                    continue
                topic, t_ns, data = cast("tuple[str, int, bytes]", item)
                with self._lock:
                    self._backlog -= len(data)
                writer.write(topic, t_ns, data)
        except BaseException as exc:  # noqa: BLE001 - reported to the node, which shuts down
            self._error = exc
            if self._on_error is not None:
                self._on_error(f"bag writer failed: {exc}")

    def stop(self, timeout_s: float = 60.0) -> BagSummary:
        """Drain everything received so far, then close the bag (summary, footer, metadata.yaml)."""
        with self._lock:
            self._stopping = True
        self._queue.put(_STOP)
        self._thread.join(timeout=timeout_s)
        if self._thread.is_alive():
            raise RecorderError(f"writer thread did not drain within {timeout_s} s; bag left unclosed")
        if self._error is not None:
            try:
                self._writer.abort()
            finally:
                raise RecorderError(f"bag writer failed: {self._error}") from self._error
        return self._writer.close()


def missing_counts(
    published: dict[str, int], recorded: dict[str, int], topics: Iterable[str]
) -> dict[str, int]:
    """Per-topic `published - recorded` for the given topics (positive = lost)."""
    return {t: published.get(t, 0) - recorded.get(t, 0) for t in topics}


# /diagnostics warns when the disk holding the bag has less than this left (bytes).
LOW_DISK_BYTES = 512 * 1024 * 1024


def disk_use(path: Path, core: RecorderCore) -> tuple[int, str, dict[str, object]]:
    """The recorder's /diagnostics report: (level 0 OK / 1 WARN / 2 ERROR, message, values) with the bag's
    size on disk, the free space left on its file system, what was received and the writer's backlog."""
    size = sum(f.stat().st_size for f in path.glob("*") if f.is_file()) if path.is_dir() else 0
    probe = path if path.exists() else path.parent
    free = shutil.disk_usage(probe if probe.exists() else Path.cwd()).free
    received = sum(core.stats.received.values())
    values: dict[str, object] = {"bag": str(path), "bag_bytes": size, "free_bytes": free, "messages": received,
                                 "backlog_bytes": core.backlog_bytes, "max_backlog_bytes": core.stats.max_backlog_bytes}
    if core.stopped_reason is not None:
        return 2, f"stopped: {core.stopped_reason}", values
    level = 1 if free < LOW_DISK_BYTES else 0
    return level, f"{size / 1048576:.1f} MiB recorded, {free / 1073741824:.1f} GiB free", values
