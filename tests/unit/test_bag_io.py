"""Bag writing/reading without a ROS graph: round trips, type hashes, overwrite policy, SIGKILL recovery,
disk full, corrupt input."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from picker_bag.qos import (
    DURABILITY_TRANSIENT_LOCAL,
    RELIABILITY_BEST_EFFORT,
    QosSpec,
    player_offer,
    recorder_min_depth,
    recorder_request,
)
from picker_bag.reader import BagReadError, iter_messages, read_info
from picker_bag.recover import recover_bag
from picker_bag.types import TypeRegistry, UnknownMessageTypeError
from picker_bag.writer import BagExistsError, BagWriter, TopicSpec, WriterOptions, write_bag

ROOT = Path(__file__).resolve().parents[2]
PYMCAP = str(Path(sys.executable).with_name("pymcap-cli"))


@pytest.fixture(scope="module")
def reg() -> TypeRegistry:
    return TypeRegistry()


def _string(reg: TypeRegistry, text: str) -> bytes:
    ts = reg.store
    return bytes(ts.serialize_cdr(ts.types["std_msgs/msg/String"](data=text), "std_msgs/msg/String"))


def _image(reg: TypeRegistry, k: int, rng: np.random.Generator) -> bytes:
    ts = reg.store
    stamp = ts.types["builtin_interfaces/msg/Time"](sec=k, nanosec=0)
    header = ts.types["std_msgs/msg/Header"](stamp=stamp, frame_id="cam")
    data = rng.integers(0, 255, size=120 * 160 * 3, dtype=np.uint8)
    msg = ts.types["sensor_msgs/msg/Image"](
        header=header, height=120, width=160, encoding="rgb8", is_bigendian=0, step=480, data=data
    )
    return bytes(ts.serialize_cdr(msg, "sensor_msgs/msg/Image"))


def _doctor(mcap: Path) -> int:
    """pymcap-cli doctor (an independent MCAP checker; ~3 s per call, so used sparingly)."""
    return subprocess.run([PYMCAP, "doctor", str(mcap)], capture_output=True, text=True).returncode


def _mcap_valid(mcap: Path) -> int:
    """The `mcap` library reads the summary and every message: number of messages."""
    from mcap.reader import make_reader

    with open(mcap, "rb") as f:
        r = make_reader(f)
        assert r.get_summary() is not None, f"{mcap}: no summary"
        return sum(1 for _ in r.iter_messages())


def test_round_trip_bytes_metadata_and_channel_hash(tmp_path: Path, reg: TypeRegistry) -> None:
    rng = np.random.default_rng(1)
    msgs = []
    for k in range(40):
        msgs.append(("/chatter", 10**9 + k * 10**7, _string(reg, f"msg {k}")))
        if k % 4 == 0:
            msgs.append(("/cam/image_raw", 10**9 + k * 10**7 + 1, _image(reg, k, rng)))
    tl = QosSpec(durability=DURABILITY_TRANSIENT_LOCAL, depth=1)
    topics = [
        TopicSpec("/chatter", "std_msgs/msg/String", (QosSpec(depth=7),)),
        TopicSpec("/cam/image_raw", "sensor_msgs/msg/Image", (QosSpec(reliability=RELIABILITY_BEST_EFFORT),)),
        TopicSpec("/tf_static", "tf2_msgs/msg/TFMessage", (tl,)),
    ]
    bag = tmp_path / "rt"
    summary = write_bag(bag, reg, topics, msgs, WriterOptions(chunk_bytes=64 * 1024))
    assert summary.messages == len(msgs) and summary.chunks > 1

    back = list(iter_messages(bag))
    assert [(t, n, d) for t, _typ, n, d in back] == sorted(msgs, key=lambda m: m[1])

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9 and meta["storage_identifier"] == "mcap"
    by_name = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert by_name["/chatter"]["message_count"] == 40
    assert (
        by_name["/tf_static"]["topic_metadata"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    )
    img_hash = by_name["/cam/image_raw"]["topic_metadata"]["type_description_hash"]
    assert img_hash == reg.rihs01("sensor_msgs/msg/Image")

    # rosbag2's MCAP channel metadata carries both keys; schemas are ros2msg, profile ros2, chunks zstd.
    from mcap.reader import make_reader

    with open(bag / "rt.mcap", "rb") as f:
        r = make_reader(f)
        summ = r.get_summary()
        assert r.get_header().profile == "ros2"
        chans = {c.topic: c for c in summ.channels.values()}
        assert chans["/cam/image_raw"].metadata["topic_type_hash"] == img_hash
        assert "offered_qos_profiles" in chans["/chatter"].metadata
        assert {s.encoding for s in summ.schemas.values()} == {"ros2msg"}
        # Text chunks are zstd; chunks of random image noise are stored as is (compression probe).
        kinds = {ci.compression for ci in summ.chunk_indexes}
        assert "zstd" in kinds and kinds <= {"zstd", ""}
    assert _doctor(bag / "rt.mcap") == 0

    info = read_info(bag)
    assert info.message_count == len(msgs)
    assert info.topic("/tf_static").offered_qos[0].durability == DURABILITY_TRANSIENT_LOCAL


def test_type_hashes_match_rosidl(reg: TypeRegistry) -> None:
    """RIHS01 from our definitions equals the hash rosidl generated at build time (share/*/*.json)."""
    share = ROOT / "ros2_ws" / "install" / "picker_interfaces" / "share" / "picker_interfaces"
    checked = 0
    for js in [*sorted((share / "msg").glob("*.json")), share / "action" / "Pick.json"]:
        for entry in json.loads(js.read_text())["type_hashes"]:
            name = entry["type_name"]
            if name.startswith("picker_interfaces/") and (
                "/msg/" in name
                or name.rsplit("_", 1)[-1] in ("Goal", "Result", "Feedback", "FeedbackMessage")
            ):
                assert reg.rihs01(name) == entry["hash_string"], name
                checked += 1
    assert checked >= 9
    # Standard types: rosbags' Jazzy store against the installed rosidl hashes.
    venv_share = Path(sys.prefix) / "share"
    for name in (
        "sensor_msgs/msg/Image",
        "tf2_msgs/msg/TFMessage",
        "rosgraph_msgs/msg/Clock",
        "nav_msgs/msg/Odometry",
    ):
        pkg, _, typ = name.split("/")
        js = venv_share / pkg / "msg" / f"{typ}.json"
        if not js.exists():
            js = ROOT / "ros2_ws" / "install" / pkg / "share" / pkg / "msg" / f"{typ}.json"
        want = next(
            e["hash_string"] for e in json.loads(js.read_text())["type_hashes"] if e["type_name"] == name
        )
        assert reg.rihs01(name) == want, name


def test_unknown_type_is_named(reg: TypeRegistry) -> None:
    with pytest.raises(UnknownMessageTypeError, match="no_such_pkg/msg/Thing"):
        reg.ensure("no_such_pkg/msg/Thing")


def test_existing_directory_refused_unless_overwrite(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "b"
    topics = [TopicSpec("/chatter", "std_msgs/msg/String")]
    write_bag(bag, reg, topics, [("/chatter", 1, _string(reg, "a"))])
    with pytest.raises(BagExistsError, match="--overwrite"):
        write_bag(bag, reg, topics, [("/chatter", 1, _string(reg, "b"))])
    write_bag(bag, reg, topics, [("/chatter", 5, _string(reg, "c"))], WriterOptions(overwrite=True))
    assert [d for *_, d in iter_messages(bag)] == [_string(reg, "c")]
    other = tmp_path / "not_a_bag"
    other.mkdir()
    (other / "notes.txt").write_text("keep me")
    with pytest.raises(BagExistsError, match="does not look like a bag"):
        write_bag(other, reg, topics, [], WriterOptions(overwrite=True))
    assert (other / "notes.txt").read_text() == "keep me"


def _kill_while_writing(bag: Path, n: int) -> list[bytes]:
    """A child writes n messages then SIGKILLs itself (no close): what a crashed recorder leaves."""
    code = f"""
import os, signal
from picker_bag.types import TypeRegistry
from picker_bag.writer import BagWriter, TopicSpec, WriterOptions
reg = TypeRegistry(); ts = reg.store
w = BagWriter({str(bag)!r}, reg, WriterOptions(chunk_bytes=8192, chunk_max_age_s=10.0))
w.open(); w.add_topic(TopicSpec('/chatter', 'std_msgs/msg/String'))
for k in range({n}):
    m = ts.types['std_msgs/msg/String'](data='payload %05d ' % k + 'x' * 64)
    w.write('/chatter', 10**9 + k * 10**6, bytes(ts.serialize_cdr(m, 'std_msgs/msg/String')))
os.kill(os.getpid(), signal.SIGKILL)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    reg = TypeRegistry()
    ts = reg.store
    return [
        bytes(
            ts.serialize_cdr(
                ts.types["std_msgs/msg/String"](data=f"payload {k:05d} " + "x" * 64), "std_msgs/msg/String"
            )
        )
        for k in range(n)
    ]


def test_sigkill_leaves_a_recoverable_prefix(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    sent = _kill_while_writing(bag, 2000)
    assert not (bag / "metadata.yaml").exists()
    with pytest.raises(BagReadError, match="bag_recover"):
        read_info(bag)
    out, summary, report = recover_bag(bag)
    assert report.chunks_ok > 10 and report.chunks_bad == 0
    got = [d for *_, d in iter_messages(out)]
    # Everything up to the last complete chunk (8 KiB ~ 80 messages) survives, byte for byte, in order.
    assert 2000 - 100 <= len(got) < 2000
    assert got == sent[: len(got)]
    assert (bag / "killed.mcap.damaged").exists()
    assert _mcap_valid(bag / "killed.mcap") == len(got)


def test_truncated_mid_chunk_recovers_earlier_chunks(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "t"
    msgs = [("/chatter", 10**9 + k, _string(reg, f"{k:06d}" * 20)) for k in range(3000)]
    write_bag(
        bag, reg, [TopicSpec("/chatter", "std_msgs/msg/String")], msgs, WriterOptions(chunk_bytes=16384)
    )
    mcap = bag / "t.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])
    with pytest.raises(BagReadError, match="corrupt or truncated"):
        list(iter_messages(bag))
    out = tmp_path / "t_recovered"
    _, summary, report = recover_bag(bag, out)
    assert report.truncated_at is not None
    got = [d for *_, d in iter_messages(out)]
    assert 0 < len(got) < 3000 and got == [m[2] for m in msgs[: len(got)]]
    assert mcap.read_bytes() == data[: len(data) // 2]  # -o leaves the input alone


def test_corrupt_chunk_is_one_clear_error(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "c"
    msgs = [("/chatter", 10**9 + k, _string(reg, f"{k:06d}" * 20)) for k in range(2000)]
    write_bag(
        bag, reg, [TopicSpec("/chatter", "std_msgs/msg/String")], msgs, WriterOptions(chunk_bytes=16384)
    )
    mcap = bag / "c.mcap"
    from mcap.reader import make_reader

    with open(mcap, "rb") as f:
        chunk = make_reader(f).get_summary().chunk_indexes[1]
    raw = bytearray(mcap.read_bytes())
    mid = chunk.chunk_start_offset + chunk.chunk_length // 2
    raw[mid : mid + 32] = bytes(32)  # zero a stretch inside the second chunk's compressed payload
    mcap.write_bytes(bytes(raw))
    with pytest.raises(BagReadError) as exc:
        list(iter_messages(bag))
    assert "\n" not in str(exc.value) and str(bag) in str(exc.value)


def test_size_budget_stops_with_a_valid_bag(tmp_path: Path, reg: TypeRegistry) -> None:
    bag = tmp_path / "full"
    w = BagWriter(bag, reg, WriterOptions(chunk_bytes=8192, max_bytes=100_000, reserve_bytes=0))
    stops: list[str] = []
    w.on_stop = stops.append
    w.open()
    w.add_topic(TopicSpec("/chatter", "std_msgs/msg/String"))
    rng = np.random.default_rng(3)  # random hex: zstd cannot shrink it below the budget
    payloads = [_string(reg, f"{k:06d}" + rng.bytes(100).hex()) for k in range(2000)]
    accepted = sum(w.write("/chatter", 10**9 + k, p) for k, p in enumerate(payloads))
    summary = w.close()
    assert stops and "disk full" in stops[0] and summary.stopped_reason
    got = [d for *_, d in iter_messages(bag)]
    assert 0 < len(got) <= accepted < 2000
    assert got == payloads[: len(got)] and summary.messages == len(got)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["custom_data"]["complete"] == "false" and meta["message_count"] == len(got)
    assert _mcap_valid(bag / "full.mcap") == len(got)


def test_real_file_size_limit_efbig(tmp_path: Path) -> None:
    """The OS refusing writes (RLIMIT_FSIZE -> EFBIG, like ENOSPC) stops the bag validly."""
    bag = tmp_path / "efbig"
    code = f"""
import resource, signal
signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
resource.setrlimit(resource.RLIMIT_FSIZE, (200_000, 200_000))
from picker_bag.types import TypeRegistry
from picker_bag.writer import BagWriter, TopicSpec, WriterOptions
import numpy as np
rng = np.random.default_rng(4)
reg = TypeRegistry(); ts = reg.store
w = BagWriter({str(bag)!r}, reg, WriterOptions(chunk_bytes=8192, reserve_bytes=4096))
w.open(); w.add_topic(TopicSpec('/chatter', 'std_msgs/msg/String'))
n = 0
for k in range(5000):
    m = ts.types['std_msgs/msg/String'](data='%06d' % k + rng.bytes(150).hex())
    n += w.write('/chatter', 10**9 + k, bytes(ts.serialize_cdr(m, 'std_msgs/msg/String')))
s = w.close()
print(n, s.messages, s.stopped_reason)
"""
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    accepted, kept, reason = proc.stdout.split(maxsplit=2)
    assert "disk full" in reason and 0 < int(kept) <= int(accepted) < 5000
    assert len(list(iter_messages(bag))) == int(kept)
    assert _doctor(bag / "efbig.mcap") == 0


def test_qos_policies() -> None:
    rel, be = QosSpec(), QosSpec(reliability=RELIABILITY_BEST_EFFORT)
    tl = QosSpec(durability=DURABILITY_TRANSIENT_LOCAL, depth=1)
    assert recorder_request([rel, rel]).reliable and not recorder_request([rel, be]).reliable
    assert recorder_request([tl]).transient_local and not recorder_request([tl, rel]).transient_local
    assert recorder_request([QosSpec(depth=5000)]).depth == 5000 and recorder_request([rel]).depth == 2000
    assert (
        recorder_min_depth("sensor_msgs/msg/Image") == 100
        and recorder_min_depth("tf2_msgs/msg/TFMessage") == 2000
    )
    assert player_offer([be, rel]).reliable and player_offer([tl, rel]).transient_local
    assert not player_offer([be]).reliable


def test_missing_bag_and_not_a_bag(tmp_path: Path) -> None:
    with pytest.raises(BagReadError, match="no such bag"):
        read_info(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagReadError, match="not a bag"):
        read_info(tmp_path / "empty")


def test_writer_rejects_unregistered_topic(tmp_path: Path, reg: TypeRegistry) -> None:
    w = BagWriter(tmp_path / "x", reg, WriterOptions(reserve_bytes=0))
    w.open()
    from picker_bag.writer import BagWriteError

    with pytest.raises(BagWriteError, match="/nope"):
        w.write("/nope", 1, b"")
    w.close()
    assert os.path.exists(tmp_path / "x" / "metadata.yaml")
