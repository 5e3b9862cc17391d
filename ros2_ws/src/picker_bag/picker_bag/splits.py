"""One bag in several splits: what a recorder started again for the same run adds, and how it stays one bag.

A bag directory NAME holds NAME.mcap (split 0) and, from every recorder started again into it (the
supervisor's respawn, `resume_split`), NAME_1.mcap, NAME_2.mcap, ... (rosbag2's own split layout: one
metadata.yaml whose relative_file_paths lists every file in order). A split whose recorder was killed has no
summary or footer: `repair` rebuilds it in place from its complete chunks (picker_bag.recover; the original
kept as NAME_k.mcap.damaged). `write_metadata` then describes all splits in one metadata.yaml (message counts
summed per topic, the first split's QoS and type hash of a topic), so every reader (rosbags, ros2 bag,
picker_eval) reads the run as one bag. Tests: tests/unit/test_bag_splits.py.
"""

from __future__ import annotations

import os
import re
import shutil
from pathlib import Path
from typing import Any

import yaml
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.rosbag2.storage_mcap import McapReader

from .recover import MCAP_MAGIC, RecoverError, RecoverReport, _parse_map, recover_mcap
from .writer import RESERVE_NAME

FOOTER_BYTES = 37  # MCAP footer record (9 + 8 + 8 + 4 bytes + opcode/length) and the closing magic is 8 more


def split_index(bag: Path, path: Path) -> int | None:
    """The split number of `path` in bag directory `bag` (0 for NAME.mcap), None for any other file."""
    if path.name == f"{bag.name}.mcap":
        return 0
    m = re.fullmatch(re.escape(bag.name) + r"_(\d+)\.mcap", path.name)
    return int(m.group(1)) if m and int(m.group(1)) > 0 else None


def split_files(bag: Path) -> list[Path]:
    """The bag's splits in order."""
    found = [(split_index(bag, p), p) for p in bag.glob("*.mcap")]
    return [p for i, p in sorted((i, p) for i, p in found if i is not None)]


def next_split(bag: Path) -> int:
    files = split_files(bag)
    return 0 if not files else max(int(split_index(bag, p) or 0) for p in files) + 1


def is_complete(path: Path) -> bool:
    """The file ends with an MCAP footer and the closing magic (its writer closed it)."""
    try:
        size = path.stat().st_size
        if size < len(MCAP_MAGIC) * 2 + FOOTER_BYTES:
            return False
        with open(path, "rb") as f:
            f.seek(-len(MCAP_MAGIC), os.SEEK_END)
            return f.read() == MCAP_MAGIC
    except OSError:
        return False


def repair(path: Path) -> RecoverReport:
    """Rebuild the interrupted split `path` in place from its complete chunks (the original kept as
    PATH.damaged); a file that is not even an MCAP (killed before its header) is only moved aside."""
    staging = path.parent / f".repair_{path.stem}"
    shutil.rmtree(staging, ignore_errors=True)
    try:
        try:
            _summary, report = recover_mcap(path, staging)
        except RecoverError:
            os.replace(path, path.with_name(path.name + ".damaged"))
            return RecoverReport()
        os.replace(path, path.with_name(path.name + ".damaged"))
        os.replace(staging / f"{staging.name}.mcap", path)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return report


def repair_all(bag: Path) -> list[Path]:
    """Repair every interrupted split of `bag`; the repaired files."""
    fixed = []
    for p in split_files(bag):
        if not is_complete(p):
            repair(p)
            fixed.append(p)
    return fixed


def _split_info(path: Path) -> dict[str, Any]:
    reader = McapReader(path)
    reader.open()
    try:
        topics: dict[str, dict[str, Any]] = {}
        for conn in reader.connections:
            meta = _parse_map(reader.channels[conn.id].metadata) if conn.id in reader.channels else {}
            t = topics.setdefault(conn.topic, {"type": conn.msgtype, "count": 0,
                                               "qos": dump_qos_v9(list(conn.ext.offered_qos_profiles)),  # type: ignore[union-attr]
                                               "hash": meta.get("topic_type_hash", "")})
            t["count"] += int(conn.msgcount)
        md = reader.metadata
        return {"count": int(md.message_count), "start": int(md.start_time) if md.message_count else None,
                "end": int(md.end_time) - 1 if md.message_count else None, "topics": topics}
    finally:
        reader.close()


def write_metadata(bag: Path, custom: dict[str, str] | None = None) -> dict[str, Any]:
    """metadata.yaml describing every split of `bag` (each must be complete: `repair_all` first); returns it."""
    files = split_files(bag)
    if not files:
        raise FileNotFoundError(f"{bag}: no split files")
    infos = [(p, _split_info(p)) for p in files]
    topics: dict[str, dict[str, Any]] = {}
    for _, info in infos:
        for name, t in info["topics"].items():
            if name in topics:
                topics[name]["count"] += t["count"]
            else:
                topics[name] = dict(t)
    starts = [i["start"] for _, i in infos if i["start"] is not None]
    ends = [i["end"] for _, i in infos if i["end"] is not None]
    start = min(starts) if starts else 0
    duration = max(0, max(ends) - start) if ends else 0
    entries = []
    for p, i in infos:
        s0 = i["start"] if i["start"] is not None else 0
        entries.append({"path": p.name, "starting_time": {"nanoseconds_since_epoch": s0},
                        "duration": {"nanoseconds": max(0, (i["end"] or s0) - s0)}, "message_count": i["count"]})
    damaged = sorted(p.name for p in bag.glob("*.mcap.damaged"))
    data = {"recorder": "picker_bag", "splits": str(len(files)), "complete": "false" if damaged else "true"}
    if damaged:
        data["repaired_from"] = ",".join(damaged)
    data.update(custom or {})
    doc = {"rosbag2_bagfile_information": {
        "version": 9, "storage_identifier": "mcap", "relative_file_paths": [p.name for p in files],
        "duration": {"nanoseconds": duration}, "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(i["count"] for _, i in infos),
        "topics_with_message_count": [
            {"topic_metadata": {"name": name, "type": t["type"], "serialization_format": "cdr",
                                "offered_qos_profiles": t["qos"], "type_description_hash": t["hash"]},
             "message_count": t["count"]} for name, t in topics.items()],
        "compression_format": "", "compression_mode": "", "files": entries, "custom_data": data,
        "ros_distro": "rosbags"}}
    tmp = bag / ".metadata.yaml.tmp"
    tmp.write_text(yaml.safe_dump(doc, sort_keys=False))
    os.replace(tmp, bag / "metadata.yaml")
    (bag / RESERVE_NAME).unlink(missing_ok=True)
    return doc




def described(bag: Path) -> bool:
    """metadata.yaml lists exactly the bag's splits, and each is complete (nothing to recover)."""
    try:
        info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
        listed = [str(p) for p in info["relative_file_paths"]]
    except (OSError, KeyError, TypeError, yaml.YAMLError):
        return False
    files = split_files(bag)
    return listed == [p.name for p in files] and all(is_complete(p) for p in files)


def main(argv: list[str] | None = None) -> int:
    """`python -m picker_bag.splits BAG`: exit 0 when the bag needs no recovery (see `described`), 1 else."""
    import sys

    args = list(sys.argv[1:] if argv is None else argv)
    if len(args) != 1:
        print("usage: python -m picker_bag.splits BAG", file=sys.stderr)
        return 2
    return 0 if described(Path(args[0])) else 1


if __name__ == "__main__":
    raise SystemExit(main())
