"""One run in several splits (picker_bag.splits): a recorder started again into its bag writes NAME_k.mcap,
an interrupted split is repaired in place, and one metadata.yaml makes every reader see one bag, in order,
nothing lost but the interrupted tail."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
import yaml
from mcap.reader import make_reader
from picker_bag.reader import iter_messages, read_info
from picker_bag.recover import recover_bag
from picker_bag.splits import is_complete, next_split, repair_all, split_files, write_metadata
from picker_bag.types import TypeRegistry
from picker_bag.writer import BagExistsError, BagWriter, TopicSpec, WriterOptions

TOPICS = [TopicSpec("/chatter", "std_msgs/msg/String"), TopicSpec("/other", "std_msgs/msg/String")]


@pytest.fixture(scope="module")
def reg() -> TypeRegistry:
    return TypeRegistry()


def _string(reg: TypeRegistry, text: str) -> bytes:
    ts = reg.store
    return bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=text), "std_msgs/msg/String"))


def _split(bag: Path, reg: TypeRegistry, index: int, t0: int, n: int, kill: bool = False) -> list[bytes]:
    """Write split `index` of `bag` (n messages from t0 s, alternating topics); `kill`: stop as a SIGKILL
    would (the last chunk pending, no summary). Returns the messages that must survive."""
    w = BagWriter(bag, reg, WriterOptions(split_index=index, chunk_bytes=4096))
    w.open()
    for spec in TOPICS:
        w.add_topic(spec)
    sent = []
    for k in range(n):
        data = _string(reg, f"split {index} msg {k:05d} " + "x" * 40)
        w.write(TOPICS[k % 2].name, (t0 + k) * 10**9 // 10, data)
        sent.append(data)
    if kill:
        storage = w._storage()
        kept = sum(storage.persisted_counts.values())  # messages in complete chunks
        w.abort()
        return sent[:kept]
    w.close()
    return sent


def test_three_splits_one_killed_read_as_one_bag_in_order(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "run"
    first = _split(bag, reg, 0, 0, 300, kill=True)  # the first recorder was killed
    assert next_split(bag) == 1 and not is_complete(bag / "run.mcap")
    assert [p.name for p in repair_all(bag)] == ["run.mcap"] and (bag / "run.mcap.damaged").exists()
    second = _split(bag, reg, 1, 1000, 300)  # its successor closed cleanly (then was SIGTERMed, say)
    third = _split(bag, reg, 2, 2000, 200)
    assert [p.name for p in split_files(bag)] == ["run.mcap", "run_1.mcap", "run_2.mcap"]
    doc = write_metadata(bag)["rosbag2_bagfile_information"]
    assert doc["relative_file_paths"] == ["run.mcap", "run_1.mcap", "run_2.mcap"]
    assert doc["custom_data"]["complete"] == "false" and doc["custom_data"]["splits"] == "3"
    info = read_info(bag)
    expected = first + second + third
    assert info.message_count == len(expected) and len(info.files) == 3
    assert {t.name: t.count for t in info.topics} == {"/chatter": (len(first) + 1) // 2 + 150 + 100,
                                                      "/other": len(first) // 2 + 150 + 100}
    got = [d for *_, d in iter_messages(bag)]
    assert got == expected  # one run: every split's messages, in time order
    for p in split_files(bag):  # each split is a valid MCAP on its own (an independent reader)
        with open(p, "rb") as f:
            assert make_reader(f).get_summary() is not None


def test_bag_recover_repairs_an_interrupted_last_split_and_describes_all(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "run"
    a = _split(bag, reg, 0, 0, 200)
    b = _split(bag, reg, 1, 500, 400, kill=True)  # the last recorder was killed too: no metadata for split 1
    assert [d for *_, d in iter_messages(bag)] == a  # the old metadata.yaml describes split 0 only
    out = tmp_path / "copy"
    recover_bag(bag, out)
    assert [d for *_, d in iter_messages(out)] == a + b and not is_complete(bag / "run_1.mcap")
    _, summary, report = recover_bag(bag)  # in place
    assert summary.messages == len(a) + len(b) and report.chunks_ok >= 1
    assert [d for *_, d in iter_messages(bag)] == a + b
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["run.mcap", "run_1.mcap"]


def test_the_script_recovers_splits(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "run"
    a = _split(bag, reg, 0, 0, 100, kill=True)
    b = _split(bag, reg, 1, 500, 100, kill=True)
    root = Path(__file__).resolve().parents[2]
    proc = subprocess.run([str(root / "scripts" / "bag_recover.sh"), str(bag)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert [d for *_, d in iter_messages(bag)] == a + b


def test_a_split_never_overwrites_and_needs_its_bag(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "run"
    with pytest.raises(BagExistsError, match="no bag"):
        BagWriter(bag, reg, WriterOptions(split_index=1)).open()
    _split(bag, reg, 0, 0, 10)
    _split(bag, reg, 1, 10, 10)
    with pytest.raises(BagExistsError, match="exists"):
        BagWriter(bag, reg, WriterOptions(split_index=1)).open()



def test_described_says_when_a_bag_needs_recovery(tmp_path: Path, reg: TypeRegistry) -> None:
    from picker_bag.splits import described

    bag = tmp_path / "run"
    _split(bag, reg, 0, 0, 50)
    assert described(bag)
    _split(bag, reg, 1, 100, 50, kill=True)  # metadata.yaml still names split 0 only
    assert not described(bag)
    recover_bag(bag)
    assert described(bag)
