"""Write rosbag2 bags (metadata.yaml version 9 + one .mcap) with the rosbags library.

What this adds to rosbags' `Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)`:
- rosbag2's MCAP channel metadata: `offered_qos_profiles` *and* `topic_type_hash` (RIHS01; rosbags
  writes only the first);
- zstd chunks with a CRC, closed by size (default 1 MiB) *or* age (default 1 s) and flushed to the OS
  at once: after a SIGKILL the file is readable up to the last complete chunk (at most ~1 s lost), and
  `picker_bag.recover` rebuilds a valid bag from it;
- disk full (ENOSPC/EDQUOT/EFBIG) or an optional size budget: the failing chunk is cut off and the bag is
  closed validly up to the last complete chunk (a small reserve file keeps room for the summary);
- recording into an existing directory is refused unless `overwrite=True` (and then only if it looks
  like a bag), or unless `split_index` > 0: then the writer adds split k (file NAME_k.mcap) to the bag
  NAME (a recorder started again for the same run, picker_bag.splits); its own metadata.yaml describes that
  split only, until picker_bag.splits.write_metadata describes them all.
Single-threaded by design: `recorder.RecorderCore` feeds it from one thread.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import sys
import time
from binascii import crc32
from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

from rosbags.interfaces import Connection
from rosbags.rosbag2 import CompressionFormat, CompressionMode, StoragePlugin, Writer
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    PendingChunk,
    write_channel,
    write_record,
    write_string,
    write_uint16,
    write_uint32,
    write_uint64,
)

from .qos import QosSpec, to_rosbags
from .types import TypeRegistry

if sys.version_info >= (3, 14):
    from compression import zstd
else:  # pragma: no cover - Python < 3.14
    from backports import zstd

RESERVE_NAME = ".recording_reserve"
# Chunk compression probe: a chunk whose first 64 KiB shrink by less than 10 % is stored uncompressed.
_PROBE_BYTES = 1 << 16
_INCOMPRESSIBLE = 0.9
_FULL_ERRNOS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG}
_BAG_ENTRIES = {"metadata.yaml", RESERVE_NAME, "report"}


class BagWriteError(RuntimeError):
    """The bag cannot be created or written."""


class BagExistsError(BagWriteError):
    """The output directory exists and overwriting was not asked for (or it is not a bag)."""


@dataclass(frozen=True)
class WriterOptions:
    """Chunking and safety settings (sizes in bytes, times in seconds)."""

    overwrite: bool = False
    chunk_bytes: int = 1 << 20
    chunk_max_age_s: float = 1.0
    zstd_level: int = 1
    compress: bool = True
    # Space kept free (a file in the bag directory) so the summary can be written when the disk fills.
    reserve_bytes: int = 4 << 20
    # Stop (validly) once the .mcap would grow beyond this many bytes; None = until the disk is full.
    max_bytes: int | None = None
    # > 0: write split k (NAME_k.mcap) into the existing bag directory NAME instead of a new bag.
    split_index: int = 0


def split_file_name(bag: Path, index: int) -> str:
    """The storage file of split `index` of the bag directory `bag`: NAME.mcap, then NAME_1.mcap, ..."""
    return f"{bag.name}.mcap" if index == 0 else f"{bag.name}_{index}.mcap"


@dataclass(frozen=True)
class TopicSpec:
    """A topic to record: name, type, the publishers' offered QoS and (if known) type hash and schema.

    Giving `type_hash` and `msgdef` lets the writer thread work without touching the TypeRegistry.
    """

    name: str
    msgtype: str
    offered_qos: tuple[QosSpec, ...] = ()
    type_hash: str | None = None
    msgdef: str | None = None


@dataclass
class BagSummary:
    """What ended up in the bag (counts are of messages inside complete, persisted chunks)."""

    path: Path
    messages_per_topic: dict[str, int] = field(default_factory=dict)
    bytes_on_disk: int = 0
    chunks: int = 0
    stopped_reason: str | None = None
    start_ns: int = 0
    end_ns: int = 0

    @property
    def messages(self) -> int:
        return sum(self.messages_per_topic.values())


class _FullWriteFile:
    """Unbuffered file whose writes are all-or-error, with a position that survives a failed write.

    Buffered Python files keep unwritten bytes after ENOSPC; this one lets the writer cut the file back
    to the end of the last complete chunk.
    """

    def __init__(self, path: Path, offset: int, budget: int | None) -> None:
        self._fd = os.open(path, os.O_WRONLY)
        os.lseek(self._fd, offset, os.SEEK_SET)
        self._pos = offset
        self.budget = budget

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data).cast("B")
        if self.budget is not None and self._pos + len(view) > self.budget:
            raise OSError(errno.ENOSPC, f"bag size budget of {self.budget} bytes reached")
        done = 0
        while done < len(view):
            n = os.write(self._fd, view[done:])
            if n <= 0:
                raise OSError(errno.EIO, "write returned 0")
            done += n
            self._pos += n
        return done

    def tell(self) -> int:
        return self._pos

    def flush(self) -> None:
        """Nothing is buffered in-process: each complete chunk is in the OS page cache once written."""

    def cut(self, pos: int) -> None:
        os.ftruncate(self._fd, pos)
        os.lseek(self._fd, pos, os.SEEK_SET)
        self._pos = pos

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1


class _Rosbag2McapStorage(McapWriter):
    """rosbags' MCAP storage with rosbag2 channel metadata, CRC'd size/age-bounded chunks and cut-back."""

    def __init__(self, path: Path, compression: CompressionMode, options: WriterOptions) -> None:
        k = options.split_index
        if k > 0:  # rosbags names the file after its directory: let it write into a staging one, then move
            final = path / split_file_name(path, k)
            if final.exists():
                raise BagExistsError(f"{final} exists already")
            staging = path / f".split_{k}"
            shutil.rmtree(staging, ignore_errors=True)
            staging.mkdir()
            super().__init__(staging, compression)
        else:
            super().__init__(path, compression)
        self.bio.flush()
        header_end = self.bio.tell()
        self.bio.close()
        if k > 0:
            os.replace(self.path, final)
            staging.rmdir()
            self.path = final
        self.bio = _FullWriteFile(self.path, header_end, options.max_bytes)  # type: ignore[assignment]
        self._options = options
        if compression == CompressionMode.STORAGE:
            level = options.zstd_level
            self.compressor = lambda raw: zstd.compress(raw, level=level)
        self._chunk_opened: float | None = None
        self._header_end = header_end
        # (end offset, messages per channel, start, end) of every chunk written so far.
        self._chunk_log: list[tuple[int, dict[int, int], int, int]] = []
        self.good_end = header_end
        self.persisted_counts: dict[int, int] = defaultdict(int)
        self.persisted_start = 2**63 - 1
        self.persisted_end = 0

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """As rosbags, plus `topic_type_hash` in the channel metadata (rosbag2 Jazzy writes both)."""
        meta = BytesIO()
        write_string(meta, "offered_qos_profiles")
        write_string(meta, offered_qos_profiles)
        write_string(meta, "topic_type_hash")
        write_string(meta, connection.digest)
        ext = connection.ext
        encoding = getattr(ext, "serialization_format", "cdr")
        self.channels.append(
            Channel(connection.id, connection.msgtype, connection.topic, encoding, meta.getvalue())
        )
        self.channel_stats[connection.id] = 0
        write_channel(self.chunk.bio, self.channels[-1], self.schemas)

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        if self._chunk_opened is None:
            self._chunk_opened = time.monotonic()
        self.message_start_time = min(timestamp, self.message_start_time)
        self.message_end_time = max(timestamp, self.message_end_time)
        self.channel_stats[connection.id] += 1
        self.chunk.message_start_time = min(timestamp, self.chunk.message_start_time)
        self.chunk.message_end_time = max(timestamp, self.chunk.message_end_time)
        self.chunk.msgs[connection.id].append((timestamp, self.chunk.bio.tell()))
        rec = BytesIO()
        write_uint16(rec, connection.id)
        write_uint32(rec, 0)
        write_uint64(rec, timestamp)
        write_uint64(rec, timestamp)
        rec.write(data)
        write_record(self.chunk.bio, 0x05, rec)
        if self.chunk.bio.tell() >= self._options.chunk_bytes:
            self.close_chunk()

    def chunk_is_old(self) -> bool:
        return (
            self._chunk_opened is not None
            and time.monotonic() - self._chunk_opened >= self._options.chunk_max_age_s
        )

    def close_chunk(self) -> None:
        """Write the pending chunk (+ its message indexes); only then count its messages as persisted."""
        raw = self.chunk.bio.getvalue()
        if not raw:
            return
        compression, compressed = self._compress(raw)
        # MCAP: start/end are 0 for a chunk without messages (e.g. only a new topic's schema and channel).
        t0, t1 = (self.chunk.message_start_time, self.chunk.message_end_time) if self.chunk.msgs else (0, 0)
        rec = BytesIO()
        write_uint64(rec, t0)
        write_uint64(rec, t1)
        write_uint64(rec, len(raw))
        write_uint32(rec, crc32(raw))
        write_string(rec, compression)
        write_uint64(rec, len(compressed))
        rec.write(compressed)

        chunk_start = self.bio.tell()
        write_record(self.bio, 0x06, rec)
        chunk_end = self.bio.tell()
        offsets: list[tuple[int, int]] = []
        for cid, msgs in self.chunk.msgs.items():
            offsets.append((cid, self.bio.tell()))
            idx = BytesIO()
            write_uint16(idx, cid)
            write_uint32(idx, len(msgs) * 16)
            for ts, offset in msgs:
                write_uint64(idx, ts)
                write_uint64(idx, offset)
            write_record(self.bio, 0x07, idx)

        index = BytesIO()
        write_uint64(index, t0)
        write_uint64(index, t1)
        write_uint64(index, chunk_start)
        write_uint64(index, chunk_end - chunk_start)
        write_uint32(index, len(offsets) * 10)
        for cid, offset in offsets:
            write_uint16(index, cid)
            write_uint64(index, offset)
        write_uint64(index, self.bio.tell() - chunk_end)
        write_string(index, compression)
        write_uint64(index, len(compressed))
        write_uint64(index, len(raw))
        self.chunks.append(index)

        self.good_end = self.bio.tell()
        counts = {cid: len(msgs) for cid, msgs in self.chunk.msgs.items()}
        self._chunk_log.append((self.good_end, counts, t0, t1))
        self._recount()
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
        self._chunk_opened = None

    def _recount(self) -> None:
        """Persisted counts and time range from the chunks on disk."""
        self.persisted_counts = defaultdict(int)
        self.persisted_start, self.persisted_end = 2**63 - 1, 0
        for _end, counts, t0, t1 in self._chunk_log:
            for cid, n in counts.items():
                self.persisted_counts[cid] += n
            if counts:
                self.persisted_start = min(self.persisted_start, t0)
                self.persisted_end = max(self.persisted_end, t1)

    def drop_last_chunk(self) -> bool:
        """Give up the newest complete chunk (the summary did not fit after it). False if none is left."""
        if not self._chunk_log:
            return False
        self._chunk_log.pop()
        self.chunks.pop()
        self.good_end = self._chunk_log[-1][0] if self._chunk_log else self._header_end
        self._recount()
        self.cut_back()
        return True

    def _compress(self, raw: bytes) -> tuple[str, bytes]:
        """zstd, unless a 64 KiB probe shows the chunk is incompressible (sensor noise, already-compressed
        images): then it is stored as is (MCAP allows per-chunk compression), saving the recorder's CPU."""
        if not self.compression:
            return "", raw
        probe = raw[:_PROBE_BYTES]
        if len(raw) > 2 * _PROBE_BYTES and len(self.compressor(probe)) > _INCOMPRESSIBLE * len(probe):
            return "", raw
        return self.compression, self.compressor(raw)

    def cut_back(self) -> None:
        """After a failed write: drop the pending chunk and any partial bytes; keep what is persisted."""
        self.bio.cut(self.good_end)  # type: ignore[attr-defined]
        self.bio.budget = None  # type: ignore[attr-defined]
        self.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
        self._chunk_opened = None
        self.channel_stats = {cid: self.persisted_counts.get(cid, 0) for cid in self.channel_stats}
        self.message_start_time = self.persisted_start
        self.message_end_time = self.persisted_end


