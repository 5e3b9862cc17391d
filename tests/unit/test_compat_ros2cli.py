"""The fallback ros2 CLI's pure parts (picker_compat.ros2cli): message <-> YAML in the genuine
`ros2 topic echo` format, `ros2 topic pub` field setting, `ros2 interface show` text and one-line errors.
Skipped where picker_compat is not built (a stock install with the genuine ros2 CLI)."""

from __future__ import annotations

import argparse

import pytest

pytest.importorskip("picker_compat", reason="the fallback ros2 CLI is built only where no genuine ros2 exists")
from picker_compat.ros2cli import cli, interface  # noqa: E402
from picker_compat.ros2cli.msgconv import SetFieldError, get_field, set_fields, to_yaml  # noqa: E402


def test_echo_yaml_matches_genuine_format() -> None:
    from sensor_msgs.msg import Image
    from std_msgs.msg import Header

    h = Header(frame_id="map")
    h.stamp.sec, h.stamp.nanosec = 12, 5
    assert to_yaml(h) == "stamp:\n  sec: 12\n  nanosec: 5\nframe_id: map\n"
    img = Image(height=1, width=200, encoding="rgb8", step=600)
    img.data = bytes(range(200)) + bytes(400)
    text = to_yaml(img)
    assert "encoding: rgb8\n" in text and "- 127\n- '...'\n" in text and text.count("\n- ") == 129
    assert "data: '<sequence type: uint8, length: 600>'" in to_yaml(img, no_arr=True)
    assert "header:\n  stamp:\n    sec: 0\n" in text
    assert to_yaml(Header(frame_id=""), flow_style=True).startswith("{")
    assert get_field(h, "stamp.sec") == 12
    with pytest.raises(ValueError, match="Invalid field 'stamp.nope'"):
        get_field(h, "stamp.nope")


def test_set_fields_nested_and_errors() -> None:
    from geometry_msgs.msg import Twist
    from picker_interfaces.msg import FruitArray

    t = Twist()
    set_fields(t, {"linear": {"x": 0.5}, "angular": {"z": -1}})
    assert t.linear.x == 0.5 and t.angular.z == -1.0 and isinstance(t.angular.z, float)
    fa = FruitArray()
    set_fields(
        fa, {"header": {"frame_id": "base_link"}, "fruits": [{"id": "a", "stage": 2, "position": {"x": 1}}]}
    )
    assert fa.fruits[0].id == "a" and fa.fruits[0].stage == 2 and fa.fruits[0].position.x == 1.0
    with pytest.raises(SetFieldError, match="'linear.w'"):
        set_fields(t, {"linear": {"w": 1}})
    with pytest.raises(SetFieldError, match="'fruits\\[0\\].stage'"):
        set_fields(fa, {"fruits": [{"stage": "ripe"}]})


def test_interface_show_expands_nested_types(capsys: pytest.CaptureFixture[str]) -> None:
    ns = argparse.Namespace(type="geometry_msgs/msg/Twist", all_comments=False, no_comments=False)
    assert interface.interface_show(ns) == 0
    out = capsys.readouterr().out
    assert out.splitlines() == [
        "# This expresses velocity in free space broken into its linear and angular parts.",
        "",
        "Vector3  linear",
        "\tfloat64 x",
        "\tfloat64 y",
        "\tfloat64 z",
        "Vector3  angular",
        "\tfloat64 x",
        "\tfloat64 y",
        "\tfloat64 z",
    ]
    ns = argparse.Namespace(type="picker_interfaces/action/Pick", all_comments=False, no_comments=True)
    interface.interface_show(ns)
    out = capsys.readouterr().out
    assert "---" in out and "\tstring id" in out and "#" not in out


def test_cli_errors_are_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["interface", "show", "no_pkg/msg/X"]) == 1
    assert capsys.readouterr().err.strip() == "Unknown package 'no_pkg'"
    assert cli.main(["bag", "info", "/nonexistent/bag"]) == 1
    assert "no such bag" in capsys.readouterr().err
    assert cli.main(["run", "no_such_package", "x"]) == 1
    assert capsys.readouterr().err.strip() == "Package not found"


def _params(argv: list[str]) -> dict[str, str]:
    """-p NAME:=VALUE pairs of a node argv."""
    return dict(argv[i + 1].split(":=", 1) for i, a in enumerate(argv) if a == "-p")


def test_bag_record_takes_the_genuine_options() -> None:
    import re

    from picker_compat.ros2cli.bag_args import record_argv
    from picker_compat.ros2cli.graph import CliError

    p = _params(record_argv(["-a", "-o", "bags/x", "--exclude-topics", "/camera/image_raw", "-p", "250"]))
    assert p["all_topics"] == "true" and p["output"] == "'bags/x'" and p["discovery_period_s"] == "0.25"
    exclude = p["exclude"].strip("'")
    # -a leaves hidden topics (action feedback, ...) out, as the genuine recorder does.
    assert re.search(exclude, "/arm/pick/_action/feedback") and re.search(exclude, "/camera/image_raw")
    assert not re.search(exclude, "/planner/status")
    hidden = _params(record_argv(["-a", "--include-hidden-topics"]))
    assert "exclude" not in hidden
    topics = _params(record_argv(["--topics", "/a", "/b", "--use-sim-time"]))
    assert topics["topics"] == "'/a,/b'" and topics["all_topics"] == "false" and topics["use_sim_time"] == "true"
    assert "__node:=rosbag2_recorder" in record_argv(["/a"])  # positional topics (deprecated) still work
    rx = _params(record_argv(["-e", "planner", "--include-hidden-topics"]))
    assert rx["all_topics"] == "true" and not re.search(rx["exclude"].strip("'"), "/planner/status")
    assert re.search(rx["exclude"].strip("'"), "/odom")
    with pytest.raises(CliError, match="at least one option"):
        record_argv([])
    split = _params(record_argv(["-a", "-b", "1000000", "-d", "30"]))
    assert split["split_max_bytes"] == "1000000" and split["split_max_duration_s"] == "30.0"
    assert "split_max_bytes" not in _params(record_argv(["-a"]))  # 0 by default: no splitting
    with pytest.raises(CliError, match="--max-bag-size must be >= 0"):
        record_argv(["-a", "-b", "-5"])
    with pytest.raises(CliError, match="--exclude-regex argument requires"):
        record_argv(["--topics", "/a", "--exclude-regex", "x"])


def test_bag_play_takes_the_genuine_options_and_defaults() -> None:
    from picker_compat.ros2cli.bag_args import play_argv

    default = _params(play_argv(["bags/x"]))
    assert default["clock"] == "false" and default["step"] == "false" and default["rate"] == "1.0"
    clocked = _params(play_argv(["bags/x", "--clock", "-p", "-r", "2", "--start-offset", "1.5", "-l"]))
    assert clocked["clock"] == "true" and clocked["clock_rate_hz"] == "40.0"  # bare --clock: 40 Hz
    assert clocked["step"] == "true" and clocked["rate"] == "2.0" and clocked["start_s"] == "1.5"
    assert clocked["loop"] == "true"
    assert _params(play_argv(["bags/x", "--clock", "100"]))["clock_rate_hz"] == "100.0"
    remapped = play_argv(["bags/x", "--remap", "/odom:=/odom_replayed"])
    assert remapped[-2:] == ["-r", "/odom:=/odom_replayed"]
    with pytest.raises(SystemExit):
        play_argv(["bags/x", "--clock", "0"])  # the genuine verb: value must be positive
