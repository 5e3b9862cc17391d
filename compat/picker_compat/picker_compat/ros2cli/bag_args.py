"""The genuine `ros2 bag record` / `ros2 bag play` command lines (rosbag2's Jazzy ros2bag spellings and
defaults) translated into the parameters of picker_bag's recorder and player nodes.

What the fallback cannot do is refused with a one-line error naming the option (never silently ignored):
services, storage plugins other than mcap, a paused recorder, snapshot mode. `-b/--max-bag-size` (bytes) and
`-d/--max-bag-duration` (s) split the bag as rosbag2 does (picker_bag.split_writer: NAME_k.mcap files, one
metadata.yaml over all). Options that only tune the genuine implementation's internals
(`--max-cache-size`, `--read-ahead-queue-size`, `--disable-keyboard-controls`, `--log-level`) are accepted and
have no effect.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from typing import Any

from .graph import CliError

# A hidden name has a part starting with "_" (e.g. /arm/pick/_action/feedback).
HIDDEN_TOPIC_REGEX = "(^|/)_"


def _yaml_str(value: str) -> str:
    return "'" + value.replace("'", "''") + "'"


def _ros_args(params: dict[str, Any], remaps: Sequence[str] = ()) -> list[str]:
    out = ["--ros-args"]
    for name, value in params.items():
        if isinstance(value, bool):
            text = "true" if value else "false"
        elif isinstance(value, str):
            text = _yaml_str(value)
        else:
            text = repr(value)
        out += ["-p", f"{name}:={text}"]
    for rule in remaps:
        out += ["-r", rule]
    return out


def record_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ros2 bag record", description="Record ROS data to a bag.")
    p.add_argument("-o", "--output", help="Destination of the bagfile to create, defaults to a timestamped "
                   "folder in the current directory.")
    p.add_argument("-s", "--storage", default="mcap", help="Storage identifier to be used (mcap only).")
    group = p.add_mutually_exclusive_group()
    group.add_argument("topics_positional", default=[], metavar="[Topic ...]", nargs="*",
                       help="Space-delimited list of topics to record. (deprecated)")
    group.add_argument("--topics", default=[], metavar="Topic", nargs="+",
                       help="Space-delimited list of topics to record.")
    p.add_argument("--services", metavar="ServiceName", nargs="+", help="(not supported by the fallback)")
    p.add_argument("-a", "--all", action="store_true", help="Record all topics (services: not supported).")
    p.add_argument("--all-topics", action="store_true", help="Record all topics (Exclude hidden topic).")
    p.add_argument("--all-services", action="store_true", help="(not supported by the fallback)")
    p.add_argument("-e", "--regex", default="", help="Record only topics containing provided regular expression.")
    p.add_argument("--exclude-regex", default="", help="Exclude topics containing provided regular expression.")
    p.add_argument("--exclude-topics", metavar="Topic", nargs="+", help="Space-delimited list of topics not "
                   "being recorded.")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Discover and record hidden topics as well.")
    p.add_argument("-p", "--polling-interval", type=int, default=100,
                   help="Time in ms to wait between querying available topics for recording.")
    p.add_argument("-b", "--max-bag-size", type=int, default=0,
                   help="Maximum size in bytes before the bagfile will be split. Default: 0, recording "
                        "written in single bagfile and splitting is disabled.")
    p.add_argument("-d", "--max-bag-duration", type=int, default=0,
                   help="Maximum duration in seconds before the bagfile will be split. Default: 0, "
                        "recording written in single bagfile and splitting is disabled.")
    p.add_argument("--max-cache-size", type=int, default=100 * 1024 * 1024, help="Accepted; no effect.")
    p.add_argument("--start-paused", action="store_true", help="(not supported by the fallback)")
    p.add_argument("--use-sim-time", action="store_true", help="Use simulation time for message timestamps.")
    p.add_argument("--node-name", default="rosbag2_recorder", help="Specify the recorder node name.")
    p.add_argument("--snapshot-mode", action="store_true", help="(not supported by the fallback)")
    p.add_argument("--disable-keyboard-controls", action="store_true", help="Accepted; no effect.")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warn", "error", "fatal"])
    return p


def record_argv(argv: Sequence[str]) -> list[str]:
    """The recorder node's argv (ROS arguments) for a genuine `ros2 bag record` command line."""
    a = record_parser().parse_args(list(argv))
    topics = list(a.topics_positional or a.topics)
    refused = {"--services": a.services, "--all-services": a.all_services,
               "--start-paused": a.start_paused, "--snapshot-mode": a.snapshot_mode}
    for option, value in (("--max-bag-size", a.max_bag_size), ("--max-bag-duration", a.max_bag_duration)):
        if value < 0:
            raise CliError(f"ros2 bag record: {option} must be >= 0 (0 = no splitting), got {value}")
    for option, value in refused.items():
        if value:
            raise CliError(f"ros2 bag record: {option} is not supported by the fallback recorder")
    if a.storage != "mcap":
        raise CliError(f"ros2 bag record: storage '{a.storage}' is not available (the fallback writes mcap)")
    everything = a.all or a.all_topics
    if not (everything or topics or a.regex):
        raise CliError("Need to specify at least one option out of --all, --all-topics, --all-services, "
                       "--services, --topics, --topic-types or --regex")
    if (a.exclude_regex or a.exclude_topics) and not (everything or a.regex):
        raise CliError("--exclude-regex argument requires either --all, --all-topics, --topic-types, "
                       "--all-services or --regex")
    excludes = [a.exclude_regex] if a.exclude_regex else []
    excludes += ["^" + re.escape(t if t.startswith("/") else "/" + t) + "$" for t in a.exclude_topics or ()]
    if not a.include_hidden_topics:
        excludes.append(HIDDEN_TOPIC_REGEX)
    if a.regex and not everything:
        # Record what matches: exclude every name that does not contain the expression.
        excludes.append(f"^(?!.*(?:{a.regex}))")
    params: dict[str, Any] = {"all_topics": bool(everything or (a.regex and not topics)),
                              "discovery_period_s": max(0.02, a.polling_interval / 1000.0)}
    if topics and not everything:
        params["topics"] = ",".join(topics)
    if excludes:
        params["exclude"] = "|".join(f"(?:{e})" for e in excludes)
    if a.output:
        params["output"] = a.output
    if a.max_bag_size:
        params["split_max_bytes"] = a.max_bag_size
    if a.max_bag_duration:
        params["split_max_duration_s"] = float(a.max_bag_duration)
    if a.use_sim_time:
        params["use_sim_time"] = True
    return ["recorder", *_ros_args(params, [f"__node:={a.node_name}"])]