class _Rosbag2Writer(Writer):
    """rosbags' Writer (metadata.yaml v9 + MCAP) with our storage class and options."""

    def __init__(self, path: Path, options: WriterOptions) -> None:
        # rosbags refuses an existing directory in its constructor; a split goes into its bag's directory, so
        # the check is made on a name that does not exist, and open() checks the directory itself.
        checked = path.with_name(path.name + ".split") if options.split_index > 0 else path
        super().__init__(checked, version=9, storage_plugin=StoragePlugin.MCAP)
        self.path, self.metapath = path, path / "metadata.yaml"
        self._options = options
        if options.compress:
            self.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)

    def open(self) -> None:
        if self._options.split_index > 0:
            if not self.path.is_dir():
                raise BagExistsError(f"{self.path}: no bag to add split {self._options.split_index} to")
        else:
            try:
                self.path.mkdir(mode=0o755, parents=True)
            except FileExistsError:
                raise BagExistsError(f"{self.path} exists already") from None
        self.storage = _Rosbag2McapStorage(self.path, self.compression_mode, self._options)


def _looks_like_bag(path: Path) -> bool:
    entries = list(path.iterdir())
    return all(
        e.name in _BAG_ENTRIES or e.suffix in (".mcap", ".db3", ".zstd") or e.name.endswith(".mcap.damaged")
        for e in entries
    )


