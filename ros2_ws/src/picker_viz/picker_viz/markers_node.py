"""Node `markers`: MarkerArrays for RViz and Foxglove from the graph's own topics (picker_viz.markers).

Subscribes sim/fruits (truth, simulator only), global/stereo/fruits, global/fixed/fruits, planner/tracks,
planner/stop_point, planner/path. Publishes (visualization_msgs/MarkerArray): viz/truth, viz/detections,
viz/tracks, viz/stops, viz/path, viz/pick_box (latched, in `arm_base_frame`), each when its input arrives.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
from picker_common import qos
from picker_common.diagnostics import Diagnostics
from picker_common.node_main import run_node
from picker_common.params import declare_params, param
from picker_interfaces.msg import FruitArray, FruitTrackArray
from rclpy.node import Node
from std_msgs.msg import Header
from visualization_msgs.msg import MarkerArray

from picker_viz import markers as mk

SOURCES = {"truth": "sim/fruits", "stereo": "global/stereo/fruits", "fixed": "global/fixed/fruits"}


@dataclass(frozen=True)
class MarkersParams:
    arm_base_frame: str = field(default="arm_base_link", metadata=param("frame of the pick box markers"))
    max_stops: int = field(default=200, metadata=param("stop points kept as arrows", range=(1, 100000)))


class MarkersNode(Node):
    def __init__(self) -> None:
        super().__init__("markers")
        self.p = declare_params(self, MarkersParams)
        self._stops: list[PoseStamped] = []
        self._counts = dict.fromkeys(("truth", "detections", "tracks", "stops", "path"), 0)
        self.pubs = {k: self.create_publisher(MarkerArray, f"viz/{k}", qos.LATCHED) for k in self._counts}
        box = self.create_publisher(MarkerArray, "viz/pick_box", qos.LATCHED)
        box.publish(mk.pick_box_markers(Header(frame_id=self.p.arm_base_frame)))
        for src, topic in SOURCES.items():
            self.create_subscription(FruitArray, topic, self._fruit_callback(src), qos.STATE)
        self.create_subscription(FruitTrackArray, "planner/tracks", self._on_tracks, qos.LATCHED)
        self.create_subscription(PoseStamped, "planner/stop_point", self._on_stop, qos.LATCHED)
        self.create_subscription(PathMsg, "planner/path", self._on_path, qos.LATCHED)
        Diagnostics(self).add("markers", lambda: (0, "published", dict(self._counts)))

    def _publish(self, key: str, arr: MarkerArray) -> None:
        self.pubs[key].publish(arr)
        self._counts[key] += 1

    def _fruit_callback(self, src: str):  # noqa: ANN202 - a subscription callback
        key = "truth" if src == "truth" else "detections"
        return lambda msg: self._publish(key, mk.fruit_markers(msg, src))

    def _on_tracks(self, msg: FruitTrackArray) -> None:
        self._publish("tracks", mk.track_markers(msg))

    def _on_stop(self, msg: PoseStamped) -> None:
        self._stops = [*self._stops, msg][-self.p.max_stops:]
        self._publish("stops", mk.stop_markers(self._stops))

    def _on_path(self, msg: PathMsg) -> None:
        self._publish("path", mk.path_markers(msg))


def main(args: list[str] | None = None) -> None:
    raise SystemExit(run_node(MarkersNode, args))


if __name__ == "__main__":
    main()
