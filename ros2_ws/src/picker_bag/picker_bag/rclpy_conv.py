"""Conversions between rclpy and the bag stack's plain types, shared by the recorder and player nodes:
QoS profiles (graph-reported <-> QosSpec) and the rosidl Python class of a message type name.
"""

from __future__ import annotations

from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .qos import QosSpec

_INFINITE_NS = 2**63 - 1
# A transient-local queue never needs to be deeper than this (it only re-serves late joiners).
MAX_LATCHED_DEPTH = 1000


def qos_spec_from_rclpy(q: Any) -> QosSpec:
    """rclpy QoSProfile (as reported by the graph) -> QosSpec."""

    def ns(d: Any) -> int:
        n = int(getattr(d, "nanoseconds", 0))
        return _INFINITE_NS if n <= 0 or n >= _INFINITE_NS else n

    return QosSpec(
        history=int(q.history.value),
        depth=int(q.depth),
        reliability=int(q.reliability.value),
        durability=int(q.durability.value),
        deadline_ns=ns(q.deadline),
        lifespan_ns=ns(q.lifespan),
        liveliness=int(q.liveliness.value),
        liveliness_lease_ns=ns(q.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(q.avoid_ros_namespace_conventions),
    )


def subscription_qos(spec: QosSpec) -> QoSProfile:
    """The recorder's subscription profile for a requested QosSpec."""
    return QoSProfile(
        history=HistoryPolicy(spec.history),
        depth=max(1, spec.depth),
        reliability=ReliabilityPolicy(spec.reliability),
        durability=DurabilityPolicy(spec.durability),
    )


def publisher_qos(spec: QosSpec, count: int) -> QoSProfile:
    """The player's publisher profile: the recorded offer, with a transient-local queue deep enough for
    every recorded message of the topic (bounded by MAX_LATCHED_DEPTH)."""
    depth = max(1, spec.depth)
    if spec.transient_local:
        depth = min(max(depth, count), MAX_LATCHED_DEPTH)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy(spec.reliability),
        durability=DurabilityPolicy(spec.durability),
    )


def message_class(msgtype: str, *, action_parts: bool = True) -> Any:
    """The rosidl Python class of `pkg/kind/Name`. With `action_parts`, also the structures of action
    topics such as `pkg/action/Name_FeedbackMessage` (generated as `Name.Impl.FeedbackMessage`); without,
    those raise AttributeError like any type the package does not export."""
    pkg, kind, typ = msgtype.split("/")
    module = __import__(f"{pkg}.{kind}", fromlist=[typ.split("_")[0]])
    if hasattr(module, typ):
        return getattr(module, typ)
    if not action_parts:
        raise AttributeError(f"module {pkg}.{kind} has no {typ}")
    base, _, part = typ.partition("_")
    impl = getattr(getattr(module, base), "Impl", None)
    if kind == "action" and impl is not None:
        if part == "FeedbackMessage":
            return impl.FeedbackMessage
        service, _, which = part.rpartition("_")
        return getattr(getattr(impl, service + "Service"), which)
    raise AttributeError(f"no Python class for {msgtype}")
