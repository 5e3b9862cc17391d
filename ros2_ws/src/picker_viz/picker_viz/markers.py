"""MarkerArrays of what the graph knows, built from its messages (no rclpy): one function per topic.

Namespaces (`ns`) and colours are fixed, so a viewer's layout can toggle them: truth fruit by stage
(`truth`), detections by source (`stereo`, `fixed`), planner tracks by status (`track/<status>` spheres
and `track_label` texts), `stop` arrows, the `pick_box` (both sides of the arm base, Shi eq. 7, in
arm_base_link so it rides with the lift) and the `path` line. Every array starts with a DELETEALL of its
namespaces, so a viewer never keeps a marker the topic no longer has.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point, Pose, Vector3
from picker_core.planning.stop_rule import PickBox
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

RGBA = tuple[float, float, float, float]
STAGE_COLOURS: dict[int, RGBA] = {0: (0.2, 0.7, 0.2, 0.9), 1: (1.0, 0.65, 0.0, 0.9), 2: (0.85, 0.1, 0.1, 0.9)}
SOURCE_COLOURS: dict[str, RGBA] = {"stereo": (0.1, 0.4, 1.0, 0.6), "fixed": (0.8, 0.2, 0.9, 0.6)}
STATUS_COLOURS: dict[str, RGBA] = {
    "pending": (1.0, 0.9, 0.1, 0.8), "picked": (0.1, 0.8, 0.2, 0.8), "failed": (0.9, 0.1, 0.1, 0.8),
    "skipped": (0.5, 0.5, 0.5, 0.8), "merged": (0.3, 0.3, 0.3, 0.3),
}  # fmt: skip
DEFAULT_DIAMETER_M = 0.07  # a sphere for a fruit whose diameter is unknown


def _colour(rgba: RGBA) -> ColorRGBA:
    return ColorRGBA(r=rgba[0], g=rgba[1], b=rgba[2], a=rgba[3])


def _delete_all(header: Header) -> Marker:
    return Marker(header=header, action=Marker.DELETEALL)


def _sphere(header: Header, ns: str, mid: int, p: Any, diameter: float, rgba: RGBA) -> Marker:
    d = diameter if math.isfinite(diameter) and diameter > 0 else DEFAULT_DIAMETER_M
    return Marker(header=header, ns=ns, id=mid, type=Marker.SPHERE, action=Marker.ADD,
                  pose=Pose(position=Point(x=float(p.x), y=float(p.y), z=float(p.z))),
                  scale=Vector3(x=d, y=d, z=d), color=_colour(rgba), lifetime=Duration())


def fruit_markers(msg: Any, ns: str) -> MarkerArray:
    """A FruitArray (truth or a perception source) as spheres in its own frame; truth coloured by stage,
    detections by source (`ns`)."""
    out = MarkerArray(markers=[_delete_all(msg.header)])
    for i, f in enumerate(msg.fruits):
        rgba = STAGE_COLOURS.get(int(f.stage), STAGE_COLOURS[0]) if ns == "truth" else SOURCE_COLOURS.get(
            ns, (1.0, 1.0, 1.0, 0.6))
        out.markers.append(_sphere(msg.header, ns, i, f.position, float(f.diameter), rgba))
    return out


def track_markers(msg: Any) -> MarkerArray:
    """A FruitTrackArray as spheres by status (merged tracks left out) with their ids as labels."""
    out = MarkerArray(markers=[_delete_all(msg.header)])
    for i, t in enumerate(msg.tracks):
        if t.status == "merged":
            continue
        rgba = STATUS_COLOURS.get(str(t.status), (1.0, 1.0, 1.0, 0.8))
        out.markers.append(_sphere(msg.header, f"track/{t.status}", i, t.position, float(t.diameter), rgba))
        label = Marker(header=msg.header, ns="track_label", id=i, type=Marker.TEXT_VIEW_FACING,
                       action=Marker.ADD, text=f"{t.id} {t.status}" + (f" ({t.why_not})" if t.why_not else ""),
                       scale=Vector3(z=0.03), color=_colour((1.0, 1.0, 1.0, 0.9)))
        label.pose.position = Point(x=float(t.position.x), y=float(t.position.y), z=float(t.position.z) + 0.06)
        out.markers.append(label)
    return out


def stop_markers(stops: Sequence[Any]) -> MarkerArray:
    """Every stop point so far (PoseStamped) as an arrow along the robot's heading; the last one brighter."""
    if not stops:
        return MarkerArray()
    out = MarkerArray(markers=[_delete_all(stops[-1].header)])
    for i, s in enumerate(stops):
        last = i == len(stops) - 1
        out.markers.append(Marker(header=s.header, ns="stop", id=i, type=Marker.ARROW, action=Marker.ADD,
                                  pose=s.pose, scale=Vector3(x=0.3, y=0.05, z=0.05),
                                  color=_colour((0.1, 0.9, 0.9, 1.0 if last else 0.4))))
    return out


def pick_box_markers(header: Header, box: PickBox | None = None) -> MarkerArray:
    """Shi's pick box (eq. 7) on both sides of the arm base, as translucent cubes (header: arm_base_link)."""
    box = box or PickBox()
    out = MarkerArray(markers=[_delete_all(header)])
    for i, side in enumerate((1.0, -1.0)):
        m = Marker(header=header, ns="pick_box", id=i, type=Marker.CUBE, action=Marker.ADD,
                   scale=Vector3(x=box.x_max - box.x_min, y=box.y_max - box.y_min, z=box.z_max - box.z_min),
                   color=_colour((0.2, 0.6, 1.0, 0.15)))
        m.pose.position = Point(x=(box.x_min + box.x_max) / 2, y=side * (box.y_min + box.y_max) / 2,
                                z=(box.z_min + box.z_max) / 2)
        out.markers.append(m)
    return out


def path_markers(msg: Any) -> MarkerArray:
    """The planner's path (nav_msgs/Path) as one line strip a few cm above the ground."""
    out = MarkerArray(markers=[_delete_all(msg.header)])
    line = Marker(header=msg.header, ns="path", id=0, type=Marker.LINE_STRIP, action=Marker.ADD,
                  scale=Vector3(x=0.02), color=_colour((1.0, 1.0, 1.0, 0.7)))
    line.points = [Point(x=float(p.pose.position.x), y=float(p.pose.position.y), z=0.02) for p in msg.poses]
    line.pose.orientation.w = 1.0
    out.markers.append(line)
    return out


def namespaces(arrays: Iterable[MarkerArray]) -> set[str]:
    """The namespaces of the ADD markers of some arrays (for tests and layout checks)."""
    return {m.ns for a in arrays for m in a.markers if m.action == Marker.ADD}
