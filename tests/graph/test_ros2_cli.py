"""The fallback `ros2` CLI (scripts/bin/ros2, picker_compat.ros2cli) against live nodes: topic
list/echo/hz/info/pub, node list, param get/set, run — in the genuine CLI's output format. Skipped where
picker_compat is not built (a stock install with the genuine ros2 CLI)."""

from __future__ import annotations

import re
import select
import signal
import subprocess
import time
from pathlib import Path

import pytest
from rosgraph import ROOT, wait_for

pytest.importorskip("picker_compat", reason="the fallback ros2 CLI is built only where no genuine ros2 exists")

PROCS = Path(__file__).parent / "procs"
ROS2 = ROOT / "scripts" / "bin" / "ros2"


def ros2(env: dict[str, str], *args: str, timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROS2), *args], env=env, capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def talker(node, run_script):  # noqa: ANN001, ANN201
    """fruit_talker running and seen by the test node (so discovery is done before the CLI runs)."""
    from picker_common import qos
    from picker_interfaces.msg import FruitArray

    got: list[FruitArray] = []
    node.create_subscription(FruitArray, "global/stereo/fruits", got.append, qos.STATE)
    proc = run_script(PROCS / "fruit_talker.py")
    wait_for(lambda: len(got) >= 2, 30.0, node, "FruitArray from fruit_talker")
    return proc


def test_topic_list_echo_info(env: dict[str, str], talker) -> None:  # noqa: ANN001
    out = ros2(env, "topic", "list", "-t", "--spin-time", "6").stdout.splitlines()
    assert "/global/stereo/fruits [picker_interfaces/msg/FruitArray]" in out
    assert "/rosout [rcl_interfaces/msg/Log]" in out
    assert not any(line.startswith("/_") for line in out)

    echo = ros2(env, "topic", "echo", "/global/stereo/fruits", "--once")
    assert echo.returncode == 0, echo.stderr
    text = echo.stdout
    assert text.endswith("---\n") and text.count("---\n") == 1
    assert text.startswith("header:\n  stamp:\n    sec: ")
    assert (
        "  frame_id: base_link\nfruits:\n- id: f0\n  position:\n    x: 0.8\n    y: -0.4\n    z: 0.9\n" in text
    )
    assert "  stage: 2\n" in text and "  source: stereo\n" in text

    field = ros2(env, "topic", "echo", "global/stereo/fruits", "--once", "--field", "header.frame_id")
    assert field.stdout == "base_link\n---\n"

    info = ros2(env, "topic", "info", "/global/stereo/fruits", "-v").stdout
    assert info.startswith("Type: picker_interfaces/msg/FruitArray\n\nPublisher count: 1\n\n")
    assert "Node name: fruit_talker\n" in info and "Endpoint type: PUBLISHER\n" in info
    assert "Topic type hash: RIHS01_" in info and "  Reliability: RELIABLE\n" in info

    nodes = ros2(env, "node", "list", "--spin-time", "6").stdout.splitlines()
    assert "/fruit_talker" in nodes and not any(n.startswith("/_ros2cli") for n in nodes)


def test_topic_hz(env: dict[str, str], talker) -> None:  # noqa: ANN001
    proc = subprocess.Popen([str(ROS2), "topic", "hz", "/global/stereo/fruits"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    # Read until two rate reports came (the first window may be partial), at most 40 s: the verb's start-up
    # and discovery took more than 7 s once on a loaded machine.
    lines: list[str] = []
    deadline = time.monotonic() + 40.0
    try:
        assert proc.stdout is not None
        while time.monotonic() < deadline and sum(ln.startswith("average rate:") for ln in lines) < 2:
            ready, _, _ = select.select([proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                break
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line.rstrip("\n"))
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
    out = "\n".join(lines)
    rates = [float(r) for r in re.findall(r"^average rate: ([0-9.]+)$", out, flags=re.M)]
    assert rates, out
    # fruit_talker's timer asks for 10 Hz; on a loaded 2-core machine it delivers 8-9 Hz (measured), so this
    # checks the verb's arithmetic to within what the publisher itself achieves, not the publisher.
    assert rates[-1] == pytest.approx(10.0, rel=0.25)
    assert re.search(r"^\tmin: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+$", out, flags=re.M)
    assert proc.returncode is not None


def test_param_get_set_and_pub(env: dict[str, str], node, talker) -> None:  # noqa: ANN001
    from std_msgs.msg import String

    assert ros2(env, "param", "get", "/fruit_talker", "use_sim_time").stdout == "Boolean value is: False\n"
    assert (
        ros2(env, "param", "set", "/fruit_talker", "use_sim_time", "true").stdout
        == "Set parameter successful\n"
    )
    assert ros2(env, "param", "get", "/fruit_talker", "use_sim_time").stdout == "Boolean value is: True\n"
    assert "  use_sim_time" in ros2(env, "param", "list", "/fruit_talker").stdout.splitlines()

    got: list[str] = []
    node.create_subscription(String, "/cli_chatter", lambda m: got.append(m.data), 10)
    proc = subprocess.Popen([str(ROS2), "topic", "pub", "--once", "/cli_chatter", "std_msgs/msg/String",
                             "{data: hello cli}"], env=env, stdout=subprocess.PIPE, text=True)  # fmt: skip
    wait_for(lambda: bool(got), 30.0, node, "message from ros2 topic pub")
    out, _ = proc.communicate(timeout=10.0)
    assert got == ["hello cli"]
    assert "publisher: beginning loop\npublishing #1: std_msgs.msg.String(data='hello cli')\n" in out


def test_run_finds_package_executables(env: dict[str, str]) -> None:
    res = ros2(env, "run", "picker_bag", "recorder", "--help")
    assert res.returncode == 0 and "Record topics into a rosbag2" in res.stdout
    bad = ros2(env, "run", "picker_bag", "nope")
    assert bad.returncode == 1 and bad.stderr.strip() == "No executable found"
