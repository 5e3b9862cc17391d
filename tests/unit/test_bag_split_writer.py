"""Splitting a recording by size or duration (picker_bag.split_writer, `ros2 bag record -b/-d`): every split a
complete MCAP of its own, one metadata.yaml over all, and every reader sees one bag with every message."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from picker_bag.reader import iter_messages, read_info
from picker_bag.split_writer import SplitWriter
from picker_bag.splits import split_files
from picker_bag.types import TypeRegistry
from picker_bag.writer import TopicSpec, WriterOptions
from rosbags.highlevel import AnyReader

TOPICS = [TopicSpec("/chatter", "std_msgs/msg/String"), TopicSpec("/other", "std_msgs/msg/String")]


@pytest.fixture(scope="module")
def reg() -> TypeRegistry:
    return TypeRegistry()


def _write(bag: Path, reg: TypeRegistry, n: int, dt_ns: int, **limits: int) -> list[bytes]:
    w = SplitWriter(bag, reg, WriterOptions(chunk_bytes=4096, compress=False), **limits)
    w.open()
    w.add_topic(TOPICS[0])
    sent = []
    ts = reg.store
    for k in range(n):
        if k == 10:
            w.add_topic(TOPICS[1])  # a topic that appears mid-recording goes into every later split
        topic = TOPICS[k % 2 if k >= 10 else 0].name
        data = bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=f"m{k:05d}" + "x" * 200),
                                      "std_msgs/msg/String"))
        w.write(topic, 10**9 + k * dt_ns, data)
        sent.append(data)
    summary = w.close()
    assert summary.messages == n
    return sent


def test_size_splits_read_as_one_bag(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "sized"
    sent = _write(bag, reg, 600, 10**7, max_bytes=40_000)
    files = split_files(bag)
    assert len(files) >= 3, files
    for p in files[:-1]:  # a split ends at the first chunk past the limit
        assert 40_000 <= p.stat().st_size < 40_000 + 2 * 4096 + 8192, (p, p.stat().st_size)
    for p in files:
        with open(p, "rb") as f:
            assert make_reader(f).get_summary() is not None
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [p.name for p in files] and meta["message_count"] == 600
    info = read_info(bag)
    assert info.message_count == 600 and len(info.files) == len(files)
    assert [d for *_, d in iter_messages(bag)] == sent
    with AnyReader([bag]) as reader:  # rosbags, as picker_eval opens bags
        assert sum(1 for _ in reader.messages()) == 600


def test_duration_splits(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "timed"
    sent = _write(bag, reg, 100, 10**8, max_duration_ns=3 * 10**9)  # 10 s of messages, 3 s a split
    files = split_files(bag)
    assert [p.name for p in files] == ["timed.mcap", "timed_1.mcap", "timed_2.mcap", "timed_3.mcap"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert [f["message_count"] for f in meta["files"]] == [30, 30, 30, 10]
    assert [d for *_, d in iter_messages(bag)] == sent


def test_no_limit_is_one_file(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "one"
    _write(bag, reg, 50, 10**7)
    assert [p.name for p in split_files(bag)] == ["one.mcap"]
