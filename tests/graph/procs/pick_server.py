"""Test process: a Pick action server that succeeds for any ripe target and echoes its id."""

from picker_common.node_main import run_node
from picker_interfaces.action import Pick
from picker_interfaces.msg import Fruit
from rclpy.action import ActionServer, GoalResponse
from rclpy.node import Node


class PickServer(Node):
    def __init__(self) -> None:
        super().__init__("pick_server")
        self.server = ActionServer(self, Pick, "arm/pick", execute_callback=self.execute,
                                   goal_callback=self.on_goal)

    def on_goal(self, goal: Pick.Goal) -> GoalResponse:
        return GoalResponse.ACCEPT if goal.target.stage == Fruit.RIPE else GoalResponse.REJECT

    def execute(self, handle) -> Pick.Result:  # noqa: ANN001
        fb = Pick.Feedback(phase="servo", pixel_error=3.5, depth_estimate=0.3)
        handle.publish_feedback(fb)
        handle.succeed()
        return Pick.Result(success=True, code=Pick.Goal.OK, message=f"picked {handle.request.target.id}",
                           duration=0.0)


if __name__ == "__main__":
    raise SystemExit(run_node(PickServer))
