"""Node `robot_description`: the robot's URDF on `robot_description` (std_msgs/String, latched), generated
from config/robot.yaml by the same generator the simulator loads (picker_world.urdf), so RViz, Foxglove
and a bag show the robot the /tf frames move. There is no robot_state_publisher on PyPI: the simulator
publishes the link transforms itself.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from picker_common import qos
from picker_common.diagnostics import Diagnostics
from picker_common.node_main import run_node
from picker_common.params import ParameterError, declare_params, param
from picker_core.robot_config import RobotConfigError
from picker_world.robot_config import load_robot_config
from picker_world.urdf import robot_urdf
from rclpy.node import Node
from std_msgs.msg import String


@dataclass(frozen=True)
class RobotDescriptionParams:
    robot_config_dir: str = field(default="", metadata=param(
        "directory of robot.yaml (empty: the installed config, picker_core.resources)"))


class RobotDescriptionNode(Node):
    def __init__(self) -> None:
        super().__init__("robot_description")
        p = declare_params(self, RobotDescriptionParams)
        try:
            self.urdf = robot_urdf(load_robot_config(p.robot_config_dir or None))
        except RobotConfigError as exc:
            raise ParameterError(f"parameter 'robot_config_dir': cannot read robot.yaml: {exc}") from exc
        self.create_publisher(String, "robot_description", qos.LATCHED).publish(String(data=self.urdf))
        Diagnostics(self, period_s=5.0).add("urdf", lambda: (0, "published", {"bytes": len(self.urdf)}))
        self.get_logger().info(f"robot_description published ({len(self.urdf)} bytes)")


def main(args: list[str] | None = None) -> None:
    raise SystemExit(run_node(RobotDescriptionNode, args))


if __name__ == "__main__":
    main()
