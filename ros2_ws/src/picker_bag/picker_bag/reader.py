"""Read rosbag2 bags (any rosbags can read: MCAP or sqlite3) with one clear error for bad input.

`BagReadError` carries a one-line message naming the bag and what is wrong (missing metadata.yaml after
an interrupted recording, truncated or corrupt MCAP, unsupported version); every reader exception of
rosbags, zstd or struct decoding is turned into it, also when it surfaces mid-iteration.
"""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from .qos import QosSpec, from_rosbags
from .writer import RESERVE_NAME

try:  # the zstd error type differs between Python versions
    from backports.zstd import ZstdError
except ImportError:  # pragma: no cover - Python >= 3.14
    from compression.zstd import ZstdError  # type: ignore[import-not-found,no-redef]

_DECODE_ERRORS = (
    ReaderError,
    yaml.YAMLError,
    ZstdError,
    struct.error,
    ValueError,
    KeyError,
    IndexError,
    EOFError,
    AssertionError,
)


class BagReadError(RuntimeError):
    """A bag cannot be read: missing, interrupted, truncated or corrupt. The message is one line."""


@dataclass(frozen=True)
class TopicInfo:
    name: str
    msgtype: str
    count: int
    offered_qos: tuple[QosSpec, ...]
    type_hash: str
    msgdef: str
    serialization_format: str = "cdr"


@dataclass(frozen=True)
class BagInfo:
    path: Path
    files: tuple[Path, ...]
    size_bytes: int
    storage_id: str
    ros_distro: str
    start_ns: int
    end_ns: int
    message_count: int
    topics: tuple[TopicInfo, ...]
    compression_format: str
    compression_mode: str
    custom_data: dict[str, str] = field(default_factory=dict)

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

    def topic(self, name: str) -> TopicInfo | None:
        return next((t for t in self.topics if t.name == name), None)


def _diagnose(path: Path) -> str | None:
    """A specific explanation for the common ways a bag directory is unusable, or None."""
    if not path.exists():
        return f"{path}: no such bag"
    if path.is_dir() and not (path / "metadata.yaml").exists():
        mcaps = sorted(path.glob("*.mcap"))
        if mcaps:
            hint = " (the recording was interrupted)" if (path / RESERVE_NAME).exists() else ""
            return f"{path}: no metadata.yaml{hint}; rebuild it with: scripts/bag_recover.sh {path}"
        return f"{path}: not a bag (no metadata.yaml and no .mcap file)"
    return None


def _open_reader(path: Path) -> Reader:
    problem = _diagnose(path)
    if problem:
        raise BagReadError(problem)
    try:
        reader = Reader(path)
        reader.open()
    except _DECODE_ERRORS as exc:
        raise BagReadError(f"{path}: corrupt or truncated bag ({_one_line(exc)})") from None
    except OSError as exc:
        raise BagReadError(f"{path}: cannot read ({exc.strerror or exc})") from None
    return reader


def _one_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def _metadata_dict(path: Path) -> dict[str, Any]:
    if not path.is_dir():
        return {}
    data = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8")) or {}
    info = data.get("rosbag2_bagfile_information", {}) if isinstance(data, dict) else {}
    return info if isinstance(info, dict) else {}


def read_info(path: Path | str) -> BagInfo:
    """Metadata and per-topic facts (counts, QoS, type hash, schema) without reading messages."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        topics: list[TopicInfo] = []
        for conn in reader.connections:
            ext = conn.ext
            qos = tuple(from_rosbags(q) for q in getattr(ext, "offered_qos_profiles", []))
            topics.append(
                TopicInfo(
                    name=conn.topic,
                    msgtype=conn.msgtype,
                    count=conn.msgcount,
                    offered_qos=qos,
                    type_hash=conn.digest or "",
                    msgdef=conn.msgdef.data if conn.msgdef else "",
                    serialization_format=getattr(ext, "serialization_format", "cdr"),
                )
            )
        meta = _metadata_dict(path)
        files = (
            tuple(path / str(p) for p in meta.get("relative_file_paths", [])) if path.is_dir() else (path,)
        )
        size = sum(p.stat().st_size for p in files if p.exists())
        custom = meta.get("custom_data") or {}
        return BagInfo(
            path=path,
            files=files,
            size_bytes=size,
            storage_id=str(meta.get("storage_identifier", path.suffix.lstrip(".") or "mcap")),
            ros_distro=str(reader.ros_distro or ""),
            start_ns=reader.start_time if reader.message_count else 0,
            # rosbags reports an exclusive end time (last stamp + 1 ns)
            end_ns=reader.end_time - 1 if reader.message_count else 0,
            message_count=reader.message_count,
            topics=tuple(topics),
            compression_format=str(reader.compression_format or ""),
            compression_mode=str(reader.compression_mode or ""),
            custom_data={str(k): str(v) for k, v in custom.items()} if isinstance(custom, dict) else {},
        )
    except _DECODE_ERRORS as exc:
        raise BagReadError(f"{path}: corrupt bag metadata ({_one_line(exc)})") from None
    finally:
        reader.close()


def iter_messages(
    path: Path | str, topics: Iterable[str] | None = None, start_ns: int | None = None
) -> Iterator[tuple[str, str, int, bytes]]:
    """Yield (topic, msgtype, log_time_ns, cdr bytes) in log-time order; BagReadError on corruption."""
    path = Path(path)
    reader = _open_reader(path)
    try:
        wanted = set(topics) if topics is not None else None
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        if not conns:
            return
        try:
            for conn, t_ns, data in reader.messages(connections=conns, start=start_ns):
                yield conn.topic, conn.msgtype, t_ns, bytes(data)
        except _DECODE_ERRORS as exc:
            raise BagReadError(f"{path}: corrupt or truncated bag ({_one_line(exc)})") from None
        except OSError as exc:
            raise BagReadError(f"{path}: read failed ({exc.strerror or exc})") from None
    finally:
        reader.close()
