"""Rebuild a valid bag from an interrupted recording (SIGKILL, power loss): `scripts/bag_recover.sh BAG`.

An interrupted `.mcap` has no summary, no footer and no metadata.yaml, and may end inside a chunk. The
recorder writes every schema and channel record inside the chunk that first needs it and flushes each
chunk as a whole, so every complete chunk is self-describing. This tool streams the file record by
record, keeps every chunk that is complete and decompresses with a matching CRC, stops at the first
truncated record, and writes a new bag (same topics, types, offered QoS, type hashes and bytes).

In place (default) the damaged file is kept as `<name>.mcap.damaged` beside the rebuilt one; with
`-o OUT` the input is left untouched. Exit code 0 on success, 2 when nothing can be recovered.
(The genuine `ros2 bag reindex` and `pymcap-cli recover` also read such files.)
"""

from __future__ import annotations

import argparse
import contextlib
import shutil
import sys
from binascii import crc32
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import BinaryIO

from rosbags.rosbag2.metadata import parse_qos

from .qos import from_rosbags
from .types import TypeRegistry
from .writer import RESERVE_NAME, BagSummary, BagWriter, TopicSpec, WriterOptions

MCAP_MAGIC = b"\x89MCAP0\r\n"
_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 0x03, 0x04, 0x05, 0x06
# A record longer than this is garbage (a corrupt length field), not data.
_MAX_RECORD_BYTES = 1 << 34


class RecoverError(RuntimeError):
    """Nothing usable could be recovered."""


@dataclass
class RecoverReport:
    chunks_ok: int = 0
    chunks_bad: int = 0
    truncated_at: int | None = None
    messages: int = 0
    topics: dict[str, int] = field(default_factory=dict)


def _u16(b: bytes, o: int) -> int:
    return int.from_bytes(b[o : o + 2], "little")


def _u32(b: bytes, o: int) -> int:
    return int.from_bytes(b[o : o + 4], "little")


def _u64(b: bytes, o: int) -> int:
    return int.from_bytes(b[o : o + 8], "little")


def _string(b: bytes, o: int) -> tuple[str, int]:
    n = _u32(b, o)
    return b[o + 4 : o + 4 + n].decode("utf-8"), o + 4 + n


def _records(data: bytes) -> Iterator[tuple[int, bytes]]:
    """Records of a (decompressed) chunk body."""
    pos = 0
    while pos + 9 <= len(data):
        op, length = data[pos], _u64(data, pos + 1)
        body = data[pos + 9 : pos + 9 + length]
        if len(body) != length:
            raise ValueError("record runs past the end of its chunk")
        yield op, body
        pos += 9 + length


def _file_records(f: BinaryIO, report: RecoverReport) -> Iterator[tuple[int, bytes]]:
    """Top-level records until EOF or the first truncated one (its offset goes into the report)."""
    while True:
        start = f.tell()
        head = f.read(9)
        if not head:
            return
        if len(head) < 9:
            report.truncated_at = start
            return
        op, length = head[0], _u64(head, 1)
        if op == MCAP_MAGIC[0] and head[:8] == MCAP_MAGIC:  # trailing magic after the footer
            return
        if length > _MAX_RECORD_BYTES:
            report.truncated_at = start
            return
        body = f.read(length)
        if len(body) != length:
            report.truncated_at = start
            return
        yield op, body


def _decompress_chunk(body: bytes) -> bytes:
    uncompressed_size = _u64(body, 16)
    crc = _u32(body, 24)
    compression, o = _string(body, 28)
    size = _u64(body, o)
    payload = body[o + 8 : o + 8 + size]
    if len(payload) != size:
        raise ValueError("chunk payload shorter than declared")
    if compression == "":
        raw = payload
    elif compression == "zstd":
        if sys.version_info >= (3, 14):
            from compression import zstd  # type: ignore[import-not-found]
        else:
            from backports import zstd
        raw = zstd.decompress(payload)
    elif compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]

        raw = lz4.frame.decompress(payload)
    else:
        raise ValueError(f"unsupported chunk compression {compression!r}")
    if len(raw) != uncompressed_size:
        raise ValueError("chunk size mismatch")
    if crc and crc32(raw) != crc:
        raise ValueError("chunk CRC mismatch")
    return raw


def _parse_map(b: bytes) -> dict[str, str]:
    n = _u32(b, 0)
    out: dict[str, str] = {}
    o, end = 4, 4 + n
    while o < end:
        k, o = _string(b, o)
        v, o = _string(b, o)
        out[k] = v
    return out


