"""A whole harvest driven the way a ROS user would, only through fallback `ros2` commands run as
subprocesses: the graph comes up with scripts/start_node.sh (as start_all.sh does), `ros2 bag record`
records it, `ros2 action list/info` show the pick action, `ros2 param set` changes a dynamic parameter and
is refused a read-only one, `ros2 service call` starts the planner and `ros2 topic echo` of the typed
planner/status follows it to the end. Then every channel of the bag is decoded with mcap_ros2, the
recorded /robot_description parses as URDF with every link /tf names, and every node published
/diagnostics. Scenario: lab_box with one fruit (Shi's pick-box rig, vertex 0)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
import xml.etree.ElementTree as ET
from collections import defaultdict
from pathlib import Path

import pytest
from rosgraph import ROOT

pytest.importorskip("picker_compat", reason="the fallback ros2 CLI is built only where no genuine ros2 exists")

pytestmark = pytest.mark.slow
ROS2 = ROOT / "scripts" / "bin" / "ros2"
OVERRIDES = "{params: {vertex: 0}}"
NODES = ("sim_bridge", "stereo_ripeness", "gripper", "arm_servo", "chassis_planner", "robot_description", "markers")
# mcap_ros2 (0.6.0, the newest on PyPI) checks a schema's own name with rosidl's message-name rule, which
# knows the _Goal/_Result/_Feedback suffixes but not _FeedbackMessage, the real type of every
# <action>/_action/feedback topic (the name rosbag2 writes and reads back as the topic type): it rejects
# such a channel by name whatever its text says (the same holds for a genuine rosbag2 bag: ros2/rosbag2#1286).
# Those channels are decoded with mcap_ros2's own decoder generated from the channel's schema text under a
# name its rule accepts (only the label differs), and cross-checked with rosbags, which reads the type as is.
MCAP_ROS2_UNNAMEABLE = re.compile(r"_FeedbackMessage$")


def mcap_ros2_label(schema_name: str) -> str:
    pkg, *_, name = schema_name.split("/")
    return f"{pkg}/{name.replace('_', '')}"


def ros2(env: dict[str, str], *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROS2), *args], env=env, capture_output=True, text=True, timeout=timeout)


def until(what: str, timeout: float, probe):  # noqa: ANN001, ANN201
    """Call probe() until it returns something truthy (each call is a CLI run, itself bounded)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got = probe()
        if got:
            return got
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


@pytest.fixture
def graph(env: dict[str, str]):  # noqa: ANN201
    run = f"cli_harvest_{os.getpid()}"
    env = {**env, "PICKER_RUN": run}
    start = [str(ROOT / "scripts" / "start_node.sh"), "--run", run]
    mapping = subprocess.run([str(ROOT / ".venv" / "bin" / "python"), "-m", "picker_eval.scenario_map",
                              "--scenario", "lab_box", "--overrides", OVERRIDES], env=env, capture_output=True,
                             text=True, timeout=60, check=True).stdout.split()
    sim = ["-p", "scenario:=lab_box", "-p", "seed:=0", "-p", "global_cameras_on_demand:=true",
           "-p", f"scenario_overrides:='{OVERRIDES}'"]
    launched = {"sim_bridge": sim, "stereo_ripeness": ["-p", "use_sim_time:=true"],
                "gripper": ["-p", "use_sim_time:=true"],
                "arm_servo": ["-p", "use_sim_time:=true", "-p", "controller:=shi_p"],
                "chassis_planner": ["-p", "use_sim_time:=true", "-p", "global_source:=stereo", *mapping],
                "robot_description": [], "markers": ["-p", "use_sim_time:=true"]}
    try:
        for name, args in launched.items():
            subprocess.run([*start, name, *args], env=env, check=True, capture_output=True, timeout=120)
        yield env, ROOT / "log" / run
    finally:
        subprocess.run([str(ROOT / "scripts" / "stop_all.sh"), "--run", run], env=env, capture_output=True,
                       timeout=120)


