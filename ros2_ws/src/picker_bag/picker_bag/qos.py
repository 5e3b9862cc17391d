"""QoS profiles as plain data: what publishers offer, what the recorder requests, what the player offers.

Integer values are the rmw enums (identical in rclpy's QoS*Policy and rosbags' Qos* enums):
history KEEP_LAST=1 KEEP_ALL=2; reliability RELIABLE=1 BEST_EFFORT=2; durability TRANSIENT_LOCAL=1
VOLATILE=2; liveliness AUTOMATIC=1 MANUAL_BY_TOPIC=3. Durations in nanoseconds; rmw's "infinite"
is INT64_MAX ns (stored in metadata.yaml as sec 9223372036, nsec 854775807, as rosbag2 does).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

HISTORY_KEEP_LAST = 1
HISTORY_KEEP_ALL = 2
RELIABILITY_RELIABLE = 1
RELIABILITY_BEST_EFFORT = 2
DURABILITY_TRANSIENT_LOCAL = 1
DURABILITY_VOLATILE = 2
LIVELINESS_AUTOMATIC = 1
DURATION_INFINITE_NS = 2**63 - 1
# The recorder's reader queue. Reliable readers acknowledge a sample once it is in their queue, so a deep
# queue lets the recorder's executor fall behind for a while (CPU contention) without the publisher's own
# keep-last history dropping unacknowledged samples: 2000 samples = 20 s of a 100 Hz topic. Large messages
# (images, clouds) get 100 (100 full frames are already ~100-300 MB if the recorder stalls).
RECORDER_MIN_DEPTH = 2000
RECORDER_MIN_DEPTH_LARGE = 100
LARGE_MESSAGE_TYPES = frozenset(
    {
        "sensor_msgs/msg/Image",
        "sensor_msgs/msg/CompressedImage",
        "sensor_msgs/msg/PointCloud2",
        "stereo_msgs/msg/DisparityImage",
    }
)


def recorder_min_depth(msgtype: str) -> int:
    return RECORDER_MIN_DEPTH_LARGE if msgtype in LARGE_MESSAGE_TYPES else RECORDER_MIN_DEPTH


@dataclass(frozen=True)
class QosSpec:
    """One endpoint's QoS (rmw enum integers, durations in ns)."""

    history: int = HISTORY_KEEP_LAST
    depth: int = 10
    reliability: int = RELIABILITY_RELIABLE
    durability: int = DURABILITY_VOLATILE
    deadline_ns: int = DURATION_INFINITE_NS
    lifespan_ns: int = DURATION_INFINITE_NS
    liveliness: int = LIVELINESS_AUTOMATIC
    liveliness_lease_ns: int = DURATION_INFINITE_NS
    avoid_ros_namespace_conventions: bool = False

    @property
    def reliable(self) -> bool:
        return self.reliability == RELIABILITY_RELIABLE

    @property
    def transient_local(self) -> bool:
        return self.durability == DURABILITY_TRANSIENT_LOCAL


def _qos_time(ns: int) -> QosTime:
    ns = max(0, min(int(ns), DURATION_INFINITE_NS))
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def _ns(t: QosTime) -> int:
    return min(int(t.sec) * 1_000_000_000 + int(t.nsec), DURATION_INFINITE_NS)


def _enum(cls: type, value: int, unknown: object) -> object:
    try:
        return cls(value)
    except ValueError:
        return unknown


def to_rosbags(q: QosSpec) -> Qos:
    return Qos(
        _enum(QosHistory, q.history, QosHistory.UNKNOWN),  # type: ignore[arg-type]
        int(q.depth),
        _enum(QosReliability, q.reliability, QosReliability.UNKNOWN),  # type: ignore[arg-type]
        _enum(QosDurability, q.durability, QosDurability.UNKNOWN),  # type: ignore[arg-type]
        _qos_time(q.deadline_ns),
        _qos_time(q.lifespan_ns),
        _enum(QosLiveliness, q.liveliness, QosLiveliness.UNKNOWN),  # type: ignore[arg-type]
        _qos_time(q.liveliness_lease_ns),
        bool(q.avoid_ros_namespace_conventions),
    )


def from_rosbags(q: Qos) -> QosSpec:
    return QosSpec(
        history=q.history.value,
        depth=int(q.depth),
        reliability=q.reliability.value,
        durability=q.durability.value,
        deadline_ns=_ns(q.deadline),
        lifespan_ns=_ns(q.lifespan),
        liveliness=q.liveliness.value,
        liveliness_lease_ns=_ns(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions),
    )


def recorder_request(offers: Sequence[QosSpec], min_depth: int = RECORDER_MIN_DEPTH) -> QosSpec:
    """QoS the recorder subscribes with so that it matches every current publisher and loses nothing.

    Reliable only if all publishers are reliable (a reliable reader does not match a best-effort writer);
    transient local only if all are (so late subscribers still get /tf_static), as rosbag2 does. The
    queue is deeper than any publisher's so a short writer stall does not drop samples.
    """
    if not offers:
        return QosSpec(depth=min_depth)
    reliable = all(o.reliability == RELIABILITY_RELIABLE for o in offers)
    transient = all(o.durability == DURABILITY_TRANSIENT_LOCAL for o in offers)
    depth = max([min_depth, *(o.depth for o in offers if o.history == HISTORY_KEEP_LAST)])
    return QosSpec(
        history=HISTORY_KEEP_LAST,
        depth=depth,
        reliability=RELIABILITY_RELIABLE if reliable else RELIABILITY_BEST_EFFORT,
        durability=DURABILITY_TRANSIENT_LOCAL if transient else DURABILITY_VOLATILE,
    )


def player_offer(recorded: Sequence[QosSpec]) -> QosSpec:
    """QoS the player publishes a topic with: the recorded publishers' reliability and durability.

    With several recorded publishers the most permissive offer wins (reliable and transient local if any
    publisher offered it: such a writer also serves best-effort / volatile readers). Deadline and lifespan
    are dropped (playback timing differs; a lifespan would expire latched /tf_static samples).
    """
    if not recorded:
        return QosSpec()
    reliable = any(o.reliability == RELIABILITY_RELIABLE for o in recorded)
    transient = any(o.durability == DURABILITY_TRANSIENT_LOCAL for o in recorded)
    depth = max([1, *(o.depth for o in recorded)])
    base = recorded[0]
    return replace(
        base,
        history=HISTORY_KEEP_LAST,
        depth=depth,
        reliability=RELIABILITY_RELIABLE if reliable else RELIABILITY_BEST_EFFORT,
        durability=DURABILITY_TRANSIENT_LOCAL if transient else DURABILITY_VOLATILE,
        deadline_ns=DURATION_INFINITE_NS,
        lifespan_ns=DURATION_INFINITE_NS,
    )
