"""The recorder node against real publisher processes (private DDS domain, see conftest)."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

import yaml
from rosgraph import wait_for

PROCS = Path(__file__).parent / "procs"
sys.path.insert(0, str(PROCS))


def _recorded(bag: Path) -> dict[str, list[bytes]]:
    from picker_bag.reader import iter_messages

    out: dict[str, list[bytes]] = {}
    for topic, _typ, _t, data in iter_messages(bag):
        out.setdefault(topic, []).append(data)
    return out


def _same_cdr(recorded: list[bytes], expected: list[bytes]) -> bool:
    """Byte equality up to the 0-3 zero bytes of CDR end padding that DDS adds on the wire."""
    return len(recorded) == len(expected) and all(
        r[: len(e)] == e and len(r) - len(e) < 4 and not any(r[len(e) :]) for r, e in zip(recorded, expected)
    )


def _wait_recording(rec, topics: list[str], timeout: float = 30.0) -> None:  # noqa: ANN001
    wait_for(lambda: all(f"recording {t} " in rec.output() for t in topics) or not rec.alive(), timeout,
             what=f"recorder subscribed to {topics}")  # fmt: skip
    assert rec.alive(), rec.output()


def test_records_every_message_byte_for_byte(launch, run_script, tmp_path: Path) -> None:
    from bag_talker import image, static_tf
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    bag = tmp_path / "run"
    talker = run_script(PROCS / "bag_talker.py", "--count", "150", "--rate", "150")
    rec = launch("picker_bag", "recorder", "-p", f"output:={bag}")
    _wait_recording(rec, ["/chatter", "/cam", "/tf_static"])
    wait_for(lambda: "bag_talker: done" in talker.output() or not talker.alive(), 60.0, what="talker done")
    assert "bag_talker: done" in talker.output(), talker.output()
    talker.wait(10.0)
    assert rec.stop() == 0, rec.log_path.read_text()
    assert "messages on" in rec.log_path.read_text()  # the summary line (stop() closed the log)

    got = _recorded(bag)
    assert _same_cdr(got["/chatter"], [serialize_message(String(data=f"msg {k}")) for k in range(150)])
    stamps = [int.from_bytes(d[4:8], "little") for d in got["/cam"]]  # header.stamp.sec = k
    assert stamps == list(range(150)), f"best-effort images lost or reordered: {len(stamps)} recorded"
    # Images: same messages (serialize_message leaves alignment padding bytes uninitialised, DDS zeroes
    # them, so compare decoded) and the same sizes.
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import Image

    assert all(deserialize_message(d, Image) == image(k) for k, d in enumerate(got["/cam"]))
    assert {len(d) for d in got["/cam"]} == {len(serialize_message(image(0)))}
    # /tf_static was published before the recorder subscribed: transient local matching still got it.
    from tf2_msgs.msg import TFMessage

    assert [deserialize_message(d, TFMessage) for d in got["/tf_static"]] == [static_tf()]

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t["topic_metadata"] for t in meta["topics_with_message_count"]}
    assert topics["/tf_static"]["offered_qos_profiles"][0]["durability"] == "transient_local"
    assert topics["/cam"]["offered_qos_profiles"][0]["reliability"] == "best_effort"
    from picker_bag.types import TypeRegistry

    assert topics["/cam"]["type_description_hash"] == TypeRegistry().rihs01("sensor_msgs/msg/Image")
    assert meta["custom_data"]["complete"] == "true"


def test_late_topic_listed_topics_and_sigterm(launch, run_script, tmp_path: Path) -> None:
    bag = tmp_path / "listed"
    rec = launch("picker_bag", "recorder", "-p", f"output:={bag}", "-p", "all_topics:=false",
                 "-p", "topics:=/chatter,/cam,/late")  # fmt: skip
    talker = run_script(PROCS / "bag_talker.py", "--count", "60", "--rate", "60", "--late-topic")
    wait_for(lambda: "bag_talker: done" in talker.output() or not talker.alive(), 90.0, what="talker done")
    assert "bag_talker: done" in talker.output(), talker.output() + rec.output()
    talker.wait(10.0)
    rec.proc.send_signal(signal.SIGTERM)
    assert rec.wait(30.0) == 0, rec.output()
    got = _recorded(bag)
    assert set(got) == {"/chatter", "/cam", "/late"}  # no /tf_static, /rosout: not listed
    assert len(got["/chatter"]) == 60 and len(got["/late"]) == 30


def test_existing_output_is_refused(launch, tmp_path: Path) -> None:
    bag = tmp_path / "exists"
    bag.mkdir()
    (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    rec = launch("picker_bag", "recorder", "-p", f"output:={bag}")
    assert rec.wait(30.0) == 2
    assert "--overwrite" in rec.output()
    assert (bag / "metadata.yaml").read_text() == "rosbag2_bagfile_information: {}\n"


def test_cli_record_splits_by_size_and_reads_back_as_one_run(node, procs, env, run_script, tmp_path: Path) -> None:  # noqa: ANN001
    """`ros2 bag record -b BYTES` (the fallback CLI) of a real graph writes several complete splits; `ros2 bag
    info` lists them as one bag, the messages are every one published, and `ros2 bag play` replays them all."""
    import subprocess

    from picker_bag.reader import read_info
    from picker_bag.splits import split_files
    from rclpy.serialization import serialize_message
    from rosgraph import ROOT, NodeProcess
    from std_msgs.msg import String

    ros2 = str(ROOT / "scripts" / "bin" / "ros2")
    bag = tmp_path / "split"
    rec = NodeProcess([ros2, "bag", "record", "-b", "1000000", "-o", str(bag), "--topics", "/chatter", "/cam"],
                      env, tmp_path / "record.log")
    procs.append(rec)
    talker = run_script(PROCS / "bag_talker.py", "--count", "150", "--rate", "50")  # waits for the recorder
    _wait_recording(rec, ["/chatter", "/cam"])
    wait_for(lambda: "bag_talker: done" in talker.output() or not talker.alive(), 60.0, what="talker done")
    assert "bag_talker: done" in talker.output(), talker.output()
    assert rec.stop() == 0, rec.output()

    files = split_files(bag)
    assert len(files) >= 3, [p.name for p in files]  # 150 images of 57.6 kB, 1 MB a split
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == [p.name for p in files]
    got = _recorded(bag)
    assert _same_cdr(got["/chatter"], [serialize_message(String(data=f"msg {k}")) for k in range(150)])
    assert [int.from_bytes(d[4:8], "little") for d in got["/cam"]] == list(range(150))
    info = subprocess.run([ros2, "bag", "info", str(bag)], env=env, capture_output=True, text=True, timeout=60)
    assert info.returncode == 0, info.stderr
    assert all(p.name in info.stdout for p in files) and "Messages:          300" in info.stdout, info.stdout
    assert read_info(bag).message_count == 300

    from picker_common import qos

    replayed: list[str] = []
    node.create_subscription(String, "/chatter", lambda m: replayed.append(m.data), qos.STATE)
    play = NodeProcess([ros2, "bag", "play", str(bag), "--topics", "/chatter", "-d", "2"], env,
                       tmp_path / "play.log")
    procs.append(play)
    wait_for(lambda: len(replayed) >= 150 or not play.alive(), 60.0, node, "the replay")
    wait_for(lambda: len(replayed) >= 150, 5.0, node, "the replay's last messages")
    assert replayed == [f"msg {k}" for k in range(150)], (len(replayed), play.output())

    # The genuine play options on the split bag: -p starts paused (nothing comes until the player is resumed
    # through its ~/pause service), --clock publishes /clock at the given rate from the recorded time.
    from rosgraph_msgs.msg import Clock

    replayed.clear()
    clock: list[int] = []
    node.create_subscription(Clock, "/clock", lambda m: clock.append(m.clock.sec * 10**9 + m.clock.nanosec),
                             qos.SENSOR)
    paused = NodeProcess([ros2, "bag", "play", str(bag), "--topics", "/chatter", "-p", "--clock", "50"], env,
                         tmp_path / "play_paused.log")
    procs.append(paused)
    wait_for(lambda: len(clock) >= 20, 30.0, node, "/clock from the paused player")
    assert not replayed and len(set(clock)) == 1, (len(replayed), sorted(set(clock))[:3])  # paused: time holds
    start = meta["starting_time"]["nanoseconds_since_epoch"]
    assert start <= clock[0] <= start + meta["duration"]["nanoseconds"]  # the recorded time, held
    resume = subprocess.run([ros2, "service", "call", "/player/pause", "std_srvs/srv/SetBool", "{data: false}"],
                            env=env, capture_output=True, text=True, timeout=60)
    assert resume.returncode == 0 and "success=True" in resume.stdout, (resume.stdout, resume.stderr)
    wait_for(lambda: len(replayed) >= 150, 60.0, node, "the replay once resumed")
    assert replayed == [f"msg {k}" for k in range(150)] and len(set(clock)) > 1


def test_a_killed_recorder_started_again_continues_the_bag_as_one_run(
    launch, run_script, procs, env, tmp_path: Path
) -> None:
    """The supervisor's respawn of a SIGKILLed recorder (resume_split): the interrupted split is repaired,
    the new recorder writes the next split, and every reader sees one bag in order without duplicates."""
    from picker_bag.reader import read_info
    from picker_bag.splits import split_files
    from rosgraph import NodeProcess

    bag = tmp_path / "run"
    talker = run_script(PROCS / "bag_talker.py", "--count", "400", "--rate", "40")
    first = launch("picker_bag", "recorder", "-p", f"output:={bag}", "-p", "resume_split:=true")
    _wait_recording(first, ["/chatter", "/cam"])
    split0 = bag / "run.mcap"
    wait_for(lambda: split0.exists() and split0.stat().st_size > 3_000_000, 30.0, what="split 0 has chunks")
    first.proc.send_signal(signal.SIGKILL)
    assert first.wait(10.0) == -signal.SIGKILL
    second = NodeProcess.node("picker_bag", "recorder", "--ros-args", "-p", f"output:={bag}",
                              "-p", "resume_split:=true", env=env, log_dir=tmp_path / "respawned")
    procs.append(second)
    _wait_recording(second, ["/chatter", "/cam"])
    assert "recording split 1" in second.output(), second.output()
    wait_for(lambda: "bag_talker: done" in talker.output() or not talker.alive(), 60.0, what="talker done")
    assert "bag_talker: done" in talker.output(), talker.output()
    talker.wait(10.0)
    assert second.stop() == 0, second.log_path.read_text()

    assert [p.name for p in split_files(bag)] == ["run.mcap", "run_1.mcap"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["relative_file_paths"] == ["run.mcap", "run_1.mcap"]
    got = _recorded(bag)
    ks = [int(d[8:].split(b"\0")[0].decode().split()[1]) for d in got["/chatter"]]  # "msg k" after the CDR
    assert ks == sorted(set(ks)), "one run: in order, nothing twice"
    assert ks[0] < 100 and ks[-1] == 399, (ks[0], ks[-1])  # both recorders' messages
    assert 0 < 400 - len(ks) < 300  # some lost while no recorder ran, most kept
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert counts["/chatter"] == len(ks)
    info = read_info(bag)
    assert info.topic("/chatter") is not None and info.topic("/chatter").count == len(ks)
