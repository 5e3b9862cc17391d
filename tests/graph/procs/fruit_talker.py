"""Test process: publishes a FruitArray with two fruits at 10 Hz on `global/stereo/fruits`."""

from picker_common import qos
from picker_common.node_main import run_node
from picker_interfaces.msg import Fruit, FruitArray
from rclpy.node import Node


class FruitTalker(Node):
    def __init__(self) -> None:
        super().__init__("fruit_talker")
        self.pub = self.create_publisher(FruitArray, "global/stereo/fruits", qos.STATE)
        self.create_timer(0.1, self.tick)

    def tick(self) -> None:
        msg = FruitArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.header.frame_id = "base_link"
        for i, (x, stage) in enumerate(((0.8, Fruit.RIPE), (1.1, Fruit.UNRIPE))):
            f = Fruit(id=f"f{i}", diameter=0.07, ripeness=0.9 if stage == Fruit.RIPE else 0.1, stage=stage,
                      confidence=0.8, source="stereo")
            f.position.x, f.position.y, f.position.z = x, -0.4, 0.9
            msg.fruits.append(f)
        self.pub.publish(msg)


if __name__ == "__main__":
    raise SystemExit(run_node(FruitTalker))
