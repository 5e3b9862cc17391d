"""`ros2 bag info` text, in the genuine Jazzy layout (19-column labels, local time, ns precision)."""

from __future__ import annotations

import time

from .reader import BagInfo

_INDENT = " " * 19


def format_size(n_bytes: int) -> str:
    size = float(n_bytes)
    units = ["B", "KiB", "MiB", "GiB", "TiB"]
    i = 0
    while size >= 1024.0 and i < len(units) - 1:
        size /= 1024.0
        i += 1
    return f"{size:.0f} {units[i]}" if i == 0 else f"{size:.1f} {units[i]}"


def _seconds(ns: int) -> str:
    return f"{ns // 1_000_000_000}.{ns % 1_000_000_000:09d}"


def _time_point(ns: int) -> str:
    t = time.localtime(ns // 1_000_000_000)
    date = time.strftime("%b %e %Y", t)
    clock = time.strftime("%H:%M:%S", t)
    return f"{date} {clock}.{ns % 1_000_000_000:09d} ({_seconds(ns)})"


def format_bag_info(info: BagInfo) -> str:
    files = [p.name for p in info.files] or [""]
    lines = ["", f"Files:             {files[0]}"]
    lines += [f"{_INDENT}{f}" for f in files[1:]]
    lines += [
        f"Bag size:          {format_size(info.size_bytes)}",
        f"Storage id:        {info.storage_id}",
        f"ROS Distro:        {info.ros_distro or 'unknown'}",
        f"Duration:          {_seconds(info.duration_ns)}s",
        f"Start:             {_time_point(info.start_ns)}",
        f"End:               {_time_point(info.end_ns)}",
        f"Messages:          {info.message_count}",
    ]
    topic_lines = [
        f"Topic: {t.name} | Type: {t.msgtype} | Count: {t.count} | "
        f"Serialization Format: {t.serialization_format}"
        for t in info.topics
    ]
    if topic_lines:
        lines.append(f"Topic information: {topic_lines[0]}")
        lines += [f"{_INDENT}{t}" for t in topic_lines[1:]]
    else:
        lines.append("Topic information: ")
    lines += ["Service:           0", "Service information: "]
    return "\n".join(lines) + "\n"
