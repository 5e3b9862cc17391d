"""Run-time parameters through the fallback `ros2 param set/get`, as a ROS user types them: a dynamic
parameter changes what the running node does, an invalid value is refused naming the parameter, a
read-only one is refused. Nodes: fixed_depth (a segmentation threshold changes its detections of a
rendered fruit), arm_servo (a gain reaches the law the next pick is built with: /diagnostics reports the
gain set in use; the control rate), gripper (a cross-field threshold rule), chassis_planner (time limits
and fusion thresholds)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest
from rosgraph import ROOT, wait_for
from test_perception_nodes import _pump, _static_tf, rendered  # noqa: F401 - the module fixture

pytest.importorskip("picker_compat", reason="the fallback ros2 CLI is built only where no genuine ros2 exists")

ROS2 = ROOT / "scripts" / "bin" / "ros2"
CONFIG = ROOT / "config"


def ros2(env: dict[str, str], *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ROS2), *args], env=env, capture_output=True, text=True, timeout=60)


def param_set(env: dict[str, str], node: str, name: str, value: str) -> tuple[bool, str]:
    """(accepted, what the CLI printed) of `ros2 param set`; the node must be up (checked by the caller)."""
    r = ros2(env, "param", "set", node, name, value)
    out = (r.stdout + r.stderr).strip()
    assert "Set parameter successful" in out or "Setting parameter failed" in out, out
    return "Set parameter successful" in out, out


def param_get(env: dict[str, str], node: str, name: str) -> str:
    r = ros2(env, "param", "get", node, name)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


def wait_node(env: dict[str, str], name: str, timeout: float = 40.0) -> None:
    wait_for(lambda: name in ros2(env, "node", "list").stdout.split(), timeout, what=f"node {name}")


@pytest.mark.timeout(240)
def test_fixed_depth_threshold_changes_detections(node, launch, env, rendered: dict) -> None:  # noqa: F811
    from builtin_interfaces.msg import Time
    from picker_common import qos
    from picker_common.images import camera_info_from, numpy_to_image
    from picker_interfaces.msg import FruitArray
    from sensor_msgs.msg import CameraInfo, Image

    got: list[FruitArray] = []
    node.create_subscription(FruitArray, "global/fixed/fruits", got.append, qos.STATE)
    _tf = _static_tf(node, rendered)
    launch("picker_perception", "fixed_depth", "--params-file", str(CONFIG / "fixed_depth.yaml"))
    info_pub = node.create_publisher(CameraInfo, "fixed_camera/camera_info", qos.CAMERA_INFO)
    img_pub = node.create_publisher(Image, "fixed_camera/image_raw", qos.SENSOR)
    frame = rendered["fixed"]
    sec = [10]

    def publish() -> None:
        sec[0] += 1
        stamp = Time(sec=sec[0], nanosec=0)
        info_pub.publish(camera_info_from(frame.model, "fixed_camera_optical_frame", stamp))
        img_pub.publish(numpy_to_image(frame.rgb, "rgb8", stamp, "fixed_camera_optical_frame"))

    def after(t: int, n: int | None = None):  # noqa: ANN202 - predicate: an array stamped after t
        return lambda: any(m.header.stamp.sec > t and (n is None or len(m.fruits) == n) for m in got)

    _pump(node, publish, after(0, 1), 40.0, "the rendered fruit detected")
    wait_node(env, "/fixed_depth")

    # The smallest blob a fruit may be: above the fruit's area, nothing is detected any more.
    ok, out = param_set(env, "/fixed_depth", "min_area_px", "100000")
    assert ok, out
    assert param_get(env, "/fixed_depth", "min_area_px").endswith("100000")
    t_set = sec[0]
    _pump(node, publish, after(t_set), 20.0, "an array after the change")
    assert all(len(m.fruits) == 0 for m in got if m.header.stamp.sec > t_set + 1), \
        [len(m.fruits) for m in got if m.header.stamp.sec > t_set]
    ok, out = param_set(env, "/fixed_depth", "min_area_px", "60")
    assert ok, out
    t_back = sec[0]
    _pump(node, publish, after(t_back + 1, 1), 20.0, "the fruit detected again")

    # Refused: out of the descriptor's range, a colour-band floor list of the wrong length (its own group's
    # rule), and a read-only parameter; none of them changes the value.
    ok, out = param_set(env, "/fixed_depth", "min_area_px", "2")
    assert not ok and "min_area_px" in out, out
    ok, out = param_set(env, "/fixed_depth", "band_sat_min", "[50]")
    assert not ok and "band_sat_min" in out, out
    ok, out = param_set(env, "/fixed_depth", "base_frame", "odom")
    assert not ok and "base_frame" in out and "read-only" in out, out
    assert param_get(env, "/fixed_depth", "min_area_px").endswith("60")
    ok, out = param_set(env, "/fixed_depth", "median_ksize", "5")  # a kernel: read once, not a threshold
    assert not ok and "read-only" in out, out


def _diagnostics(node, name: str):  # noqa: ANN001, ANN202 - the latest values of one /diagnostics status
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile

    latest: dict[str, dict[str, str]] = {}

    def on_diag(msg: DiagnosticArray) -> None:
        for st in msg.status:
            latest[st.name] = {kv.key: kv.value for kv in st.values}

    node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, QoSProfile(depth=50))
    return lambda: latest.get(name, {})


@pytest.mark.timeout(240)
def test_arm_servo_gain_and_rate_gripper_thresholds(node, launch, env) -> None:
    control = _diagnostics(node, "arm_servo: control")
    launch("picker_control", "arm_servo", "-p", "controller:=mehta_tsmc")
    launch("picker_control", "gripper")
    wait_for(lambda: "lam_z=1.0" in control().get("gains", ""), 60.0, node, "arm_servo diagnostics with its gains")
    wait_node(env, "/arm_servo")

    ok, out = param_set(env, "/arm_servo", "gains", "lam_z=2.5,lam_xy=7")
    assert ok, out
    assert "lam_z=2.5,lam_xy=7" in param_get(env, "/arm_servo", "gains")
    # The law the next pick is built with (ArmConfig.law.gain_set(), reported by the control loop).
    wait_for(lambda: "lam_z=2.5" in control().get("gains", "") and "lam_xy=7.0" in control()["gains"], 20.0,
             node, "the new gains in use")
    ok, out = param_set(env, "/arm_servo", "gains", "bogus=1")
    assert not ok and "gains" in out and "bogus" in out, out
    assert "lam_z=2.5" in param_get(env, "/arm_servo", "gains")

    # The control rate: the timer follows between picks (none runs here), seen in the loop's target.
    ok, out = param_set(env, "/arm_servo", "control_rate_hz", "60.0")
    assert ok, out
    wait_for(lambda: control().get("target_hz") == "60", 20.0, node, "control target 60 Hz")
    ok, out = param_set(env, "/arm_servo", "control_rate_hz", "10.0")
    assert not ok and "control_rate_hz" in out, out
    ok, out = param_set(env, "/arm_servo", "controller", "shi_p")  # the law itself is read once
    assert not ok and "read-only" in out, out

    wait_node(env, "/gripper")
    ok, out = param_set(env, "/gripper", "debounce_count", "5")
    assert ok, out
    assert param_get(env, "/gripper", "debounce_count").endswith("5")
    # stall_time_s must stay below close_timeout_s (GripperFsmConfig's cross-field rule): refused, named.
    ok, out = param_set(env, "/gripper", "stall_time_s", "2.0")
    assert not ok and "stall_time_s" in out and "close_timeout_s" in out, out
    ok, out = param_set(env, "/gripper", "state_rate_hz", "5.0")
    assert not ok and "read-only" in out, out


@pytest.mark.timeout(180)
def test_chassis_planner_thresholds(launch, env, tmp_path: Path) -> None:
    launch("picker_planning", "chassis_planner", "-p", "aisle_x_range:=[-1.1, 1.6]")
    wait_node(env, "/chassis_planner", 60.0)
    for name, value in (("survey_timeout_s", "6.0"), ("min_confidence", "0.5"), ("max_attempts", "3")):
        ok, out = param_set(env, "/chassis_planner", name, value)
        assert ok, (name, out)
        assert param_get(env, "/chassis_planner", name).endswith(value), name
    ok, out = param_set(env, "/chassis_planner", "pick_timeout_s", "0.0")
    assert not ok and "pick_timeout_s" in out, out
    for name, value in (("survey_lifts", "[0.5]"), ("global_source", "fixed"), ("map_frame", "odom")):
        ok, out = param_set(env, "/chassis_planner", name, value)
        assert not ok and "read-only" in out, (name, out)
    # The planner kept running through the changes: its typed status still comes.
    r = ros2(env, "topic", "echo", "--once", "/planner/status")
    assert r.returncode == 0 and "phase" in r.stdout, r.stderr