def play_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ros2 bag play", description="Play back ROS data from a bag.")
    p.add_argument("bag_path", help="Bag to open")
    p.add_argument("-s", "--storage", default="mcap", help="Storage identifier to be used (mcap only).")
    p.add_argument("--read-ahead-queue-size", type=int, default=1000, help="Accepted; no effect.")
    p.add_argument("-r", "--rate", type=_positive, default=1.0,
                   help="rate at which to play back messages. Valid range > 0.0.")
    p.add_argument("--topics", default=[], nargs="+", help="Space-delimited list of topics to play.")
    p.add_argument("-l", "--loop", action="store_true", help="enables loop playback")
    p.add_argument("--remap", "-m", default=[], nargs="+", help="list of topics to be remapped: old:=new")
    p.add_argument("--clock", type=_positive, nargs="?", const=40, default=0,
                   help="Publish to /clock at a specific frequency in Hz, to act as a ROS Time Source. "
                        "Value must be positive. Defaults to not publishing.")
    p.add_argument("-d", "--delay", type=_positive, default=0.0, help="Sleep duration before play (s).")
    p.add_argument("--disable-keyboard-controls", action="store_true", help="Accepted; no effect.")
    p.add_argument("-p", "--start-paused", action="store_true", default=False,
                   help="Start the playback player paused.")
    p.add_argument("--start-offset", type=float, default=0.0, help="Start the playback player this many "
                   "seconds into the bag file.")
    p.add_argument("--log-level", default="info", choices=["debug", "info", "warn", "error", "fatal"])
    return p


def _positive(text: str) -> float:
    value = float(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"Value {value} is less than or equal to zero.")
    return value


def play_argv(argv: Sequence[str]) -> list[str]:
    """The player node's argv (ROS arguments) for a genuine `ros2 bag play` command line."""
    a = play_parser().parse_args(list(argv))
    if a.storage != "mcap":
        raise CliError(f"ros2 bag play: storage '{a.storage}' is not available (the fallback reads mcap)")
    if a.start_offset < 0:
        raise CliError("ros2 bag play: --start-offset must be >= 0")
    params: dict[str, Any] = {"bag": a.bag_path, "rate": float(a.rate), "loop": bool(a.loop),
                              "clock": bool(a.clock), "step": bool(a.start_paused),
                              "start_s": float(a.start_offset), "delay_s": float(a.delay)}
    if a.clock:
        params["clock_rate_hz"] = float(a.clock)
    if a.topics:
        params["topics"] = ",".join(a.topics)
    return ["player", *_ros_args(params, a.remap)]
