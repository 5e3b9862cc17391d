"""The fallback `ros2` CLI against reference outputs: the same commands on a known graph (procs/cli_probe.py)
print what tests/fixtures/ros2cli/ holds. The references were derived from the genuine verbs' source (see the
fixtures' README: no genuine CLI can be installed here); `<GOAL_ID>`, `<INT>`, `<FLOAT3>` and `<FLOAT5>` stand
for values that change from run to run. Skipped where picker_compat is not built."""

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
FIXTURES = ROOT / "tests" / "fixtures" / "ros2cli"
ROS2 = ROOT / "scripts" / "bin" / "ros2"
_PLACEHOLDERS = {"<GOAL_ID>": "[0-9a-f]{32}", "<INT>": "[0-9]+", "<FLOAT3>": "-?[0-9]+\\.[0-9]{3}",
                 "<FLOAT5>": "-?[0-9]+\\.[0-9]{5}"}


def ros2(env: dict[str, str], *args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROS2), *args], env=env, capture_output=True, text=True, timeout=timeout)


def reference(name: str) -> str:
    return (FIXTURES / name).read_text()


def matches(template: str, text: str) -> bool:
    pattern = re.escape(template)
    for key, rx in _PLACEHOLDERS.items():
        pattern = pattern.replace(re.escape(key), rx)
    return re.fullmatch(pattern, text) is not None


def streamed(env: dict[str, str], args: list[str], lines_wanted: int, timeout: float = 40.0) -> list[str]:
    """The first `lines_wanted` lines of a verb that runs until Ctrl-C, then SIGINT (bounded)."""
    proc = subprocess.Popen([str(ROS2), *args], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    lines: list[str] = []
    deadline = time.monotonic() + timeout
    try:
        assert proc.stdout is not None
        while len(lines) < lines_wanted and time.monotonic() < deadline:
            ready, _, _ = select.select([proc.stdout], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                break
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.communicate(timeout=10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
    return lines


@pytest.fixture(scope="module")
def probe(env: dict[str, str], tmp_path_factory: pytest.TempPathFactory, rclpy_context):  # noqa: ANN001, ANN201
    """cli_probe running, its parameter services reachable (so the CLI's discovery is all that varies)."""
    import rclpy
    from rosgraph import NodeProcess

    proc = NodeProcess.script(PROCS / "cli_probe.py", env=env, log_dir=tmp_path_factory.mktemp("probe"))
    node = rclpy.create_node("cli_reference_watch")
    try:
        wait_for(lambda: node.count_publishers("/probe/stamped") > 0, 30.0, node, "cli_probe up")
        yield proc
    finally:
        node.destroy_node()
        proc.stop()


def test_service_verbs(env: dict[str, str], probe) -> None:  # noqa: ANN001
    assert ros2(env, "service", "type", "/probe/trigger").stdout == reference("service_type.txt")
    assert ros2(env, "service", "find", "std_srvs/srv/Trigger").stdout == reference("service_find.txt")
    listed = ros2(env, "service", "list", "-t").stdout.splitlines()
    assert "/probe/trigger [std_srvs/srv/Trigger]" in listed
    assert "/cli_probe/set_parameters [rcl_interfaces/srv/SetParameters]" in listed
    assert not any("/_" in line for line in listed)  # hidden: the action's services, the CLI's own node
    call = ros2(env, "service", "call", "/probe/trigger", "std_srvs/srv/Trigger")
    assert call.returncode == 0, call.stderr
    want = reference("service_call.txt")
    # The first line is printed only when the service was not discovered yet at the first look.
    assert call.stdout in (want, want.split("\n", 1)[1]), call.stdout


def test_action_verbs(env: dict[str, str], probe) -> None:  # noqa: ANN001
    assert ros2(env, "action", "list", "-t").stdout == reference("action_list_t.txt")
    assert ros2(env, "action", "info", "/probe/pick").stdout == reference("action_info.txt")
    sent = ros2(env, "action", "send_goal", "/probe/pick", "picker_interfaces/action/Pick",
                "{target: {id: f7, stage: 2}}", "--feedback")
    assert sent.returncode == 0, sent.stderr
    assert matches(reference("action_send_goal_feedback.txt"), sent.stdout), sent.stdout


def test_param_verbs(env: dict[str, str], probe, tmp_path: Path) -> None:  # noqa: ANN001
    described = ros2(env, "param", "describe", "/cli_probe", "gain", "frame", "heights")
    assert described.stdout == reference("param_describe.txt"), described.stdout
    assert ros2(env, "param", "dump", "/cli_probe").stdout == reference("param_dump.txt")
    ok = ros2(env, "param", "set", "/cli_probe", "gain", "3.0")
    assert ok.stdout == reference("param_set_dynamic.stdout.txt") and ok.returncode == 0
    refused = ros2(env, "param", "set", "/cli_probe", "retries", "4")
    assert refused.stderr == reference("param_set_read_only.stderr.txt") and refused.stdout == ""
    assert ros2(env, "param", "get", "/cli_probe", "retries").stdout == "Integer value is: 2\n"
    loaded = ros2(env, "param", "load", "/cli_probe", str(FIXTURES / "param_load_input.yaml"))
    assert loaded.stdout == reference("param_load.stdout.txt")
    assert loaded.stderr == reference("param_load.stderr.txt")
    # The dynamic parameter took effect in the node, not only in its parameter table.
    assert "probed with gain 2.5" in ros2(env, "service", "call", "/probe/trigger", "std_srvs/srv/Trigger").stdout
    missing = ros2(env, "param", "describe", "/no_such_node", "x", "--spin-time", "2")
    assert missing.returncode == 1 and missing.stderr.strip() == "Node not found"


def _without_discovery_warning(lines: list[str]) -> list[str]:
    """Both verbs print this first while the topic is not discovered yet (ros2topic.api.get_msg_class)."""
    warning = "WARNING: topic [/probe/stamped] does not appear to be published yet\n"
    return lines[1:] if lines and lines[0] == warning else lines


def test_topic_bw_and_delay(env: dict[str, str], probe) -> None:  # noqa: ANN001
    bw = _without_discovery_warning(streamed(env, ["topic", "bw", "/probe/stamped"], 6))
    assert len(bw) >= 5, bw
    assert matches(reference("topic_bw.txt"), "".join(bw[:3])), bw
    delay = _without_discovery_warning(streamed(env, ["topic", "delay", "/probe/point"], 3))
    assert matches(reference("topic_delay.txt"), "".join(delay[:2])), delay
    mean = float(delay[0].split(":")[1])
    assert 0.0 <= mean < 1.0  # the probe stamps at publication on the same machine
