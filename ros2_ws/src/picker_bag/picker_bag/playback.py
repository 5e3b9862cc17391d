"""Playback planning without rclpy: which messages, in what order, at what wall time.

`PlaybackClock` maps bag time (recorded log time, ns) to wall time (monotonic ns) at a rate, and can be
paused, stepped and re-anchored. `plan_topics` selects topics and resolves the clock policy: when the
bag holds a recorded `/clock` (a simulator's), that is replayed as is, so header stamps and `/clock`
stay in the same (sim) time base; otherwise the player synthesises `/clock` from the log time.
`latched_prelude` gives the transient-local messages (e.g. `/tf_static`) recorded before `--start`, which
the player publishes first so late starts still have the static transforms.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

from .qos import QosSpec, player_offer
from .reader import BagInfo

T = TypeVar("T")
CLOCK_TOPIC = "/clock"
CLOCK_TYPE = "rosgraph_msgs/msg/Clock"


class PlaybackError(ValueError):
    """Bad playback options for this bag (unknown topic, start beyond the end, bad rate)."""


@dataclass(frozen=True)
class PlaybackOptions:
    rate: float = 1.0
    loop: bool = False
    topics: tuple[str, ...] | None = None
    start_offset_s: float = 0.0
    clock_rate_hz: float = 100.0
    publish_clock: bool = True
    step: bool = False

    def __post_init__(self) -> None:
        if not self.rate > 0.0:
            raise PlaybackError(f"--rate must be > 0, got {self.rate}")
        if self.start_offset_s < 0.0:
            raise PlaybackError(f"--start must be >= 0 s, got {self.start_offset_s}")
        if not self.clock_rate_hz > 0.0:
            raise PlaybackError(f"clock rate must be > 0 Hz, got {self.clock_rate_hz}")


@dataclass(frozen=True)
class TopicPlan:
    name: str
    msgtype: str
    qos: QosSpec
    count: int


@dataclass(frozen=True)
class PlaybackPlan:
    topics: tuple[TopicPlan, ...]
    start_ns: int
    end_ns: int
    # True: /clock comes from the bag; False: synthesised from log time (if publish_clock).
    recorded_clock: bool
    latched_topics: tuple[str, ...]

    @property
    def topic_names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.topics)


def plan_topics(info: BagInfo, options: PlaybackOptions) -> PlaybackPlan:
    """Select topics (unknown names are an error naming what the bag has) and resolve the clock policy."""
    available = {t.name: t for t in info.topics}
    if options.topics is not None:
        unknown = [t for t in options.topics if t not in available]
        if unknown:
            raise PlaybackError(
                f"topic(s) {', '.join(unknown)} not in {info.path}; it has: {', '.join(sorted(available))}"
            )
        names = list(options.topics)
    else:
        names = list(available)
    recorded_clock = (
        CLOCK_TOPIC in available
        and available[CLOCK_TOPIC].count > 0
        and (options.topics is None or CLOCK_TOPIC in options.topics)
    )
    if not options.publish_clock and options.topics is None and CLOCK_TOPIC in names:
        names.remove(CLOCK_TOPIC)
        recorded_clock = False
    start = info.start_ns + int(round(options.start_offset_s * 1e9))
    if info.message_count and start > info.end_ns:
        raise PlaybackError(
            f"--start {options.start_offset_s:.3f} s is past the end of {info.path} "
            f"({info.duration_ns / 1e9:.3f} s long)"
        )
    plans = tuple(
        TopicPlan(n, available[n].msgtype, player_offer(available[n].offered_qos), available[n].count)
        for n in names
    )
    latched = tuple(p.name for p in plans if p.qos.transient_local)
    return PlaybackPlan(plans, start, info.end_ns, recorded_clock, latched)


class PlaybackClock:
    """Bag time <-> wall time at `rate`, with pause/step. `now_ns` is a monotonic clock."""

    def __init__(self, rate: float, now_ns: Callable[[], int]) -> None:
        if not rate > 0.0:
            raise PlaybackError(f"rate must be > 0, got {rate}")
        self._rate = rate
        self._now = now_ns
        self._bag_anchor = 0
        self._wall_anchor = now_ns()
        self._paused_at_bag: int | None = None

    @property
    def paused(self) -> bool:
        return self._paused_at_bag is not None

    def anchor(self, bag_ns: int) -> None:
        """Bag time `bag_ns` happens now."""
        self._bag_anchor = bag_ns
        self._wall_anchor = self._now()
        if self._paused_at_bag is not None:
            self._paused_at_bag = bag_ns

    def due_wall_ns(self, bag_ns: int) -> int:
        return self._wall_anchor + int((bag_ns - self._bag_anchor) / self._rate)

    def bag_now_ns(self) -> int:
        if self._paused_at_bag is not None:
            return self._paused_at_bag
        return self._bag_anchor + int((self._now() - self._wall_anchor) * self._rate)

    def pause(self) -> None:
        if self._paused_at_bag is None:
            self._paused_at_bag = self.bag_now_ns()

    def resume(self) -> None:
        if self._paused_at_bag is not None:
            bag = self._paused_at_bag
            self._paused_at_bag = None
            self.anchor(bag)


def latched_prelude(
    messages: Sequence[tuple[str, str, int, bytes]], latched_topics: Sequence[str], start_ns: int
) -> list[tuple[str, str, int, bytes]]:
    """Last message per latched topic recorded before `start_ns` (what a transient-local reader would get)."""
    last: dict[str, tuple[str, str, int, bytes]] = {}
    wanted = set(latched_topics)
    for m in messages:
        if m[2] >= start_ns:
            break
        if m[0] in wanted:
            last[m[0]] = m
    return sorted(last.values(), key=lambda m: m[2])


class Prefetch(Generic[T]):
    """Iterate `source` in a reader thread, up to `depth` items ahead, so that the publishing loop never
    waits for a chunk to be read and decompressed. Exceptions of the source re-raise in the consumer."""

    _END = object()

    def __init__(self, source: Iterable[T], depth: int = 128) -> None:
        self._queue: queue.Queue[object] = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(source,), name="bag-prefetch", daemon=True)
        self._thread.start()

    def _run(self, source: Iterable[T]) -> None:
        try:
            for item in source:
                while not self._stop.is_set():
                    try:
                        self._queue.put(item, timeout=0.1)
                        break
                    except queue.Full:
                        continue
                if self._stop.is_set():
                    return
            self._put_final(self._END)
        except BaseException as exc:  # noqa: BLE001 - handed to the consumer
            self._put_final(exc)

    def _put_final(self, item: object) -> None:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return
            except queue.Full:
                continue

    def __iter__(self) -> Iterator[T]:
        while True:
            item = self._queue.get()
            if item is self._END:
                return
            if isinstance(item, BaseException):
                raise item
            yield item  # type: ignore[misc]

    def close(self) -> None:
        self._stop.set()
