"""What the recorder and player nodes accept: their ROS parameters (one dataclass each, declared by the
nodes) and the `ros2 bag record` / `ros2 bag play` style command line, turned into parameter overrides.

No rclpy: an override is a (name, value) pair; the nodes wrap them into rclpy Parameters. Command-line
options win over nothing but the defaults (they are passed as overrides, like `-p`).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from picker_core.params import param

Override = tuple[str, Any]


@dataclass(frozen=True)
class RecorderParams:
    output: str = field(
        default="",
        metadata=param("bag directory to create (default bags/rosbag2_<date-time> under the working directory)"),
    )
    all_topics: bool = field(default=True, metadata=param("record every topic (minus `exclude`)"))
    topics: str = field(
        default="", metadata=param("comma-separated topics to record when all_topics is false")
    )
    exclude: str = field(default="", metadata=param("regex of topics not to record (empty: none)"))
    overwrite: bool = field(default=False, metadata=param("replace an existing bag directory"))
    resume_split: bool = field(default=False, metadata=param(
        "when `output` is a bag already (a recorder started again for the same run), repair its interrupted "
        "splits and record the next split of it (NAME_k.mcap); at the end metadata.yaml lists every split"))
    discovery_period_s: float = field(
        default=0.25, metadata=param("graph polling period for new topics (s)", range=(0.02, 10.0))
    )
    chunk_max_age_s: float = field(
        default=1.0,
        metadata=param("close a chunk after this long (bounds the loss on SIGKILL, s)", range=(0.05, 60.0)),
    )
    zstd_level: int = field(default=1, metadata=param("zstd level of the chunks", range=(1, 19)))
    max_bag_mb: float = field(
        default=0.0,
        metadata=param(
            "stop (validly) when the .mcap reaches this size, 0 = no limit (MiB)", range=(0.0, 1e7)
        ),
    )
    split_max_bytes: int = field(default=0, metadata=param(
        "start the next split (NAME_k.mcap, one metadata.yaml over all) once a split's .mcap reaches this "
        "size, 0 = no size splitting (bytes; `ros2 bag record -b`)", range=(0, 2**62)))
    split_max_duration_s: float = field(default=0.0, metadata=param(
        "start the next split once a message is this long after its split's first, 0 = no duration "
        "splitting (s; `ros2 bag record -d`)", range=(0.0, 1e9)))
    stats_file: str = field(
        default="", metadata=param("write per-topic received/recorded counts here at exit (JSON)")
    )


@dataclass(frozen=True)
class PlayerParams:
    bag: str = field(default="", metadata=param("bag directory to replay"))
    rate: float = field(default=1.0, metadata=param("playback rate factor", range=(0.01, 100.0)))
    loop: bool = field(default=False, metadata=param("replay again and again until stopped"))
    topics: str = field(default="", metadata=param("comma-separated topics to replay (empty: all)"))
    start_s: float = field(
        default=0.0, metadata=param("skip this many seconds of the bag (s)", range=(0.0, 1e9))
    )
    delay_s: float = field(
        default=0.0, metadata=param("wait before the first message, for discovery (s)", range=(0.0, 3600.0))
    )
    wait_for: str = field(
        default="",
        metadata=param("comma-separated replayed topics that must have a matched subscriber before playing"),
    )
    wait_timeout_s: float = field(
        default=30.0,
        metadata=param("give up waiting for `wait_for` subscribers after this long, then play (s)",
                       range=(0.0, 3600.0)),
    )
    clock: bool = field(default=True, metadata=param("publish /clock (recorded or synthesised)"))
    clock_rate_hz: float = field(
        default=100.0, metadata=param("synthesised /clock rate (Hz)", range=(1.0, 1000.0))
    )
    step: bool = field(default=False, metadata=param("start paused; step with Enter or ~/step"))
    exit_when_done: bool = field(default=True, metadata=param("shut down after the last message (no loop)"))


def recorder_overrides(argv: Sequence[str]) -> list[Override]:
    """`recorder [-o DIR] [--all | TOPIC ...] [--exclude RE] ...` (argv without ROS arguments)."""
    p = argparse.ArgumentParser(prog="recorder", description="Record topics into a rosbag2 (MCAP) bag.")
    p.add_argument("topics", nargs="*", help="topics to record (default: all)")
    p.add_argument("-o", "--output", help="bag directory to create")
    p.add_argument("-a", "--all", action="store_true", help="record every topic")
    p.add_argument("-x", "--exclude", help="regex of topics not to record")
    p.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    p.add_argument("--max-bag-size-mb", type=float, help="stop validly at this .mcap size (MiB)")
    p.add_argument("--use-sim-time", action="store_true", help="stamp with the /clock time")
    a = p.parse_args(list(argv))
    out: list[Override] = []
    if a.output:
        out.append(("output", str(a.output)))
    if a.topics and not a.all:
        out += [("all_topics", False), ("topics", ",".join(a.topics))]
    if a.exclude:
        out.append(("exclude", a.exclude))
    if a.overwrite:
        out.append(("overwrite", True))
    if a.max_bag_size_mb:
        out.append(("max_bag_mb", float(a.max_bag_size_mb)))
    if a.use_sim_time:
        out.append(("use_sim_time", True))
    return out


def player_overrides(argv: Sequence[str]) -> list[Override]:
    """`player BAG [--rate R] [--loop] [--topics T ...] ...` (argv without ROS arguments)."""
    p = argparse.ArgumentParser(prog="player", description="Replay a rosbag2 bag.")
    p.add_argument("bag", nargs="?", help="bag directory")
    p.add_argument("-r", "--rate", type=float, help="playback rate factor (default 1)")
    p.add_argument("-l", "--loop", action="store_true", help="loop until stopped")
    p.add_argument("--topics", nargs="+", help="only these topics")
    p.add_argument("--start", "--start-offset", dest="start", type=float, help="skip this many seconds")
    p.add_argument("-d", "--delay", type=float, help="wait this long before playing (s)")
    p.add_argument("--wait-for", nargs="+", help="topics that must have a subscriber before playing")
    p.add_argument("--wait-timeout", type=float, help="longest wait for those subscribers (s, default 30)")
    p.add_argument("--step", action="store_true", help="start paused; Enter steps one message")
    p.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    p.add_argument("--clock-rate", type=float, help="synthesised /clock rate (Hz)")
    a = p.parse_args(list(argv))
    out: list[Override] = []
    if a.bag:
        out.append(("bag", a.bag))
    if a.rate is not None:
        out.append(("rate", float(a.rate)))
    if a.loop:
        out.append(("loop", True))
    if a.topics:
        out.append(("topics", ",".join(a.topics)))
    if a.start is not None:
        out.append(("start_s", float(a.start)))
    if a.delay is not None:
        out.append(("delay_s", float(a.delay)))
    if a.wait_for:
        out.append(("wait_for", ",".join(a.wait_for)))
    if a.wait_timeout is not None:
        out.append(("wait_timeout_s", float(a.wait_timeout)))
    if a.step:
        out.append(("step", True))
    if a.no_clock:
        out.append(("clock", False))
    if a.clock_rate is not None:
        out.append(("clock_rate_hz", float(a.clock_rate)))
    return out


def split_list(text: str) -> tuple[str, ...]:
    """A comma-separated parameter value as its non-empty, stripped items."""
    return tuple(t.strip() for t in text.split(",") if t.strip())
