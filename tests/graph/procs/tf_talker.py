"""Test process: /tf_static camera mount and a moving odom->base_link on /tf at 20 Hz."""

from picker_common.node_main import run_node
from picker_common.tf import TfPublisher, stamped
from picker_core.transforms import BODY_R_OPTICAL, make_transform, rot_z
from rclpy.node import Node


class TfTalker(Node):
    def __init__(self) -> None:
        super().__init__("tf_talker")
        self.tf = TfPublisher(self)
        now = self.get_clock().now().to_msg()
        self.tf.send_static([stamped("base_link", "cam_optical", make_transform((0.3, 0.0, 0.95),
                                                                                  BODY_R_OPTICAL), now)])
        self.k = 0
        self.create_timer(0.05, self.tick)

    def tick(self) -> None:
        self.k += 1
        t = make_transform((0.01 * self.k, 0.0, 0.0), rot_z(0.5))
        self.tf.send([stamped("odom", "base_link", t, self.get_clock().now().to_msg())])


if __name__ == "__main__":
    raise SystemExit(run_node(TfTalker))