class _Rebuilder:
    def __init__(self, writer: BagWriter, report: RecoverReport) -> None:
        self.writer = writer
        self.report = report
        self.schemas: dict[int, tuple[str, str]] = {}
        self.channels: dict[int, str] = {}

    def handle(self, op: int, body: bytes) -> None:
        if op == _OP_SCHEMA:
            sid = _u16(body, 0)
            name, o = _string(body, 2)
            _encoding, o = _string(body, o)
            n = _u32(body, o)
            self.schemas[sid] = (name, body[o + 4 : o + 4 + n].decode("utf-8"))
        elif op == _OP_CHANNEL:
            cid, sid = _u16(body, 0), _u16(body, 2)
            topic, o = _string(body, 4)
            _encoding, o = _string(body, o)
            meta = _parse_map(body[o:])
            if sid not in self.schemas:
                raise ValueError(f"channel {topic} references unknown schema {sid}")
            msgtype, msgdef = self.schemas[sid]
            qos = tuple(from_rosbags(q) for q in parse_qos(meta.get("offered_qos_profiles", "") or []))
            spec = TopicSpec(
                topic, msgtype, qos, type_hash=meta.get("topic_type_hash") or None, msgdef=msgdef
            )
            self.writer.add_topic(spec)
            self.channels[cid] = topic
            self.report.topics.setdefault(topic, 0)
        elif op == _OP_MESSAGE:
            cid = _u16(body, 0)
            log_time = _u64(body, 6)
            msg_topic = self.channels.get(cid)
            if msg_topic is None:
                raise ValueError(f"message on unknown channel {cid}")
            self.writer.write(msg_topic, log_time, body[22:])
            self.report.messages += 1
            self.report.topics[msg_topic] += 1


def recover_mcap(
    src: Path, out_dir: Path, registry: TypeRegistry | None = None
) -> tuple[BagSummary, RecoverReport]:
    """Stream `src` (.mcap) into a new bag at `out_dir`; keeps complete, valid chunks only."""
    report = RecoverReport()
    writer = BagWriter(out_dir, registry or TypeRegistry(), WriterOptions(reserve_bytes=0))
    try:
        f = open(src, "rb")
    except OSError as exc:
        raise RecoverError(f"{src}: cannot open ({exc.strerror or exc})") from None
    with f:
        if f.read(8) != MCAP_MAGIC:
            raise RecoverError(f"{src}: not an MCAP file (bad magic)")
        writer.open()
        rebuild = _Rebuilder(writer, report)
        for op, body in _file_records(f, report):
            if op == _OP_CHUNK:
                try:
                    raw = _decompress_chunk(body)
                    inner = list(_records(raw))
                except Exception:  # noqa: BLE001 - any decode failure means a damaged chunk
                    report.chunks_bad += 1
                    continue
                for iop, ibody in inner:
                    rebuild.handle(iop, ibody)
                report.chunks_ok += 1
            elif op in (_OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE):
                rebuild.handle(op, body)
    summary = writer.close()
    return summary, report


def recover_bag(bag: Path, out: Path | None = None) -> tuple[Path, BagSummary, RecoverReport]:
    """Recover the bag directory `bag` (or a bare .mcap) in place, or into `out`."""
    bag = bag.resolve()
    if bag.is_file() and bag.suffix == ".mcap":
        src, bag_dir = bag, bag.parent
    elif bag.is_dir():
        mcaps = sorted(p for p in bag.glob("*.mcap"))
        if not mcaps:
            raise RecoverError(f"{bag}: no .mcap file to recover")
        if len(mcaps) > 1:
            raise RecoverError(f"{bag}: {len(mcaps)} .mcap files; recover them one by one (give the file)")
        src, bag_dir = mcaps[0], bag
    else:
        raise RecoverError(f"{bag}: no such bag")
    if out is not None:
        summary, report = recover_mcap(src, out)
        return out, summary, report
    staging_parent = bag_dir.parent / f".recover-{bag_dir.name}"
    if staging_parent.exists():
        shutil.rmtree(staging_parent)
    staging = staging_parent / bag_dir.name
    try:
        summary, report = recover_mcap(src, staging)
        damaged = src.with_name(src.name + ".damaged")
        src.rename(damaged)
        for p in staging.iterdir():
            shutil.move(str(p), str(bag_dir / p.name))
        with contextlib.suppress(FileNotFoundError):
            (bag_dir / RESERVE_NAME).unlink()
    finally:
        shutil.rmtree(staging_parent, ignore_errors=True)
    return bag_dir, summary, report


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="bag_recover.sh", description="Rebuild a valid bag from an interrupted recording."
    )
    parser.add_argument("bag", type=Path, help="bag directory (or a .mcap file)")
    parser.add_argument(
        "-o", "--output", type=Path, default=None, help="write the recovered bag here instead"
    )
    args = parser.parse_args(argv)
    try:
        out, summary, report = recover_bag(args.bag, args.output)
    except (RecoverError, OSError) as exc:
        print(f"bag_recover: {exc}", file=sys.stderr)
        return 2
    tail = f", file truncated at byte {report.truncated_at}" if report.truncated_at is not None else ""
    bad = f", {report.chunks_bad} corrupt chunk(s) skipped" if report.chunks_bad else ""
    print(
        f"bag_recover: {out}: {summary.messages} messages on {len(summary.messages_per_topic)} topics "
        f"from {report.chunks_ok} complete chunk(s){bad}{tail}"
    )
    return 0 if report.chunks_ok or summary.messages else 2


if __name__ == "__main__":
    sys.exit(main())
