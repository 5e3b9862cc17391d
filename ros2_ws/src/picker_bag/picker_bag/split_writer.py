"""A bag written in splits by size or duration (`ros2 bag record -b/--max-bag-size`, `-d/--max-bag-duration`).

`SplitWriter` has BagWriter's interface (the recorder's writer thread drives it the same way) and writes
NAME.mcap, then NAME_1.mcap, NAME_2.mcap, ... into one bag directory: before a message is written, the
current split is closed (complete: summary and footer) and the next one opened with every topic added
again when the split's file has reached `max_bytes` or the message is `max_duration_ns` or more after the
split's first message. Sizes are those of the chunks on disk (a chunk closes at 1 MiB or `chunk_max_age_s`),
so a split can exceed the limit by about one chunk, as rosbag2's own size splitting overshoots by its cache.
At the end one metadata.yaml lists every split (picker_bag.splits.write_metadata, rosbag2's layout), so
rosbags, `ros2 bag info`, the player and picker_eval read the run as one bag (tests/unit/test_bag_split_writer.py).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path

from picker_bag.splits import write_metadata
from picker_bag.types import TypeRegistry
from picker_bag.writer import BagSummary, BagWriter, TopicSpec, WriterOptions


class SplitWriter:
    """BagWriter that starts a new split of the same bag at a size or a message-time span. Not thread-safe."""

    def __init__(self, path: Path | str, registry: TypeRegistry, options: WriterOptions | None = None,
                 max_bytes: int = 0, max_duration_ns: int = 0) -> None:
        if max_bytes < 0 or max_duration_ns < 0:
            raise ValueError("split limits must be >= 0 (0 = no limit)")
        self.path = Path(path)
        self._registry = registry
        self._options = options or WriterOptions()
        self._first_index = self._options.split_index
        self._max_bytes, self._max_duration_ns = max_bytes, max_duration_ns
        self._writer = BagWriter(self.path, registry, self._options)
        self._specs: dict[str, TopicSpec] = {}
        self._summaries: list[BagSummary] = []
        self._split_start_ns: int | None = None
        self.on_stop: Callable[[str], None] | None = None

    @property
    def split_index(self) -> int:
        """The split being written."""
        return self._options.split_index

    @property
    def stopped_reason(self) -> str | None:
        return self._writer.stopped_reason

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(self._specs)

    def open(self) -> None:
        self._writer.on_stop = self._stopped
        self._writer.open()

    def _stopped(self, reason: str) -> None:
        if self.on_stop is not None:
            self.on_stop(reason)

    def add_topic(self, spec: TopicSpec) -> bool:
        self._specs.setdefault(spec.name, spec)
        return self._writer.add_topic(spec)

    def _full(self, timestamp_ns: int) -> bool:
        if self._split_start_ns is None:
            return False
        if self._max_duration_ns and timestamp_ns - self._split_start_ns >= self._max_duration_ns:
            return True
        return bool(self._max_bytes) and self._writer.bytes_on_disk >= self._max_bytes

    def _next_split(self) -> None:
        self._summaries.append(self._writer.close())
        self._options = dataclasses.replace(self._options, split_index=self._options.split_index + 1,
                                            overwrite=False)
        self._writer = BagWriter(self.path, self._registry, self._options)
        self._writer.on_stop = self._stopped
        self._writer.open()
        for spec in self._specs.values():
            self._writer.add_topic(spec)
        self._split_start_ns = None

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> bool:
        if self._writer.stopped_reason is None and self._full(int(timestamp_ns)):
            self._next_split()
        if self._split_start_ns is None:
            self._split_start_ns = int(timestamp_ns)
        return self._writer.write(topic, timestamp_ns, data)

    def tick(self) -> None:
        self._writer.tick()

    def close(self) -> BagSummary:
        """Close the current split; with more than one, metadata.yaml is rewritten over all of them."""
        self._summaries.append(self._writer.close())
        if self._options.split_index > self._first_index:
            last = self._summaries[-1]
            stopped = {"complete": "false", "stopped_reason": last.stopped_reason} if last.stopped_reason else None
            write_metadata(self.path, stopped)
        counts: dict[str, int] = {}
        for s in self._summaries:
            for topic, n in s.messages_per_topic.items():
                counts[topic] = counts.get(topic, 0) + n
        starts = [s.start_ns for s in self._summaries if s.end_ns]
        return BagSummary(path=self.path, messages_per_topic=counts,
                          bytes_on_disk=sum(s.bytes_on_disk for s in self._summaries),
                          chunks=sum(s.chunks for s in self._summaries),
                          stopped_reason=self._summaries[-1].stopped_reason,
                          start_ns=min(starts) if starts else 0,
                          end_ns=max((s.end_ns for s in self._summaries), default=0))

    def abort(self) -> None:
        self._writer.abort()