def _status_field(env: dict[str, str], field: str) -> str:
    out = ros2(env, "topic", "echo", "/planner/status", "--once", "--field", field, "--timeout", "10")
    return out.stdout.split("\n---")[0].strip() if out.stdout.endswith("---\n") else ""


@pytest.mark.timeout(900)
def test_whole_harvest_through_the_fallback_cli(graph, tmp_path: Path) -> None:  # noqa: ANN001
    env, logdir = graph
    # 1. The graph is up: the planner's service and the arm's action are there.
    until("planner/start", 180, lambda: "/planner/start" in ros2(env, "service", "list").stdout.split())
    actions = until("arm/pick", 60, lambda: "/arm/pick [picker_interfaces/action/Pick]" in ros2(
        env, "action", "list", "-t").stdout.splitlines())
    assert actions

    def action_info() -> str | None:
        out = ros2(env, "action", "info", "/arm/pick").stdout
        return out if "Action clients: 1\n" in out else None

    info = until("the planner's action client", 60, action_info)
    assert info == "Action: /arm/pick\nAction clients: 1\n    /chassis_planner\nAction servers: 1\n    /arm_servo\n"

    # 2. Parameters: a dynamic one changes, a read-only one is refused with rclpy's reason.
    ok = ros2(env, "param", "set", "/stereo_ripeness", "max_rate_hz", "5.0")
    assert ok.stdout == "Set parameter successful\n", ok.stdout + ok.stderr
    assert ros2(env, "param", "get", "/stereo_ripeness", "max_rate_hz").stdout == "Double value is: 5.0\n"
    refused = ros2(env, "param", "set", "/chassis_planner", "map_frame", "odom")
    assert refused.stderr == "Setting parameter failed: Trying to set a read-only parameter: map_frame.\n"
    assert ros2(env, "param", "get", "/chassis_planner", "map_frame").stdout == "String value is: map\n"
    described = ros2(env, "param", "describe", "/chassis_planner", "status_rate_hz").stdout
    assert "  Type: double\n" in described and "Read only" not in described

    # 3. Record everything (hidden action topics too), as a user would.
    bag = tmp_path / "harvest_bag"
    rec = subprocess.Popen([str(ROS2), "bag", "record", "-a", "--include-hidden-topics", "--use-sim-time",
                            "-o", str(bag)], env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        until("the recorder", 60, lambda: "/rosbag2_recorder" in ros2(env, "node", "list").stdout.split())
        until("the recorder's subscriptions", 60, lambda: (bag / "metadata.yaml").exists() or _recording(env))

        # 4. Start, then follow the typed status to the end.
        def start() -> bool:
            out = ros2(env, "service", "call", "/planner/start", "std_srvs/srv/Trigger").stdout
            assert "response:\nstd_srvs.srv.Trigger_Response(success=" in out, out
            if "success=True" in out:
                return True
            assert "not available" in out, out  # the planner's own action client may match a moment late
            return False

        until("planner/start accepted", 60, start)
        echo = ros2(env, "topic", "echo", "/planner/status", "--once")
        assert echo.stdout.startswith("header:\n  stamp:\n") and "\nphase: " in echo.stdout
        assert "\nfailed_reasons: " in echo.stdout and "\ndriving_share: " in echo.stdout

        def finished() -> str | None:
            p = _status_field(env, "phase")
            return p if p in ("done", "stopped") else None

        phase = until("harvest done", 600, finished)
        assert phase == "done", _tails(logdir)
        attempts = int(_status_field(env, "attempts"))
        assert attempts >= 1, _tails(logdir)
    finally:
        rec.send_signal(signal.SIGINT)
        rec_out, _ = rec.communicate(timeout=60)
    assert rec.returncode == 0, rec_out[-3000:]

    # 5. The bag: every channel decodes with mcap_ros2 (action feedback: see MCAP_ROS2_UNNAMEABLE).
    counts, feedback_channels, frames, urdf, diag_nodes = _decode_bag(bag)
    assert counts["/planner/status"] > 0 and counts["/planner/tracks"] > 0 and counts["/viz/tracks"] > 0
    assert counts["/viz/pick_box"] == 1 and counts["/viz/truth"] > 0 and counts["/viz/stops"] > 0
    assert feedback_channels == {"/arm/pick/_action/feedback"}
    # 6. /robot_description is a URDF with every link /tf names (odom is the world frame, not a link).
    links = {e.get("name") for e in ET.fromstring(urdf).iter("link")}
    assert frames - {"odom", "map"} <= links and len(frames) >= 8, (frames, links)
    # 7. Every node of the graph published /diagnostics (the recorder too: its disk use).
    assert {*NODES, "rosbag2_recorder"} <= diag_nodes, diag_nodes


def _recording(env: dict[str, str]) -> bool:
    subs = ros2(env, "node", "info", "/rosbag2_recorder").stdout
    return "/planner/status: picker_interfaces/msg/PlannerStatus" in subs


def _tails(logdir: Path, lines: int = 12) -> str:
    return "\n".join(f"--- {f.name}\n" + "\n".join(f.read_text(errors="replace").splitlines()[-lines:])
                     for f in sorted(logdir.glob("*.log")))


def _decode_bag(bag: Path) -> tuple[dict[str, int], set[str], set[str], str, set[str]]:
    from mcap.reader import make_reader
    from mcap_ros2._dynamic import generate_dynamic
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    counts: dict[str, int] = defaultdict(int)
    frames: set[str] = set()
    diag_nodes: set[str] = set()
    feedback: set[str] = set()
    urdf = ""
    (mcap_file,) = bag.glob("*.mcap")
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        for ch in summary.channels.values():
            if MCAP_ROS2_UNNAMEABLE.search(summary.schemas[ch.schema_id].name):
                feedback.add(ch.topic)
        wanted = [ch.topic for ch in summary.channels.values() if ch.topic not in feedback]
        for _schema, channel, _message, msg in reader.iter_decoded_messages(topics=wanted):
            counts[channel.topic] += 1
            if channel.topic == "/tf":
                for t in msg.transforms:
                    frames.update((t.header.frame_id, t.child_frame_id))
            elif channel.topic == "/robot_description":
                urdf = msg.data
            elif channel.topic == "/diagnostics":
                diag_nodes.update(s.hardware_id for s in msg.status)
        phases: dict[str, list[str]] = defaultdict(list)
        for schema, channel, message in reader.iter_messages(topics=sorted(feedback)):
            label = mcap_ros2_label(schema.name)
            msg = generate_dynamic(label, schema.data.decode())[label](message.data)
            assert msg.feedback.phase, channel.topic
            phases[channel.topic].append(msg.feedback.phase)
            counts[channel.topic] += 1
    # Every channel with messages decoded them all (an on-demand camera never asked for has none).
    stats = summary.statistics
    assert stats is not None
    with_messages = {ch.topic for cid, ch in summary.channels.items() if stats.channel_message_counts.get(cid, 0)}
    assert with_messages and set(counts) == with_messages, with_messages ^ set(counts)
    for cid, ch in summary.channels.items():
        assert counts.get(ch.topic, 0) == stats.channel_message_counts.get(cid, 0), ch.topic
    with AnyReader([bag]) as r:
        conns = [c for c in r.connections if c.topic in feedback]
        cross: dict[str, list[str]] = defaultdict(list)
        for conn, _t, raw in r.messages(connections=conns):
            cross[conn.topic].append(r.deserialize(raw, conn.msgtype).feedback.phase)
    assert {t: sorted(v) for t, v in cross.items()} == {t: sorted(v) for t, v in phases.items()}
    return counts, feedback, frames, urdf, diag_nodes
