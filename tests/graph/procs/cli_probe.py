"""Test process: a node with one of everything the CLI verbs look at, all with known values: a Trigger
service, a Pick action server (one feedback, then success), parameters from a dataclass (one dynamic, the
rest read-only), a Header topic at 10 Hz (for bw) and a PointStamped one (for delay: it needs a message with
a header field)."""

import time
from dataclasses import dataclass, field

from geometry_msgs.msg import PointStamped
from picker_common.node_main import run_node
from picker_common.params import declare_params, param
from picker_interfaces.action import Pick
from rclpy.action import ActionServer
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.node import Node
from std_msgs.msg import Header
from std_srvs.srv import Trigger


@dataclass(frozen=True)
class ProbeParams:
    gain: float = field(default=1.5, metadata=param("servo gain", range=(0.0, 10.0), dynamic=True))
    frame: str = field(default="base_link", metadata=param("frame of the goals"))
    retries: int = field(default=2, metadata=param("retries", range=(0, 5)))
    mode: str = field(default="stereo", metadata=param("source", choices=("stereo", "fixed")))
    heights: list[float] = field(default_factory=lambda: [0.5, 1.0], metadata=param("survey heights (m)"))


class CliProbe(Node):
    def __init__(self) -> None:
        super().__init__("cli_probe")
        self.cfg = declare_params(self, ProbeParams, on_change=lambda c: setattr(self, "cfg", c))
        self.create_service(Trigger, "probe/trigger", self._on_trigger)
        group = ReentrantCallbackGroup()
        self.server = ActionServer(self, Pick, "probe/pick", execute_callback=self._execute, callback_group=group)
        self.pub = self.create_publisher(Header, "probe/stamped", 10)
        self.pub_point = self.create_publisher(PointStamped, "probe/point", 10)
        self.create_timer(0.1, self._publish)

    def _publish(self) -> None:
        header = Header(stamp=self.get_clock().now().to_msg(), frame_id="probe")
        self.pub.publish(header)
        self.pub_point.publish(PointStamped(header=header))

    def _on_trigger(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        response.success, response.message = True, f"probed with gain {self.cfg.gain}"
        return response

    def _execute(self, handle) -> Pick.Result:  # noqa: ANN001
        # The one feedback goes out once the CLI's feedback subscription is in the graph (bounded wait).
        deadline = time.monotonic() + 10.0
        while self.count_subscribers("probe/pick/_action/feedback") < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(0.3)
        handle.publish_feedback(Pick.Feedback(phase="servo", pixel_error=3.5, depth_estimate=0.25, time_bound=1.0))
        time.sleep(0.3)
        handle.succeed()
        return Pick.Result(success=True, code=Pick.Goal.OK, message=f"picked {handle.request.target.id}",
                           duration=0.5)


if __name__ == "__main__":
    raise SystemExit(run_node(CliProbe, threads=2))