def prepare_output_dir(path: Path, overwrite: bool) -> None:
    """Refuse an existing output unless `overwrite`; with it, remove the old bag (and only a bag)."""
    if not path.exists():
        return
    if not overwrite:
        raise BagExistsError(f"{path} exists; pass --overwrite to replace it, or choose another name with -o")
    if not path.is_dir() or not _looks_like_bag(path):
        raise BagExistsError(
            f"{path} exists and does not look like a bag; not removing it even with --overwrite"
        )
    shutil.rmtree(path)


class BagWriter:
    """Create a bag, add topics, write CDR messages; stops validly on disk full. Not thread-safe."""

    def __init__(
        self, path: Path | str, registry: TypeRegistry, options: WriterOptions | None = None
    ) -> None:
        self.path = Path(path)
        self._registry = registry
        self._options = options or WriterOptions()
        self._writer: _Rosbag2Writer | None = None
        self._connections: dict[str, Connection] = {}
        self._stopped: str | None = None
        self._closed = False
        self._reserve = self.path / RESERVE_NAME
        self.on_stop: Callable[[str], None] | None = None

    @property
    def stopped_reason(self) -> str | None:
        """Why writing stopped early (e.g. disk full), or None while healthy."""
        return self._stopped

    @property
    def topics(self) -> tuple[str, ...]:
        return tuple(self._connections)

    @property
    def bytes_on_disk(self) -> int:
        """Bytes of the open .mcap written so far (closed chunks; the open one is still in memory)."""
        if self._writer is None or self._writer.storage is None:
            return 0
        return int(self._storage().bio.tell())

    def open(self) -> None:
        if self._options.split_index == 0:
            prepare_output_dir(self.path, self._options.overwrite)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = _Rosbag2Writer(self.path, self._options)
        self._writer.open()
        self._writer.set_custom_data("recorder", "picker_bag")
        if self._options.reserve_bytes > 0:
            try:
                with open(self._reserve, "wb") as f:
                    f.write(b"\0" * self._options.reserve_bytes)
            except OSError as exc:
                self._writer.abort()
                raise BagWriteError(
                    f"{self.path}: cannot reserve {self._options.reserve_bytes} bytes: {exc}"
                ) from exc

    def _storage(self) -> _Rosbag2McapStorage:
        if self._writer is None or self._writer.storage is None:
            raise BagWriteError(f"{self.path}: bag is not open")
        return self._writer.storage  # type: ignore[return-value]

    def add_topic(self, spec: TopicSpec) -> bool:
        """Register a topic (idempotent). Returns False if the bag has stopped."""
        if self._stopped is not None:
            return False
        if spec.name in self._connections:
            return True
        assert self._writer is not None
        msgdef = spec.msgdef if spec.msgdef is not None else self._registry.msgdef(spec.msgtype)
        rihs01 = spec.type_hash or self._registry.rihs01(spec.msgtype)
        try:
            conn = self._writer.add_connection(
                spec.name,
                spec.msgtype,
                msgdef=msgdef,
                rihs01=rihs01,
                offered_qos_profiles=[to_rosbags(q) for q in spec.offered_qos],
            )
        except OSError as exc:
            self._handle_write_error(exc)
            return False
        self._connections[spec.name] = conn
        return True

    def write(self, topic: str, timestamp_ns: int, data: bytes | memoryview) -> bool:
        """Append one message. Returns False (and drops it) once the bag has stopped."""
        if self._stopped is not None:
            return False
        conn = self._connections.get(topic)
        if conn is None:
            raise BagWriteError(f"{self.path}: topic {topic!r} was not added before writing")
        assert self._writer is not None
        try:
            self._writer.write(conn, int(timestamp_ns), data)
            storage = self._storage()
            if storage.chunk_is_old():
                storage.close_chunk()
        except OSError as exc:
            self._handle_write_error(exc)
            return False
        return True

    def tick(self) -> None:
        """Close a pending chunk older than `chunk_max_age_s` (call when idle, e.g. every 100 ms)."""
        if self._stopped is not None or self._writer is None or self._writer.storage is None:
            return
        storage = self._storage()
        if storage.chunk_is_old():
            try:
                storage.close_chunk()
            except OSError as exc:
                self._handle_write_error(exc)

    def _handle_write_error(self, exc: OSError) -> None:
        if exc.errno not in _FULL_ERRNOS:
            raise BagWriteError(f"{self.path}: write failed: {exc}") from exc
        storage = self._storage()
        storage.cut_back()
        self._stopped = f"disk full ({exc.strerror or exc}); bag kept up to the last complete chunk"
        with contextlib.suppress(FileNotFoundError):
            self._reserve.unlink()
        if self.on_stop is not None:
            self.on_stop(self._stopped)

    def close(self) -> BagSummary:
        """Write the summary, footer and metadata.yaml. Safe to call once; returns what was kept."""
        if self._closed:
            raise BagWriteError(f"{self.path}: already closed")
        self._closed = True
        writer = self._writer
        if writer is None:
            raise BagWriteError(f"{self.path}: bag was never opened")
        storage = self._storage()
        with contextlib.suppress(FileNotFoundError):
            self._reserve.unlink()
        try:
            storage.close_chunk()
        except OSError as exc:
            self._handle_write_error(exc)
        storage.bio.budget = None  # type: ignore[attr-defined]  # the summary may use the reserve
        n_chunks = len(storage.chunks)
        # When even the summary does not fit (a per-file size limit, a disk filled by others), give up the
        # newest chunks one by one until it does: the bag stays valid, only shorter.
        for _ in range(n_chunks + 1):
            self._prepare_summary(writer, storage)
            try:
                writer.close()
                break
            except OSError as exc:
                if exc.errno not in _FULL_ERRNOS:
                    raise BagWriteError(f"{self.path}: could not write the summary ({exc})") from exc
                if self._stopped is None:
                    self._stopped = (
                        f"disk full ({exc.strerror or exc}); bag kept up to the last complete chunk"
                    )
                if not storage.drop_last_chunk():
                    raise BagWriteError(
                        f"{self.path}: no room even for an empty summary ({exc}); recover it with "
                        f"scripts/bag_recover.sh {self.path}"
                    ) from exc
        by_id = {c.id: c for c in self._connections.values()}
        counts = {by_id[cid].topic: n for cid, n in writer.counts.items() if cid in by_id}
        mcap = storage.path
        return BagSummary(
            path=self.path,
            messages_per_topic=counts,
            bytes_on_disk=mcap.stat().st_size if mcap.exists() else 0,
            chunks=len(storage.chunks),
            stopped_reason=self._stopped,
            start_ns=writer.min_timestamp,
            end_ns=writer.max_timestamp,
        )

    def _prepare_summary(self, writer: _Rosbag2Writer, storage: _Rosbag2McapStorage) -> None:
        """Metadata must describe only what is persisted (after a cut-back the pending counts are gone)."""
        for cid in writer.counts:
            writer.counts[cid] = storage.persisted_counts.get(cid, 0)
        writer.min_timestamp = storage.persisted_start
        writer.max_timestamp = storage.persisted_end
        if storage.persisted_end == 0:
            writer.min_timestamp = writer.max_timestamp = 0
            storage.message_start_time = storage.message_end_time = 0
        else:
            storage.message_start_time, storage.message_end_time = (
                storage.persisted_start,
                storage.persisted_end,
            )
        # MCAP statistics list only channels that have messages (pymcap-cli doctor checks this).
        storage.channel_stats = {cid: n for cid, n in storage.persisted_counts.items() if n}
        writer.set_custom_data("complete", "false" if self._stopped else "true")
        if self._stopped:
            writer.set_custom_data("stopped_reason", self._stopped)

    def abort(self) -> None:
        """Close the file without a summary (as a crash would); for tests and fatal errors."""
        if self._writer is not None:
            self._writer.abort()
        self._closed = True


def write_bag(
    path: Path | str,
    registry: TypeRegistry,
    topics: Sequence[TopicSpec],
    messages: Sequence[tuple[str, int, bytes]],
    options: WriterOptions | None = None,
) -> BagSummary:
    """Convenience: write a whole bag from (topic, timestamp_ns, cdr bytes) triples (tests, fixtures)."""
    writer = BagWriter(path, registry, options)
    writer.open()
    for spec in topics:
        writer.add_topic(spec)
    for topic, t_ns, data in messages:
        writer.write(topic, t_ns, data)
    return writer.close()
