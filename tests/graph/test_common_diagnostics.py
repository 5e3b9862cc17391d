"""picker_common.diagnostics on real rclpy nodes: a namespaced node's statuses reach the absolute
/diagnostics, a loop reports its achieved rate against its target, and a failing task is an ERROR."""

from __future__ import annotations

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from picker_common import qos
from picker_common.diagnostics import WARN, Diagnostics
from rosgraph import wait_for


def test_namespaced_node_reaches_absolute_diagnostics(node) -> None:  # noqa: ANN001
    robot = rclpy.create_node("probe", namespace="/robot1")
    try:
        got: dict[str, DiagnosticStatus] = {}
        node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: got.update({s.name: s for s in m.status}), qos.STATE)
        diag = Diagnostics(robot, period_s=0.2)
        ticks = diag.loop("control", lambda: None, 10.0)
        robot.create_timer(0.1, ticks)
        diag.add("disk", lambda: (WARN, "low", {"free_bytes": 10, "ratio": 0.123456}))
        diag.add("broken", lambda: 1 / 0)  # type: ignore[arg-type, return-value]

        def spin_both() -> bool:
            rclpy.spin_once(robot, timeout_sec=0.02)
            return "probe: control" in got and float(_values(got["probe: control"])["steps"]) >= 8

        wait_for(spin_both, 20.0, node, "diagnostics of /robot1/probe")
        control = _values(got["probe: control"])
        assert 5.0 < float(control["rate_hz"]) < 15.0 and control["target_hz"] == "10"
        assert got["probe: control"].hardware_id == "probe" and got["probe: control"].level == DiagnosticStatus.OK
        assert got["probe: disk"].level == DiagnosticStatus.WARN and _values(got["probe: disk"]) == {
            "free_bytes": "10", "ratio": "0.1235"}
        assert got["probe: broken"].level == DiagnosticStatus.ERROR
        assert "ZeroDivisionError" in got["probe: broken"].message
    finally:
        robot.destroy_node()


def _values(st: DiagnosticStatus) -> dict[str, str]:
    return {kv.key: kv.value for kv in st.values}
